//! The CSV formats of the map tool: RSS logs (`t,x,y,rss_dbm[,bssid]`), query points (`x,y`)
//! and predictions (`x,y,mean,var`); a strict reader that names file, line and reason, and
//! writers.
//!
//! The dialect is plain: one header line, comma-separated, fields trimmed, optional double
//! quotes around a whole field, blank lines and lines starting with `#` skipped. Numbers must be
//! finite. Columns may come in any order; unknown or repeated columns are errors.

use std::io::{self, Write};
use std::path::{Path, PathBuf};

use crate::geom::Point;
use crate::wmg::{Measurement, Prediction};

/// A CSV problem at a place in a file.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("{}:{line}: {reason}", .path.display())]
pub struct CsvError {
    /// The file.
    pub path: PathBuf,
    /// 1-based line number (the header is line 1 unless comments precede it).
    pub line: usize,
    /// What is wrong.
    pub reason: String,
}

/// Lines that carry data, with their 1-based numbers.
fn data_lines(text: &str) -> impl Iterator<Item = (usize, &str)> {
    text.lines()
        .enumerate()
        .map(|(i, l)| (i + 1, l.trim_end_matches('\r')))
        .filter(|(_, l)| {
            let t = l.trim();
            !t.is_empty() && !t.starts_with('#')
        })
}

fn split(line: &str) -> Result<Vec<&str>, String> {
    line.split(',')
        .map(|f| {
            let f = f.trim();
            let unq = f
                .strip_prefix('"')
                .and_then(|f| f.strip_suffix('"'))
                .unwrap_or(f);
            if unq.contains('"') {
                Err(format!("quotes inside field {f:?} are not supported"))
            } else {
                Ok(unq)
            }
        })
        .collect()
}

/// Maps each `wanted` column to its position in the header; `optional` columns may be missing.
fn header(
    path: &Path,
    line: usize,
    text: &str,
    wanted: &[&str],
    optional: &[&str],
) -> Result<(Vec<Option<usize>>, usize), CsvError> {
    let err = |reason: String| CsvError {
        path: path.to_path_buf(),
        line,
        reason,
    };
    let names = split(text).map_err(err)?;
    let mut pos = vec![None; wanted.len() + optional.len()];
    for (i, name) in names.iter().enumerate() {
        let lower = name.to_ascii_lowercase();
        let Some(k) = wanted.iter().chain(optional).position(|w| *w == lower) else {
            let all: Vec<&str> = wanted.iter().chain(optional).copied().collect();
            return Err(err(format!(
                "unknown column {name:?} (expected {})",
                all.join(", ")
            )));
        };
        if pos[k].is_some() {
            return Err(err(format!("column {name:?} appears twice")));
        }
        pos[k] = Some(i);
    }
    if let Some(k) = (0..wanted.len()).find(|&k| pos[k].is_none()) {
        return Err(err(format!(
            "missing column {:?} in header {text:?}",
            wanted[k]
        )));
    }
    Ok((pos, names.len()))
}

fn number(path: &Path, line: usize, column: &str, field: &str) -> Result<f64, CsvError> {
    let err = |reason: String| CsvError {
        path: path.to_path_buf(),
        line,
        reason,
    };
    let v: f64 = field
        .parse()
        .map_err(|_| err(format!("column {column:?}: {field:?} is not a number")))?;
    if v.is_finite() {
        Ok(v)
    } else {
        Err(err(format!("column {column:?}: {field:?} is not finite")))
    }
}

/// A data line: its number and fields.
type Row<'a> = (usize, Vec<&'a str>);

