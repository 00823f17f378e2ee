//! The CSV formats of the map tool: RSS logs (`t,x,y,rss_dbm[,bssid]`), query points (`x,y`)
//! and predictions (`x,y,mean,var`), read and written with the `csv` crate and serde; the reader
//! is strict and names file, line, column and reason.
//!
//! The dialect: one header line, comma-separated, fields trimmed, RFC 4180 double quotes (a
//! quoted field may hold commas and quotes, doubled), blank lines and lines starting with `#`
//! skipped. Numbers must be finite. Columns may come in any order and any letter case; unknown
//! or repeated columns are errors.

use std::io::{self, Write};
use std::path::{Path, PathBuf};

use ::csv::{ReaderBuilder, StringRecord, Trim, WriterBuilder};
use serde::Deserialize;
use serde::de::DeserializeOwned;

use crate::geom::{GridSpec, Point};
use crate::wmg::{Measurement, Prediction, RadioMap};

/// A CSV problem at a place in a file.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("{}:{line}: {reason}", .path.display())]
pub struct CsvError {
    /// The file.
    pub path: PathBuf,
    /// 1-based line number (the header is line 1 unless comments precede it).
    pub line: usize,
    /// The column the problem is in, when it is in one.
    pub column: Option<String>,
    /// What is wrong (naming the column, when there is one).
    pub reason: String,
}

/// The header and the data records of a file.
struct Table<'a> {
    path: &'a Path,
    /// Column names as read (trimmed, unquoted), for messages.
    names: StringRecord,
    /// The same, lower case: the names serde matches.
    header: StringRecord,
    header_line: usize,
    rows: Vec<StringRecord>,
    lines: Lines<'a>,
}

/// 1-based line numbers from byte offsets: the csv crate's own line count, and the offset it
/// gives a record, include the blank lines skipped before the record.
struct Lines<'a> {
    text: &'a [u8],
    newlines: Vec<usize>,
}

impl<'a> Lines<'a> {
    fn of(text: &'a str) -> Self {
        Self {
            text: text.as_bytes(),
            newlines: text.match_indices('\n').map(|(i, _)| i).collect(),
        }
    }

    fn at(&self, pos: Option<&::csv::Position>) -> usize {
        let mut byte = pos.map_or(0, |p| p.byte() as usize);
        while matches!(self.text.get(byte), Some(b'\n' | b'\r')) {
            byte += 1;
        }
        self.newlines.partition_point(|&nl| nl < byte) + 1
    }
}

impl Table<'_> {
    fn err(&self, line: usize, column: Option<&str>, reason: String) -> CsvError {
        CsvError {
            path: self.path.to_path_buf(),
            line,
            column: column.map(str::to_string),
            reason,
        }
    }

    /// Record `r` as a `T` by column name; `numeric` columns must hold finite numbers.
    fn row<T: DeserializeOwned>(&self, r: &StringRecord, numeric: &[&str]) -> Result<T, CsvError> {
        let line = self.lines.at(r.position());
        let field = |i: usize| r.get(i).unwrap_or("");
        for (i, name) in self.header.iter().enumerate() {
            let text = field(i);
            let finite = text.parse::<f64>().map(f64::is_finite);
            if numeric.contains(&name) && finite == Ok(false) {
                let reason = format!("column {:?}: {text:?} is not finite", &self.names[i]);
                return Err(self.err(line, Some(name), reason));
            }
        }
        r.deserialize(Some(&self.header)).map_err(|e| {
            let at = match e.kind() {
                ::csv::ErrorKind::Deserialize { err, .. } => err.field().map(|i| i as usize),
                _ => None,
            };
            match at {
                Some(i) if numeric.contains(&&self.header[i]) => self.err(
                    line,
                    Some(&self.header[i]),
                    format!(
                        "column {:?}: {:?} is not a number",
                        &self.names[i],
                        field(i)
                    ),
                ),
                _ => self.err(line, None, e.to_string()),
            }
        })
    }
}

/// Whether a record is a blank or indented-comment line (the reader skips unindented ones).
fn skipped(r: &StringRecord) -> bool {
    let first = r.get(0).unwrap_or("");
    (r.len() == 1 && first.is_empty()) || first.starts_with('#')
}

