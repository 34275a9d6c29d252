//! The weight grid file: hidden cell weights `w*` written out cell by cell.
//!
//! # Format
//! Plain UTF-8 text, one map row per line, in map order (row 0, the top row, first):
//! - a data line holds exactly `W` numbers separated by commas (spaces or tabs around a number
//!   are allowed); each is a finite decimal number `≥ 0` as Rust's `f64` parser reads it
//!   (`1`, `0.25`, `2.5e-1`), the weight `w_j` of cell `j = row * W + col`;
//! - `#` starts a comment that runs to the end of the line; lines that are empty or hold only a
//!   comment are skipped;
//! - there are exactly `H` data lines.
//!
//! `W × H` is the size of the cost map the weights are for. Obstacle cells need a number too (it
//! is never used: no edge passes through an obstacle). Errors name the file, the 1-based line and
//! character column, and what was expected. [`format_grid`] writes numbers in Rust's shortest
//! round-trip form, so reading a written file gives back the same weights exactly.

use std::path::Path;

use crate::error::UserError;

/// Parse weight grid `text` (read from `path`, which is only used in errors) for a map of
/// `width × height` cells.
pub fn parse_grid(
    text: &str,
    path: &Path,
    width: usize,
    height: usize,
) -> Result<Vec<f64>, UserError> {
    let err = |line: usize, column: usize, message: String| UserError::GridFormat {
        path: path.to_path_buf(),
        line,
        column,
        message,
    };
    let mut w = Vec::with_capacity(width * height);
    let mut rows = 0;
    for (i, raw) in text.lines().enumerate() {
        let line_no = i + 1;
        let data = match raw.find('#') {
            Some(k) => &raw[..k],
            None => raw,
        };
        if data.trim().is_empty() {
            continue;
        }
        rows += 1;
        if rows > height {
            return Err(err(
                line_no,
                1,
                format!(
                    "data line {rows}: expected exactly {height} data lines (the map's height)"
                ),
            ));
        }
        let mut offset = 0;
        let mut fields = 0;
        for field in data.split(',') {
            fields += 1;
            let lead = field.len() - field.trim_start().len();
            let column = data[..offset + lead].chars().count() + 1;
            offset += field.len() + 1;
            let token = field.trim();
            if fields > width {
                return Err(err(
                    line_no,
                    column,
                    format!(
                        "{} numbers on this line: expected {width} (the map's width)",
                        data.split(',').count()
                    ),
                ));
            }
            if token.is_empty() {
                return Err(err(
                    line_no,
                    column,
                    format!("field {fields} is empty: expected a number ≥ 0"),
                ));
            }
            let value: f64 = token.parse().map_err(|_| {
                err(
                    line_no,
                    column,
                    format!("field {fields} `{token}` is not a number: expected a number ≥ 0"),
                )
            })?;
            if !value.is_finite() || value < 0.0 {
                return Err(err(
                    line_no,
                    column,
                    format!("field {fields} is {token}: expected a finite number ≥ 0"),
                ));
            }
            w.push(value);
        }
        if fields < width {
            return Err(err(
                line_no,
                data.trim_end().chars().count() + 1,
                format!("{fields} numbers on this line: expected {width} (the map's width)"),
            ));
        }
    }
    if rows < height {
        return Err(UserError::File {
            path: path.to_path_buf(),
            message: format!(
                "{rows} data lines: expected {height} (the map's height) of {width} numbers each"
            ),
        });
    }
    Ok(w)
}

/// Read a weight grid file for a map of `width × height` cells.
pub fn read_grid_file(path: &Path, width: usize, height: usize) -> Result<Vec<f64>, UserError> {
    let bytes = std::fs::read(path).map_err(|e| UserError::Io {
        path: path.to_path_buf(),
        action: "read",
        source: e,
    })?;
    let text = String::from_utf8(bytes).map_err(|_| UserError::File {
        path: path.to_path_buf(),
        message: "is not UTF-8 text: expected a weight grid (comma-separated numbers)".into(),
    })?;
    parse_grid(&text, path, width, height)
}

/// The weight grid text of `w` for a map `width` cells wide, with a header comment.
pub fn format_grid(w: &[f64], width: usize) -> Result<String, UserError> {
    if width == 0 || !w.len().is_multiple_of(width) {
        return Err(UserError::Parameter(format!(
            "{} weights do not fill rows of {width}: expected a whole number of rows",
            w.len()
        )));
    }
    let height = w.len() / width;
    let mut s = format!("# lfc weight grid: {width} columns × {height} rows, row 0 on top\n");
    for row in w.chunks(width) {
        let line: Vec<String> = row.iter().map(|x| format!("{x}")).collect();
        s.push_str(&line.join(","));
        s.push('\n');
    }
    Ok(s)
}

/// Write `w` as a weight grid file for a map `width` cells wide.
pub fn write_grid_file(path: &Path, w: &[f64], width: usize) -> Result<(), UserError> {
    let text = format_grid(w, width)?;
    std::fs::write(path, text).map_err(|e| UserError::Io {
        path: path.to_path_buf(),
        action: "write",
        source: e,
    })
}