/// Rows of `text` as field lists, after the header; errors carry `path`.
fn rows<'a>(
    path: &'a Path,
    text: &'a str,
    wanted: &[&str],
    optional: &[&str],
) -> Result<(Vec<Option<usize>>, Vec<Row<'a>>), CsvError> {
    let mut lines = data_lines(text);
    let Some((hline, htext)) = lines.next() else {
        return Err(CsvError {
            path: path.to_path_buf(),
            line: 1,
            reason: "empty file: no header".into(),
        });
    };
    let (pos, width) = header(path, hline, htext, wanted, optional)?;
    let mut out = Vec::new();
    for (line, l) in lines {
        let fields = split(l).map_err(|reason| CsvError {
            path: path.to_path_buf(),
            line,
            reason,
        })?;
        if fields.len() != width {
            return Err(CsvError {
                path: path.to_path_buf(),
                line,
                reason: format!("{} fields, the header has {width}", fields.len()),
            });
        }
        out.push((line, fields));
    }
    if out.is_empty() {
        return Err(CsvError {
            path: path.to_path_buf(),
            line: hline,
            reason: "no data rows after the header".into(),
        });
    }
    Ok((pos, out))
}

/// Parses an RSS log (`t,x,y,rss_dbm` and optionally `bssid`); `path` names it in errors.
pub fn parse_rss_log(text: &str, path: &Path) -> Result<Vec<Measurement>, CsvError> {
    const COLS: [&str; 4] = ["t", "x", "y", "rss_dbm"];
    let (pos, rows) = rows(path, text, &COLS, &["bssid"])?;
    let col = |k: usize| pos[k].unwrap_or(0);
    rows.into_iter()
        .map(|(line, f)| {
            let num = |k: usize| number(path, line, COLS[k], f[col(k)]);
            let bssid = pos[4]
                .map(|i| f[i])
                .filter(|b| !b.is_empty())
                .map(str::to_string);
            Ok(Measurement {
                t_s: num(0)?,
                position: [num(1)?, num(2)?],
                rss_dbm: num(3)?,
                bssid,
            })
        })
        .collect()
}

/// Parses query points (`x,y`); `path` names it in errors.
pub fn parse_points(text: &str, path: &Path) -> Result<Vec<Point>, CsvError> {
    let (pos, rows) = rows(path, text, &["x", "y"], &[])?;
    rows.into_iter()
        .map(|(line, f)| {
            Ok([
                number(path, line, "x", f[pos[0].unwrap_or(0)])?,
                number(path, line, "y", f[pos[1].unwrap_or(1)])?,
            ])
        })
        .collect()
}

/// Writes RSS logs in the format [`parse_rss_log`] reads, so missions can record them.
#[derive(Debug)]
pub struct RssLogWriter<W: Write> {
    out: W,
    with_bssid: bool,
}

impl<W: Write> RssLogWriter<W> {
    /// Writes the header; `with_bssid` adds the `bssid` column.
    pub fn new(mut out: W, with_bssid: bool) -> io::Result<Self> {
        writeln!(
            out,
            "t,x,y,rss_dbm{}",
            if with_bssid { ",bssid" } else { "" }
        )?;
        Ok(Self { out, with_bssid })
    }

    /// Appends one reading. Non-finite numbers and BSSIDs with commas, quotes or line breaks
    /// are refused (InvalidInput), since the reader would not take them back.
    pub fn write(&mut self, m: &Measurement) -> io::Result<()> {
        let nums = [m.t_s, m.position[0], m.position[1], m.rss_dbm];
        if nums.iter().any(|v| !v.is_finite()) {
            return Err(io::Error::new(
                io::ErrorKind::InvalidInput,
                format!("non-finite value in {m:?}"),
            ));
        }
        let bssid = m.bssid.as_deref().unwrap_or("");
        if bssid.contains([',', '"', '\n', '\r']) {
            return Err(io::Error::new(
                io::ErrorKind::InvalidInput,
                format!("BSSID {bssid:?} cannot be written as CSV"),
            ));
        }
        write!(
            self.out,
            "{},{},{},{}",
            m.t_s, m.position[0], m.position[1], m.rss_dbm
        )?;
        if self.with_bssid {
            write!(self.out, ",{bssid}")?;
        }
        writeln!(self.out)
    }

    /// Flushes and returns the writer.
    pub fn into_inner(mut self) -> io::Result<W> {
        self.out.flush()?;
        Ok(self.out)
    }
}

