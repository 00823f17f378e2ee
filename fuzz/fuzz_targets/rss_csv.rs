//! RSS logs, query points and radio maps (the oracle's `--oracle-map`) are outside text (recorded on robots, edited by people): any bytes
//! give rows or an error naming a line inside the file, never a panic, and every row read is
//! finite and survives a write and a second read unchanged.
#![no_main]

use std::path::Path;

use libfuzzer_sys::fuzz_target;
use radio::tool::csv::{RssLogWriter, parse_points, parse_radio_map, parse_rss_log};

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    let path = Path::new("FUZZ.csv");
    let lines = text.lines().count().max(1);
    match parse_rss_log(text, path) {
        Ok(rows) => {
            assert!(!rows.is_empty());
            let mut w = RssLogWriter::new(Vec::new(), true).expect("in memory");
            for m in &rows {
                assert!(m.t_s.is_finite() && m.rss_dbm.is_finite());
                assert!(m.position.iter().all(|v| v.is_finite()));
                w.write(m).expect("finite rows are written");
            }
            let again = String::from_utf8(w.into_inner().expect("in memory")).expect("utf-8");
            assert_eq!(parse_rss_log(&again, path).expect("reads back"), rows);
        }
        Err(e) => assert!((1..=lines + 1).contains(&e.line), "{e}"),
    }
    if let Err(e) = parse_points(text, path) {
        assert!((1..=lines + 1).contains(&e.line), "{e}");
    }
    match parse_radio_map(text, path) {
        // A map read is a full regular grid with a usable normalisation.
        Ok(map) => {
            assert!(map.grid().len() >= 4);
            assert!(map.mean().len() == map.grid().len() && map.var().len() == map.grid().len());
            assert!(map.var().iter().all(|v| *v >= 0.0));
            assert!(radio::wmg::RssField::prior_var(&map) > 0.0);
        }
        Err(e) => assert!((1..=lines + 1).contains(&e.line), "{e}"),
    }
});
