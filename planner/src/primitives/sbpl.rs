//! SBPL motion primitive files (`.mprim`).
//!
//! Header: `resolution_m:`, optionally `min_turning_radius_m:`, `numberofangles:`, optionally
//! one `angle:i value` line per heading (non-uniform headings; without them heading `i` is at
//! `2πi / N`), then `totalnumberofprimitives:`. Each primitive: `primID:`, `startangle_c:`,
//! `endpose_c: dx dy θ` (cells in the world frame, x east and y north; `θ` is the end heading's
//! index, taken modulo `N`, as SBPL's generators write it), `additionalactioncostmult:`,
//! optionally `turning_radius:`, `intermediateposes: K` and `K` lines `x y θ` in metres and
//! radians, the first the start pose. The motion class is the `primID` (SBPL numbers the same
//! motion alike at every start heading); `additionalactioncostmult` multiplies the travel time.
//!
//! A primitive is loaded when SBPL loads it: its last intermediate pose, measured from the start
//! cell's centre, lies in the `endpose_c` cell and its yaw is nearest (among the headings) the
//! end heading. It then ends on that lattice point: the swept path runs through the
//! intermediate poses as given to the end cell's centre, the last pose moved there, and the
//! swept cells and length are taken from that path.

use std::f64::consts::TAU;
use std::path::Path;

use super::raw::{build_set, ClassKey, PrimitiveFileError, RawMotion};
use super::set::PrimitiveSet;

/// The heading whose angle is nearest `yaw` (SBPL's `ContTheta2DiscNew`).
fn nearest_heading(angles: &[f64], yaw: f64) -> usize {
    let off = |a: f64| super::raw::wrap_angle(yaw - a).abs();
    (0..angles.len())
        .min_by(|&i, &j| off(angles[i]).total_cmp(&off(angles[j])))
        .unwrap_or(0)
}

/// The lines of a file with their 1-based numbers, blank lines skipped.
struct Lines<'a> {
    path: &'a Path,
    lines: std::iter::Peekable<Box<dyn Iterator<Item = (usize, &'a str)> + 'a>>,
    last: usize,
}

