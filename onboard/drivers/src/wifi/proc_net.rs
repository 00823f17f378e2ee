//! The `/proc/net/wireless` table of the wireless extensions (WEXT), parsed from raw bytes.
//!
//! The kernel writes (net/wireless/wext-proc.c):
//!
//! ```text
//! Inter-| sta-|   Quality        |   Discarded packets               | Missed | WE
//!  face | tus | link level noise |  nwid  crypt   frag  retry   misc | beacon | 22
//!  wlan0: 0000   54.  -56.  -256        0      0      0      0      0        0
//! ```
//!
//! one line per wireless interface: the status word in hex, then link quality, signal level and
//! noise level, each followed by `.` when the driver updated it since the last read (a space
//! otherwise). Level and noise are `u8` in the kernel: with `IW_QUAL_DBM` the kernel prints them
//! minus 256 (so -56 dBm is `-56`), but drivers that do not set the flag leave the raw byte
//! (`200` for -56 dBm); a positive level is therefore corrected by -256 here, since no WiFi
//! receiver hears a signal of 1 mW or more. A level of 0 (or -256, the byte 0 with the flag)
//! means the driver has no value.
//!
//! The parser takes bytes, not `str`, because the file is outside input: any bytes give either
//! entries or per-line errors, never a panic.

/// One interface's line.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ProcEntry<'a> {
    /// The interface name, as the kernel printed it.
    pub interface: &'a str,
    /// The driver's status word (driver-specific meaning).
    pub status: u16,
    /// Link quality, in the driver's own units (often out of 70 or 100).
    pub link_quality: f32,
    /// Signal level, dBm; `None` when the driver reports none.
    pub level_dbm: Option<f32>,
    /// Noise level, dBm; `None` when the driver reports none.
    pub noise_dbm: Option<f32>,
    /// Whether the driver marked the level as updated since the last read (the trailing `.`).
    pub level_updated: bool,
}

/// Why a line of the table could not be read.
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
pub enum ProcLineError {
    /// The line is not UTF-8.
    #[error("line {line}: not UTF-8")]
    NotUtf8 {
        /// 1-based line number.
        line: usize,
    },
    /// A field is missing or does not parse.
    #[error("line {line}: bad {field}")]
    BadField {
        /// 1-based line number.
        line: usize,
        /// Which field.
        field: &'static str,
    },
}

/// Every interface line of `text`, skipping the two header lines (those with `|`) and blank lines.
pub fn entries(text: &[u8]) -> impl Iterator<Item = Result<ProcEntry<'_>, ProcLineError>> {
    text.split(|&b| b == b'\n')
        .enumerate()
        .filter_map(|(i, raw)| {
            let line = i + 1;
            if raw.iter().all(u8::is_ascii_whitespace) || raw.contains(&b'|') {
                return None;
            }
            Some(parse_line(raw, line))
        })
}

/// The line of `interface`: `None` when the table has no such interface, `Some(Err)` when its
/// line is corrupt. Corrupt lines of other interfaces do not matter.
pub fn find<'a>(text: &'a [u8], interface: &str) -> Option<Result<ProcEntry<'a>, ProcLineError>> {
    entries(text).find(|e| match e {
        Ok(e) => e.interface == interface,
        // A corrupt line counts as this interface's when it starts with the name and a colon.
        Err(ProcLineError::BadField { line, .. }) | Err(ProcLineError::NotUtf8 { line }) => {
            line_starts_with(text, *line, interface)
        }
    })
}

fn line_starts_with(text: &[u8], line: usize, interface: &str) -> bool {
    text.split(|&b| b == b'\n')
        .nth(line.saturating_sub(1))
        .is_some_and(|raw| {
            let raw = trim_start(raw);
            raw.starts_with(interface.as_bytes()) && raw.get(interface.len()) == Some(&b':')
        })
}

fn trim_start(mut b: &[u8]) -> &[u8] {
    while let [first, rest @ ..] = b {
        if first.is_ascii_whitespace() {
            b = rest;
        } else {
            break;
        }
    }
    b
}

