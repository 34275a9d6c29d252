//! Netpbm grey maps (PGM): binary `P5` and ASCII `P2`, with `#` comments in the header.

use std::path::Path;

use super::grid::MapError;

/// A decoded grey image, row 0 on top.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct GreyImage {
    /// Columns.
    pub width: usize,
    /// Rows.
    pub height: usize,
    /// The header's maximum value (1 to 65535).
    pub max_value: u32,
    /// `values[row * width + col]`, each at most `max_value`.
    pub values: Vec<u32>,
}

/// Decode PGM bytes; `path` names the source in errors.
pub fn parse(bytes: &[u8], path: &Path) -> Result<GreyImage, MapError> {
    let err = |m: String| MapError::format(path, None, m);
    if bytes.is_empty() {
        return Err(err("is empty: expected a PGM image (P2 or P5)".into()));
    }
    let binary = match bytes.get(..2) {
        Some(b"P5") => true,
        Some(b"P2") => false,
        _ => {
            return Err(err(format!(
                "bad PGM magic {:?}: expected P5 (binary) or P2 (ASCII)",
                String::from_utf8_lossy(&bytes[..bytes.len().min(2)])
            )))
        }
    };
    let mut pos = 2;
    let mut header = [0u64; 3];
    for (k, name) in ["width", "height", "maximum value"].iter().enumerate() {
        header[k] = next_number(bytes, &mut pos)
            .ok_or_else(|| err(format!("PGM header: missing or bad {name}")))?;
    }
    let [width, height, max_value] = header;
    if width == 0 || height == 0 || width > 1 << 16 || height > 1 << 16 {
        return Err(err(format!(
            "PGM size {width} × {height}: expected 1 to 65536 pixels a side"
        )));
    }
    if max_value == 0 || max_value > 65535 {
        return Err(err(format!(
            "PGM maximum value {max_value}: expected 1 to 65535"
        )));
    }
    let (width, height, max_value) = (width as usize, height as usize, max_value as u32);
    let n = width * height;
    let mut values = Vec::with_capacity(n);
    if binary {
        // Exactly one whitespace byte separates the header from the pixels.
        pos += 1;
        let bpp = if max_value > 255 { 2 } else { 1 };
        let data = bytes.get(pos..).unwrap_or_default();
        if data.len() < n * bpp {
            return Err(err(format!(
                "truncated PGM: {} bytes of pixels, expected {} for {width} × {height}",
                data.len(),
                n * bpp
            )));
        }
        for i in 0..n {
            let v = if bpp == 1 {
                data[i] as u32
            } else {
                u16::from_be_bytes([data[2 * i], data[2 * i + 1]]) as u32
            };
            values.push(v);
        }
    } else {
        for i in 0..n {
            let v = next_number(bytes, &mut pos).ok_or_else(|| {
                err(format!(
                    "truncated or bad ASCII PGM: pixel {i} missing, expected {n} values"
                ))
            })?;
            values.push(v as u32);
        }
    }
    if let Some(i) = values.iter().position(|&v| v > max_value) {
        return Err(err(format!(
            "pixel {i} has value {} above the header's maximum {max_value}",
            values[i]
        )));
    }
    Ok(GreyImage {
        width,
        height,
        max_value,
        values,
    })
}

/// The next decimal number after whitespace and `#` comments; `pos` ends just after its digits.
fn next_number(bytes: &[u8], pos: &mut usize) -> Option<u64> {
    loop {
        match bytes.get(*pos)? {
            b'#' => {
                while *bytes.get(*pos)? != b'\n' {
                    *pos += 1;
                }
            }
            c if c.is_ascii_whitespace() => *pos += 1,
            _ => break,
        }
    }
    let start = *pos;
    while bytes.get(*pos).is_some_and(u8::is_ascii_digit) {
        *pos += 1;
    }
    if *pos == start || *pos - start > 12 {
        return None;
    }
    std::str::from_utf8(&bytes[start..*pos]).ok()?.parse().ok()
}