/// Reads `text`: the header must name every `wanted` column and may name `optional` ones.
fn table<'a>(
    path: &'a Path,
    text: &'a str,
    wanted: &[&str],
    optional: &[&str],
) -> Result<Table<'a>, CsvError> {
    let mut reader = ReaderBuilder::new()
        .has_headers(false)
        .comment(Some(b'#'))
        .trim(Trim::All)
        .flexible(true)
        .from_reader(text.as_bytes());
    let lines = Lines::of(text);
    let mut records = Vec::new();
    for r in reader.records() {
        let r = r.map_err(|e| CsvError {
            path: path.to_path_buf(),
            line: lines.at(e.position()),
            column: None,
            reason: e.to_string(),
        })?;
        if !skipped(&r) {
            records.push(r);
        }
    }
    let mut records = records.into_iter();
    let Some(names) = records.next() else {
        return Err(CsvError {
            path: path.to_path_buf(),
            line: 1,
            column: None,
            reason: "empty file: no header".into(),
        });
    };
    let header: StringRecord = names.iter().map(str::to_ascii_lowercase).collect();
    let mut t = Table {
        path,
        header_line: lines.at(names.position()),
        names,
        header,
        rows: Vec::new(),
        lines,
    };
    let hline = t.header_line;
    let all: Vec<&str> = wanted.iter().chain(optional).copied().collect();
    for (i, name) in t.header.iter().enumerate() {
        let shown = &t.names[i];
        if !all.contains(&name) {
            let reason = format!("unknown column {shown:?} (expected {})", all.join(", "));
            return Err(t.err(hline, Some(shown), reason));
        }
        if t.header.iter().take(i).any(|n| n == name) {
            let reason = format!("column {shown:?} appears twice");
            return Err(t.err(hline, Some(shown), reason));
        }
    }
    if let Some(w) = wanted.iter().find(|w| !t.header.iter().any(|n| n == **w)) {
        let shown: Vec<&str> = t.names.iter().collect();
        let reason = format!("missing column {w:?} in header {:?}", shown.join(","));
        return Err(t.err(hline, Some(w), reason));
    }
    for r in records {
        if r.len() != t.header.len() {
            let reason = format!("{} fields, the header has {}", r.len(), t.header.len());
            return Err(t.err(t.lines.at(r.position()), None, reason));
        }
        t.rows.push(r);
    }
    if t.rows.is_empty() {
        return Err(t.err(hline, None, "no data rows after the header".into()));
    }
    Ok(t)
}

/// A row of an RSS log, by column name.
#[derive(Deserialize)]
struct RssRow {
    t: f64,
    x: f64,
    y: f64,
    rss_dbm: f64,
    #[serde(default)]
    bssid: Option<String>,
}

/// A query point, by column name.
#[derive(Deserialize)]
struct PointRow {
    x: f64,
    y: f64,
}

/// Parses an RSS log (`t,x,y,rss_dbm` and optionally `bssid`); `path` names it in errors.
pub fn parse_rss_log(text: &str, path: &Path) -> Result<Vec<Measurement>, CsvError> {
    const COLS: [&str; 4] = ["t", "x", "y", "rss_dbm"];
    let t = table(path, text, &COLS, &["bssid"])?;
    t.rows
        .iter()
        .map(|r| {
            let row: RssRow = t.row(r, &COLS)?;
            Ok(Measurement {
                t_s: row.t,
                position: [row.x, row.y],
                rss_dbm: row.rss_dbm,
                bssid: row.bssid.filter(|b| !b.is_empty()),
            })
        })
        .collect()
}

/// Parses query points (`x,y`); `path` names it in errors.
pub fn parse_points(text: &str, path: &Path) -> Result<Vec<Point>, CsvError> {
    let t = table(path, text, &["x", "y"], &[])?;
    t.rows
        .iter()
        .map(|r| t.row(r, &["x", "y"]).map(|p: PointRow| [p.x, p.y]))
        .collect()
}

/// Writes RSS logs in the format [`parse_rss_log`] reads, so missions can record them.
#[derive(Debug)]
pub struct RssLogWriter<W: Write> {
    out: ::csv::Writer<W>,
    with_bssid: bool,
}

impl<W: Write> RssLogWriter<W> {
    /// Writes the header; `with_bssid` adds the `bssid` column.
    pub fn new(out: W, with_bssid: bool) -> io::Result<Self> {
        let mut out = WriterBuilder::new().has_headers(false).from_writer(out);
        let bssid = if with_bssid { &["bssid"][..] } else { &[] };
        out.write_record(["t", "x", "y", "rss_dbm"].iter().chain(bssid))?;
        Ok(Self { out, with_bssid })
    }