/// Writes `x,y,mean,var` rows.
pub fn write_predictions<W: Write>(mut out: W, rows: &[(Point, Prediction)]) -> io::Result<()> {
    writeln!(out, "x,y,mean,var")?;
    for (p, pr) in rows {
        writeln!(out, "{},{},{},{}", p[0], p[1], pr.mean_dbm, pr.var_db2)?;
    }
    out.flush()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn p() -> &'static Path {
        Path::new("LOG.csv")
    }

    #[test]
    fn reads_what_the_writer_writes() {
        let rows = vec![
            Measurement {
                t_s: 0.5,
                position: [1.0, -2.25],
                rss_dbm: -61.0,
                bssid: Some("aa:bb:cc:dd:ee:ff".into()),
            },
            Measurement {
                t_s: 1.5,
                position: [1.5, -2.0],
                rss_dbm: -95.0,
                bssid: None,
            },
        ];
        let mut w = RssLogWriter::new(Vec::new(), true).expect("in memory");
        for m in &rows {
            w.write(m).expect("in memory");
        }
        let text = String::from_utf8(w.into_inner().expect("in memory")).expect("utf-8");
        assert_eq!(parse_rss_log(&text, p()).expect("valid"), rows);
    }

    #[test]
    fn columns_in_any_order_with_comments_and_quotes() {
        let text = "# survey\n\"rss_dbm\", y ,x,t\n\n-50,2,1,0\r\n-51,2.5,1,1\n";
        let rows = parse_rss_log(text, p()).expect("valid");
        assert_eq!(rows.len(), 2);
        assert_eq!(rows[1].position, [1.0, 2.5]);
        assert_eq!(rows[1].rss_dbm, -51.0);
        assert_eq!(
            parse_points("y,x\n1,2\n", Path::new("P.csv")).expect("valid"),
            vec![[2.0, 1.0]]
        );
    }

    #[test]
    fn errors_name_file_line_and_reason() {
        let cases: [(&str, usize, &str); 8] = [
            ("", 1, "empty file"),
            ("t,x,y\n0,1,2\n", 1, "missing column \"rss_dbm\""),
            ("t,x,y,rss\n", 1, "unknown column \"rss\""),
            ("t,x,x,rss_dbm\n", 1, "appears twice"),
            ("t,x,y,rss_dbm\n", 1, "no data rows"),
            (
                "t,x,y,rss_dbm\n0,1,2,-50\n1,2,3\n",
                3,
                "3 fields, the header has 4",
            ),
            (
                "t,x,y,rss_dbm\n0,1,2,-50\n\n1,2,abc,-50\n",
                4,
                "column \"y\": \"abc\" is not a number",
            ),
            ("t,x,y,rss_dbm\n0,1,2,NaN\n", 2, "not finite"),
        ];
        for (text, line, reason) in cases {
            let e = parse_rss_log(text, p()).expect_err("must fail");
            assert_eq!(e.line, line, "{text:?}: {e}");
            assert!(e.reason.contains(reason), "{text:?}: {e}");
            assert!(
                e.to_string().starts_with(&format!("LOG.csv:{line}: ")),
                "{e}"
            );
        }
        assert!(
            parse_points("x,y\n1,\"2\"3\"\n", p())
                .expect_err("must fail")
                .reason
                .contains("quotes")
        );
    }

    #[test]
    fn writer_refuses_what_cannot_be_read_back() {
        let mut w = RssLogWriter::new(Vec::new(), true).expect("in memory");
        let bad = Measurement {
            t_s: 0.0,
            position: [0.0, 0.0],
            rss_dbm: -50.0,
            bssid: Some("a,b".into()),
        };
        assert_eq!(
            w.write(&bad).expect_err("must fail").kind(),
            io::ErrorKind::InvalidInput
        );
        let nan = Measurement {
            rss_dbm: f64::NAN,
            bssid: None,
            ..bad
        };
        assert!(w.write(&nan).is_err());
    }
}
