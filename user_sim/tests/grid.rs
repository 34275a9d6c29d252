//! The weight grid file format: round trip and errors that name file, line and column.

mod common;

use std::path::Path;

use planner::CostMap;
use user_sim::{format_grid, parse_grid, read_grid_file, write_grid_file};
use user_sim::{HiddenPreferences, MotionPreferences, UserError};

#[test]
fn grid_file_round_trips_exactly() {
    let dir = common::temp_dir("grid-round-trip");
    let map = CostMap::campus();
    let w: Vec<f64> = (0..map.cells())
        .map(|j| match j % 5 {
            0 => 1.0,
            1 => 0.1 + j as f64 / 7.0,
            2 => 0.0,
            3 => 1.0 / 3.0,
            _ => 9.999_999_999_9,
        })
        .collect();
    let path = dir.join("w.csv");
    write_grid_file(&path, &w, map.width()).expect("write");
    let back = read_grid_file(&path, map.width(), map.height()).expect("read");
    assert_eq!(back, w);
    let u = MotionPreferences::default().weights(&planner::PrimitiveSet::paper());
    let hidden = HiddenPreferences::from_grid_file(&path, &map, u).expect("prefs");
    assert_eq!(hidden.w(), &w[..]);
    // Comments, blank lines and spaces are allowed.
    let text = "# a 3 × 2 grid\n\n 1, 2.5 ,0 # first row\n# between\n3e-1,\t4,5\n";
    let g = parse_grid(text, Path::new("x.csv"), 3, 2).expect("parse");
    assert_eq!(g, vec![1.0, 2.5, 0.0, 0.3, 4.0, 5.0]);
}

fn grid_error(text: &str, w: usize, h: usize) -> (usize, usize, String) {
    match parse_grid(text, Path::new("bad.csv"), w, h) {
        Err(e @ UserError::GridFormat { .. }) => {
            let s = e.to_string();
            assert!(s.starts_with("bad.csv:"), "{s}");
            match e {
                UserError::GridFormat {
                    line,
                    column,
                    message,
                    ..
                } => (line, column, message),
                _ => unreachable!(),
            }
        }
        other => panic!("expected a grid format error for {text:?}, got {other:?}"),
    }
}

#[test]
fn malformed_grid_files_name_file_line_and_column() {
    // Too few numbers on line 3.
    let (line, _, msg) = grid_error("# c\n1,1,1\n1,1\n", 3, 2);
    assert_eq!(line, 3);
    assert!(msg.contains("expected 3"), "{msg}");
    // Too many numbers on line 1, at the fourth field (column 7).
    let (line, column, msg) = grid_error("1,1,1,1\n1,1,1\n", 3, 2);
    assert_eq!((line, column), (1, 7));
    assert!(
        msg.contains("4 numbers") && msg.contains("expected 3"),
        "{msg}"
    );
    // A negative number at line 2, column 3.
    let (line, column, msg) = grid_error("1,1,1\n1,-2,1\n", 3, 2);
    assert_eq!((line, column), (2, 3));
    assert!(msg.contains("≥ 0"), "{msg}");
    // Not a number.
    let (line, column, msg) = grid_error("1,1,1\n1,1,abc\n", 3, 2);
    assert_eq!((line, column), (2, 5));
    assert!(msg.contains("`abc` is not a number"), "{msg}");
    // Not finite, empty field, too many lines.
    assert_eq!(grid_error("1,inf,1\n1,1,1\n", 3, 2).0, 1);
    assert_eq!(grid_error("1,,1\n1,1,1\n", 3, 2).1, 3);
    assert_eq!(grid_error("1,1,1\n1,1,1\n1,1,1\n", 3, 2).0, 3);
    // Too few lines: the file is named.
    match parse_grid("1,1,1\n", Path::new("short.csv"), 3, 2) {
        Err(e @ UserError::File { .. }) => {
            let s = e.to_string();
            assert!(s.contains("short.csv") && s.contains("expected 2"), "{s}");
        }
        other => panic!("expected a file error, got {other:?}"),
    }
}

#[test]
fn missing_grid_file_and_bad_shapes() {
    let dir = common::temp_dir("grid-missing");
    let path = dir.join("nope.csv");
    let e = read_grid_file(&path, 2, 2).expect_err("missing");
    assert!(e.to_string().contains("nope.csv"), "{e}");
    assert!(format_grid(&[1.0; 5], 2).is_err());
    assert!(format_grid(&[1.0; 4], 0).is_err());
}