    /// Appends one reading. Non-finite numbers are refused (InvalidInput), since the reader
    /// would not take them back; a BSSID with commas, quotes or line breaks is quoted.
    pub fn write(&mut self, m: &Measurement) -> io::Result<()> {
        let nums = (m.t_s, m.position[0], m.position[1], m.rss_dbm);
        if [nums.0, nums.1, nums.2, nums.3]
            .iter()
            .any(|v| !v.is_finite())
        {
            return Err(io::Error::new(
                io::ErrorKind::InvalidInput,
                format!("non-finite value in {m:?}"),
            ));
        }
        if self.with_bssid {
            let bssid = m.bssid.as_deref().unwrap_or("");
            self.out
                .serialize((nums.0, nums.1, nums.2, nums.3, bssid))?;
        } else {
            self.out.serialize(nums)?;
        }
        Ok(())
    }

    /// Flushes and returns the writer.
    pub fn into_inner(self) -> io::Result<W> {
        self.out.into_inner().map_err(|e| e.into_error())
    }
}

/// Writes `x,y,mean,var` rows.
pub fn write_predictions<W: Write>(out: W, rows: &[(Point, Prediction)]) -> io::Result<()> {
    let mut out = WriterBuilder::new().has_headers(false).from_writer(out);
    out.write_record(["x", "y", "mean", "var"])?;
    for (p, pr) in rows {
        out.serialize((p[0], p[1], pr.mean_dbm, pr.var_db2))?;
    }
    out.flush()
}

/// A prediction row, by column name.
#[derive(Deserialize)]
struct PredictionRow {
    x: f64,
    y: f64,
    mean: f64,
    var: f64,
}