impl<'a> Lines<'a> {
    fn new(text: &'a str, path: &'a Path) -> Self {
        let it: Box<dyn Iterator<Item = (usize, &'a str)> + 'a> = Box::new(
            text.lines()
                .enumerate()
                .map(|(i, l)| (i + 1, l.trim()))
                .filter(|(_, l)| !l.is_empty()),
        );
        Self {
            path,
            lines: it.peekable(),
            last: 0,
        }
    }

    fn err(&self, line: usize, m: impl Into<String>) -> PrimitiveFileError {
        PrimitiveFileError::new(self.path, Some(line), m)
    }

    /// The next line, which must start with `key` (e.g. `primID:`); its values after the key.
    fn keyed(&mut self, key: &str) -> Result<(usize, Vec<&'a str>), PrimitiveFileError> {
        match self.lines.next() {
            None => Err(self.err(
                self.last + 1,
                format!("the file ends here: expected `{key}` (the file is truncated)"),
            )),
            Some((n, l)) => {
                self.last = n;
                match l.strip_prefix(key) {
                    Some(rest) => Ok((n, rest.split_whitespace().collect())),
                    None => Err(self.err(n, format!("found `{l}`: expected `{key}`"))),
                }
            }
        }
    }

    /// Whether the next line starts with `key`.
    fn peek_is(&mut self, key: &str) -> bool {
        matches!(self.lines.peek(), Some((_, l)) if l.starts_with(key))
    }

    /// The next line as `count` values.
    fn values(
        &mut self,
        what: &str,
        count: usize,
    ) -> Result<(usize, Vec<f64>), PrimitiveFileError> {
        match self.lines.next() {
            None => Err(self.err(
                self.last + 1,
                format!("the file ends here: expected {what} (the file is truncated)"),
            )),
            Some((n, l)) => {
                self.last = n;
                let v: Vec<&str> = l.split_whitespace().collect();
                let nums: Option<Vec<f64>> = v.iter().map(|s| s.parse().ok()).collect();
                match nums {
                    Some(x) if x.len() == count && x.iter().all(|f: &f64| f.is_finite()) => {
                        Ok((n, x))
                    }
                    _ => Err(self.err(
                        n,
                        format!("found `{l}`: expected {what}, {count} finite numbers"),
                    )),
                }
            }
        }
    }
}

fn one<T: std::str::FromStr>(
    lines: &Lines<'_>,
    (n, v): (usize, Vec<&str>),
    key: &str,
    what: &str,
) -> Result<T, PrimitiveFileError> {
    match v.as_slice() {
        [x] => x
            .parse()
            .map_err(|_| lines.err(n, format!("`{key} {x}`: expected {what}"))),
        _ => Err(lines.err(
            n,
            format!("`{key}` with {} values: expected {what}", v.len()),
        )),
    }
}

/// Parse `.mprim` text; `path` names the file in errors; `omega` is the angular speed of turns
/// in place (rad/s).
pub fn parse(text: &str, path: &Path, omega: f64) -> Result<PrimitiveSet, PrimitiveFileError> {
    let mut lines = Lines::new(text, path);
    let l = lines.keyed("resolution_m:")?;
    let res_line = l.0;
    let res: f64 = one(&lines, l, "resolution_m:", "metres per cell")?;
    if !(res.is_finite() && res > 0.0) {
        return Err(lines.err(
            res_line,
            format!("resolution_m {res}: expected a positive number of metres"),
        ));
    }
    if lines.peek_is("min_turning_radius_m:") {
        let l = lines.keyed("min_turning_radius_m:")?;
        let _: f64 = one(&lines, l, "min_turning_radius_m:", "metres")?;
    }
    let l = lines.keyed("numberofangles:")?;
    let n_line = l.0;
    let n: usize = one(&lines, l, "numberofangles:", "a whole number of headings")?;
    if n == 0 || n > 4096 {
        return Err(lines.err(
            n_line,
            format!("numberofangles {n}: expected 1 to 4096 headings"),
        ));
    }
    let mut angles: Vec<f64> = (0..n).map(|i| TAU * i as f64 / n as f64).collect();
    if lines.peek_is("angle:") {
        for (i, angle) in angles.iter_mut().enumerate() {
            let (ln, v) = lines.keyed("angle:")?;
            let parsed = match v.as_slice() {
                [idx, a] if idx.parse::<usize>().ok() == Some(i) => a.parse::<f64>().ok(),
                _ => None,
            };
            match parsed {
                Some(a) if a.is_finite() => *angle = a,
                _ => {
                    return Err(lines.err(
                        ln,
                        format!(
                            "expected `angle:{i} RADIANS` (one line per heading, numberofangles {n}, in order)"
                        ),
                    ))
                }
            }
        }
        if lines.peek_is("angle:") {
            let (ln, _) = lines.keyed("angle:")?;
            return Err(lines.err(
                ln,
                format!("one `angle:` line too many: numberofangles is {n}"),
            ));
        }
    }
    let l = lines.keyed("totalnumberofprimitives:")?;
    let total: usize = one(&lines, l, "totalnumberofprimitives:", "a whole number")?;
    let mut raw = Vec::with_capacity(total.min(1 << 16));
    for _ in 0..total {
        let l = lines.keyed("primID:")?;
        let line = l.0;
        let id: u32 = one(&lines, l, "primID:", "a whole number")?;
        let l = lines.keyed("startangle_c:")?;
        let sl = l.0;
        let start: usize = one(&lines, l, "startangle_c:", "a heading index")?;
        if start >= n {
            return Err(lines.err(sl, format!("startangle_c {start}: expected 0 to {}", n - 1)));
        }
        let label = format!("primID {id} at startangle_c {start}");
        let (el, ev) = lines.keyed("endpose_c:")?;
        let end: Option<Vec<i64>> = ev.iter().map(|s| s.parse().ok()).collect();
        let (dx, dy, dt) = match end.as_deref() {
            Some(&[a, b, c]) => (a, b, c),
            _ => {
                return Err(lines.err(
                    el,
                    format!("{label}: expected `endpose_c: DX DY THETA`, three whole numbers"),
                ))
            }
        };
        let l = lines.keyed("additionalactioncostmult:")?;
        let ml = l.0;
        let mult: f64 = one(&lines, l, "additionalactioncostmult:", "a number")?;
        if !(mult.is_finite() && mult > 0.0) {
            return Err(lines.err(
                ml,
                format!("{label}: additionalactioncostmult {mult}: expected a positive number"),
            ));
        }
        if lines.peek_is("turning_radius:") {
            let l = lines.keyed("turning_radius:")?;
            let _: f64 = one(&lines, l, "turning_radius:", "metres")?;
        }
        let l = lines.keyed("intermediateposes:")?;
        let pl = l.0;
        let count: usize = one(&lines, l, "intermediateposes:", "a whole number of poses")?;
        if count == 0 || count > 100_000 {
            return Err(lines.err(
                pl,
                format!("{label}: intermediateposes {count}: expected 1 to 100000 poses"),
            ));
        }
        let mut poses = Vec::with_capacity(count);
        for _ in 0..count {
            let (_, v) = lines.values("an intermediate pose `x y theta`", 3)?;
            poses.push((v[0], v[1], v[2]));
        }
        let end_heading = dt.rem_euclid(n as i64) as usize;
        // SBPL's own rule (`ReadinMotionPrimitive`): the last intermediate pose, from the start
        // cell's centre, must lie in the end cell and its yaw be nearest the end heading.
        let (lx, ly, lyaw) = poses[poses.len() - 1];
        let cell = |v: f64| (0.5 + v / res).floor() as i64;
        let nearest = nearest_heading(&angles, lyaw);
        if (cell(lx), cell(ly), nearest) != (dx, dy, end_heading) {
            return Err(lines.err(
                line,
                format!(
                    "{label}: its last intermediate pose ({lx}, {ly}, {lyaw}) lies in cell ({}, {}) at heading {nearest} (the nearest to its yaw), not endpose_c ({dx}, {dy}, {end_heading}): SBPL refuses it too",
                    cell(lx),
                    cell(ly)
                ),
            ));
        }
        // The motion ends on the lattice point SBPL takes it to: the end cell's centre, facing
        // the end heading.
        let last = poses.len() - 1;
        poses[last] = (dx as f64 * res, dy as f64 * res, angles[end_heading]);
        let end_heading = dt.rem_euclid(n as i64) as usize;
        raw.push(RawMotion {
            label,
            line: Some(line),
            start,
            end_heading,
            poses,
            in_place: dx == 0 && dy == 0,
            time_factor: mult,
            key: ClassKey::Id(id),
        });
    }
    if let Some((ln, l)) = lines.lines.next() {
        return Err(lines.err(
            ln,
            format!("found `{l}` after all {total} primitives: expected the end of the file (totalnumberofprimitives {total})"),
        ));
    }
    build_set(path, res, &angles, raw, omega)
}