fn parse_line(raw: &[u8], line: usize) -> Result<ProcEntry<'_>, ProcLineError> {
    let text = core::str::from_utf8(raw).map_err(|_| ProcLineError::NotUtf8 { line })?;
    let bad = |field| ProcLineError::BadField { line, field };
    // Linux interface names cannot contain ':', so the first one ends the name.
    let (name, rest) = text.split_once(':').ok_or(bad("interface"))?;
    let interface = name.trim();
    if interface.is_empty() || interface.contains(char::is_whitespace) {
        return Err(bad("interface"));
    }
    let mut fields = rest.split_ascii_whitespace();
    let status = fields
        .next()
        .and_then(|s| u16::from_str_radix(s, 16).ok())
        .ok_or(bad("status"))?;
    let (link_quality, _) = fields.next().and_then(number).ok_or(bad("link"))?;
    let (level, level_updated) = fields.next().and_then(number).ok_or(bad("level"))?;
    let (noise, _) = fields.next().and_then(number).ok_or(bad("noise"))?;
    Ok(ProcEntry {
        interface,
        status,
        link_quality,
        level_dbm: dbm(level),
        noise_dbm: dbm(noise),
        level_updated,
    })
}

/// A decimal number with an optional trailing `.` (the "updated" mark); finite values only.
fn number(s: &str) -> Option<(f32, bool)> {
    let (digits, updated) = match s.strip_suffix('.') {
        Some(d) => (d, true),
        None => (s, false),
    };
    // Only what the kernel's "%d" can print (plus a fraction some out-of-tree drivers add):
    // f32::from_str would also take "inf", "nan" and exponents.
    let plain = !digits.is_empty()
        && digits
            .bytes()
            .enumerate()
            .all(|(i, b)| b.is_ascii_digit() || b == b'.' || (i == 0 && (b == b'-' || b == b'+')));
    if !plain {
        return None;
    }
    let v: f32 = digits.parse().ok()?;
    v.is_finite().then_some((v, updated))
}

/// A level field as dBm: raw unsigned bytes (1..=255) are corrected by -256; 0, -256 and values
/// outside a byte's range are "no value".
pub fn dbm(v: f32) -> Option<f32> {
    if v > 0.0 && v <= 255.0 {
        Some(v - 256.0)
    } else if v < 0.0 && v > -256.0 {
        Some(v)
    } else {
        None
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const TABLE: &[u8] = b"Inter-| sta-|   Quality        |   Discarded packets               | Missed | WE\n face | tus | link level noise |  nwid  crypt   frag  retry   misc | beacon | 22\n wlan0: 0000   54.  -56.  -256        0      0      0      0     55        0\n";

    #[test]
    fn reads_a_mac80211_line() {
        let e = find(TABLE, "wlan0").expect("present").expect("valid");
        assert_eq!(e.interface, "wlan0");
        assert_eq!(e.status, 0);
        assert_eq!(e.link_quality, 54.0);
        assert_eq!(e.level_dbm, Some(-56.0));
        assert_eq!(e.noise_dbm, None);
        assert!(e.level_updated);
        assert!(find(TABLE, "wlan1").is_none());
        assert!(find(TABLE, "wlan").is_none());
    }

    #[test]
    fn unsigned_levels_are_corrected() {
        assert_eq!(dbm(200.0), Some(-56.0));
        assert_eq!(dbm(-56.0), Some(-56.0));
        assert_eq!(dbm(0.0), None);
        assert_eq!(dbm(-256.0), None);
        assert_eq!(dbm(300.0), None);
        let e = find(b" eth1: 0001   70.  200.  161.  0 0 0 0 0 0\n", "eth1")
            .expect("present")
            .expect("valid");
        assert_eq!(
            (e.level_dbm, e.noise_dbm, e.status),
            (Some(-56.0), Some(-95.0), 1)
        );
    }

    #[test]
    fn corrupt_lines_are_errors_of_their_interface_only() {
        let t = b" wlan0: 0000   54.  oops  -256\n wlan1: 0000 40. -70. -95.\n";
        assert_eq!(
            find(t, "wlan0"),
            Some(Err(ProcLineError::BadField {
                line: 1,
                field: "level"
            }))
        );
        assert_eq!(
            find(t, "wlan1")
                .and_then(Result::ok)
                .and_then(|e| e.level_dbm),
            Some(-70.0)
        );
        for bad in ["inf", "nan", "1e3", "-", ".", "--5", ""] {
            assert_eq!(number(bad), None, "{bad}");
        }
    }

    #[test]
    fn any_bytes_never_panic() {
        let mut x: u32 = 0x1234_5678;
        let mut buf = [0u8; 96];
        for _ in 0..2000 {
            for b in buf.iter_mut() {
                x ^= x << 13;
                x ^= x >> 17;
                x ^= x << 5;
                // Bias towards the table's own characters so lines get far into the parser.
                const ALPHABET: &[u8] = b" :.-0123456789abw\n\xff";
                *b = ALPHABET[x as usize % ALPHABET.len()];
            }
            for e in entries(&buf) {
                let _ = e;
            }
            let _ = find(&buf, "w");
        }
    }
}