/// Parses a radio map in the format [`write_predictions`] writes over a regular grid (every
/// cell centre once, in any order): the planner's dumped map, or a field given to the oracle.
pub fn parse_radio_map(text: &str, path: &Path) -> Result<RadioMap, CsvError> {
    const COLS: [&str; 4] = ["x", "y", "mean", "var"];
    let t = table(path, text, &COLS, &[])?;
    let rows = t
        .rows
        .iter()
        .map(|r| t.row(r, &COLS))
        .collect::<Result<Vec<PredictionRow>, _>>()?;
    let irregular = |reason: String| CsvError {
        path: path.to_path_buf(),
        line: t.header_line,
        column: None,
        reason,
    };
    let axis = |f: fn(&PredictionRow) -> f64| {
        let mut v: Vec<f64> = rows.iter().map(f).collect();
        v.sort_by(f64::total_cmp);
        v.dedup();
        v
    };
    let (xs, ys) = (axis(|r| r.x), axis(|r| r.y));
    if xs.len() < 2 || ys.len() < 2 || xs.len() * ys.len() != rows.len() {
        return Err(irregular(format!(
            "not a regular grid: {} rows over {} x and {} y values",
            rows.len(),
            xs.len(),
            ys.len()
        )));
    }
    let grid = GridSpec::covering(
        [xs[0], ys[0]],
        [xs[xs.len() - 1], ys[ys.len() - 1]],
        xs.len(),
        ys.len(),
    );
    let mut mean = vec![f64::NAN; grid.len()];
    let mut var = vec![f64::NAN; grid.len()];
    for r in &rows {
        let k = grid
            .cell_of([r.x, r.y])
            .map(|(i, j)| grid.index(i, j))
            .filter(|&k| mean[k].is_nan())
            .ok_or_else(|| {
                irregular(format!(
                    "({}, {}) is not a free cell centre of the grid",
                    r.x, r.y
                ))
            })?;
        if r.var < 0.0 {
            return Err(irregular(format!(
                "negative variance at ({}, {})",
                r.x, r.y
            )));
        }
        mean[k] = r.mean;
        var[k] = r.var;
    }
    // The largest variance stands for the prior's (α_r normalises by it); an exactly known
    // field (all zero) keeps 1 dB² so the normalisation stays finite.
    let prior = var.iter().copied().fold(0.0, f64::max);
    RadioMap::from_parts(grid, mean, var, if prior > 0.0 { prior } else { 1.0 })
        .ok_or_else(|| irregular("grid and rows do not match".into()))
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
    fn errors_name_file_line_column_and_reason() {
        let cases: [(&str, usize, &str); 9] = [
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
            (
                "T,X,Y,RSS_DBM,Bssid\n0,1,2,-50,a\n1,2,3,-1e999,b\n",
                3,
                "column \"RSS_DBM\": \"-1e999\" is not finite",
            ),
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
        // A stray quote after a quoted field leaves text that is no number.
        let e = parse_points("x,y\n1,\"2\"3\"\n", p()).expect_err("must fail");
        assert_eq!((e.line, e.column.as_deref()), (2, Some("y")), "{e}");
        assert!(e.reason.contains("is not a number"), "{e}");
        for bad in ["inf", "-infinity", "nan"] {
            let text = format!("x,y\n1,{bad}\n");
            let e = parse_points(&text, p()).expect_err("must fail");
            assert!(
                e.reason.contains("not finite") && e.column.as_deref() == Some("y"),
                "{e}"
            );
        }
    }

    #[test]
    fn writer_quotes_odd_bssids_and_refuses_non_finite_numbers() {
        let mut w = RssLogWriter::new(Vec::new(), true).expect("in memory");
        let odd = Measurement {
            t_s: 0.0,
            position: [0.0, 0.0],
            rss_dbm: -50.0,
            bssid: Some("a,\"b\"".into()),
        };
        w.write(&odd).expect("quoted");
        let nan = Measurement {
            rss_dbm: f64::NAN,
            bssid: None,
            ..odd.clone()
        };
        assert_eq!(
            w.write(&nan).expect_err("must fail").kind(),
            io::ErrorKind::InvalidInput
        );
        let text = String::from_utf8(w.into_inner().expect("in memory")).expect("utf-8");
        assert_eq!(
            text,
            "t,x,y,rss_dbm,bssid\n0.0,0.0,0.0,-50.0,\"a,\"\"b\"\"\"\n"
        );
        assert_eq!(parse_rss_log(&text, p()).expect("reads back"), vec![odd]);
    }

    #[test]
    fn writers_write_the_formats_the_readers_read() {
        let mut w = RssLogWriter::new(Vec::new(), false).expect("in memory");
        let m = Measurement {
            t_s: 1.5,
            position: [2.0, -3.25],
            rss_dbm: -71.5,
            bssid: Some("ignored without the column".into()),
        };
        w.write(&m).expect("in memory");
        let text = String::from_utf8(w.into_inner().expect("in memory")).expect("utf-8");
        assert_eq!(text, "t,x,y,rss_dbm\n1.5,2.0,-3.25,-71.5\n");
        let back = parse_rss_log(&text, p()).expect("valid");
        assert_eq!(back[0].bssid, None);
        let mut out = Vec::new();
        let pr = Prediction {
            mean_dbm: -60.0,
            var_db2: 0.5,
        };
        write_predictions(&mut out, &[([1.0, 2.0], pr)]).expect("in memory");
        assert_eq!(
            String::from_utf8(out).expect("utf-8"),
            "x,y,mean,var\n1.0,2.0,-60.0,0.5\n"
        );
    }

    #[test]
    fn indented_comments_and_blank_lines_are_skipped_everywhere() {
        let text = "\n  # a note\nx,y\n   \n1,2\n  # another\n\n3,4\n";
        let pts = parse_points(text, p()).expect("valid");
        assert_eq!(pts, vec![[1.0, 2.0], [3.0, 4.0]]);
        let e = parse_points("# c\nx,y\n1,2\n5,oops\n", p()).expect_err("must fail");
        assert_eq!(e.line, 4, "{e}");
    }

    #[test]
    fn radio_maps_read_back_what_was_written_and_irregular_ones_are_refused() {
        let grid = GridSpec::covering([0.25, 0.25], [1.75, 0.75], 4, 2);
        let rows: Vec<(Point, Prediction)> = grid
            .centers()
            .enumerate()
            .map(|(k, c)| {
                (
                    c,
                    Prediction {
                        mean_dbm: -50.0 - k as f64,
                        var_db2: 0.5 * k as f64,
                    },
                )
            })
            .collect();
        let mut text = Vec::new();
        write_predictions(&mut text, &rows).expect("write");
        let text = String::from_utf8(text).expect("utf8");
        let map = parse_radio_map(&text, Path::new("MAP.csv")).expect("regular");
        assert_eq!(map.grid().len(), 8);
        for (c, pr) in &rows {
            let k = map.grid().cell_of(*c).map(|(i, j)| map.grid().index(i, j));
            let k = k.expect("inside");
            assert_eq!(map.mean()[k], pr.mean_dbm);
            assert_eq!(map.var()[k], pr.var_db2);
        }
        // One row short, one row twice, one variance negative: refused, naming the file.
        let lines: Vec<&str> = text.lines().collect();
        let short = lines[..lines.len() - 1].join("\n");
        let twice = format!("{}\n{}", lines[..lines.len() - 1].join("\n"), lines[1]);
        let negative = text.replacen(",0.5\n", ",-0.5\n", 1);
        for bad in [short, twice, negative] {
            let e = parse_radio_map(&bad, Path::new("MAP.csv")).expect_err("bad map");
            assert!(e.to_string().starts_with("MAP.csv:"), "{e}");
        }
    }
}
