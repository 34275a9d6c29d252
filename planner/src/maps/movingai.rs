//! The Moving AI grid map format (`type octile`, `height H`, `width W`, `map`, then H rows).

use std::path::Path;

use super::grid::{MapError, Occupancy, OccupancyGrid};

/// What a Moving AI terrain character means: `.` `G` `S` are passable (`S`, swamp, is treated
/// as passable), `@` `O` `T` `W` are not (`W`, water, is treated as impassable).
pub fn terrain(c: char) -> Option<Occupancy> {
    match c {
        '.' | 'G' | 'S' => Some(Occupancy::Free),
        '@' | 'O' | 'T' | 'W' => Some(Occupancy::Occupied),
        _ => None,
    }
}

/// Parse Moving AI text; `path` names the source in errors. The `type` line may be missing, as
/// in some real files; `height` and `width` may come in either order.
pub fn parse(text: &str, path: &Path) -> Result<OccupancyGrid, MapError> {
    let mut lines = text.lines().enumerate().map(|(i, l)| (i + 1, l.trim_end()));
    let mut width = None;
    let mut height = None;
    let mut saw_map = false;
    for (no, line) in lines.by_ref() {
        let line = line.trim();
        if line.is_empty() {
            continue;
        }
        let mut words = line.split_whitespace();
        let key = words.next().unwrap_or_default();
        let value = words.next();
        match (key, value) {
            ("type", Some(_)) => {}
            ("height", Some(v)) => height = Some(parse_dim(v, "height", path, no)?),
            ("width", Some(v)) => width = Some(parse_dim(v, "width", path, no)?),
            ("map", None) => {
                saw_map = true;
                break;
            }
            _ => {
                return Err(MapError::format(
                    path,
                    Some(no),
                    format!(
                        "unexpected header line `{line}`: expected `type T`, `height H`, `width W` or `map`"
                    ),
                ))
            }
        }
    }
    if !saw_map {
        return Err(MapError::format(
            path,
            None,
            "no `map` line: expected a header `height H`, `width W`, `map` before the rows (empty or truncated file?)",
        ));
    }
    let height =
        height.ok_or_else(|| MapError::format(path, None, "header has no `height` line"))?;
    let width = width.ok_or_else(|| MapError::format(path, None, "header has no `width` line"))?;
    let mut cells = Vec::with_capacity(width * height);
    let mut rows = 0;
    let mut last_line = 0;
    for (no, line) in lines {
        last_line = no;
        if rows == height {
            if line.trim().is_empty() {
                continue;
            }
            return Err(MapError::format(
                path,
                Some(no),
                format!("more rows than the header's height {height}"),
            ));
        }
        let chars: Vec<char> = line.chars().collect();
        if chars.len() != width {
            return Err(MapError::format(
                path,
                Some(no),
                format!(
                    "row {rows} has {} characters, expected width {width}",
                    chars.len()
                ),
            ));
        }
        for (col, &c) in chars.iter().enumerate() {
            let occ = terrain(c).ok_or_else(|| {
                MapError::format(
                    path,
                    Some(no),
                    format!(
                        "unknown terrain character {c:?} in column {col}: expected one of . G S @ O T W"
                    ),
                )
            })?;
            cells.push(occ);
        }
        rows += 1;
    }
    if rows < height {
        return Err(MapError::format(
            path,
            Some(last_line.max(1)),
            format!("truncated: {rows} rows, expected height {height}"),
        ));
    }
    Ok(OccupancyGrid {
        width,
        height,
        cells,
    })
}

fn parse_dim(v: &str, what: &str, path: &Path, line: usize) -> Result<usize, MapError> {
    match v.parse::<usize>() {
        Ok(n) if n > 0 && n <= 1 << 16 => Ok(n),
        _ => Err(MapError::format(
            path,
            Some(line),
            format!("`{what} {v}`: expected a whole number from 1 to 65536"),
        )),
    }
}
