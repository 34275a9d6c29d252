//! `orchestrator map`: what a map looks like to the planner.

use anyhow::Result;
use planner::{CostMap, Lattice, LatticeFile};

use planner::WorldArgs;

use crate::exit::input;

/// Options of `orchestrator map`.
#[derive(Debug, clap::Args)]
pub struct MapArgs {
    /// Also write the cost map (after downsampling) as a Moving AI `.map` file: `.` free,
    /// `@` obstacle (for tools that read only that format, such as the Python user package).
    #[arg(long, value_name = "FILE")]
    pub export: Option<std::path::PathBuf>,
    /// Also write the lattice (cost cells after downsampling, headings, primitives and their
    /// footprints with exact per-cell lengths) as a lattice file, JSON, version 1 (version 2
    /// for a primitive file's set): the file
    /// the orchestrator gives user commands as `--lattice PATH` (docs/USER_PROTOCOL.md,
    /// "The lattice file").
    #[arg(long, value_name = "FILE")]
    pub export_lattice: Option<std::path::PathBuf>,
    /// The map and the primitive set.
    #[command(flatten)]
    pub world: WorldArgs,
}

/// Load the map named by the flags, as bad input on failure.
pub fn load_map(map: &planner::MapSource, downsample: usize) -> Result<CostMap> {
    CostMap::load(map, downsample).map_err(input)
}

/// Print the map's size, its free cells, the lattice's vertices and edges, and draw it.
pub fn run(args: &MapArgs) -> Result<()> {
    let (map, set) = args.world.load().map_err(input)?;
    let t = std::time::Instant::now();
    let lattice = Lattice::build(&map, &set);
    let build = t.elapsed();
    crate::outln!(
        "map        {} (downsample {})",
        args.world.map,
        args.world.downsample
    )?;
    if !args.world.primitives.is_paper() {
        crate::outln!(
            "primitives {}: {} headings, {} motions in {} classes",
            args.world.primitives,
            set.headings(),
            lattice.times().len(),
            set.len()
        )?;
    }
    crate::outln!(
        "size       {} × {} = {} cells",
        map.width(),
        map.height(),
        map.cells()
    )?;
    crate::outln!(
        "free       {} cells ({:.1} %)",
        map.free_cells(),
        100.0 * map.free_cells() as f64 / map.cells() as f64
    )?;
    crate::outln!("vertices   {}", lattice.num_vertices())?;
    crate::outln!("edges      {}", lattice.num_edges())?;
    crate::outln!("lattice    built in {:.1} ms", build.as_secs_f64() * 1e3)?;
    if let Some(path) = &args.export {
        std::fs::write(path, movingai_text(&map))
            .map_err(|e| input(format!("--export {}: cannot write: {e}", path.display())))?;
        crate::outln!("exported   {}", path.display())?;
    }
    if let Some(path) = &args.export_lattice {
        LatticeFile::new(
            &map,
            &lattice,
            &args.world.map.to_string(),
            args.world.downsample,
        )
        .write(path)
        .map_err(|e| input(format!("--export-lattice {e}")))?;
        crate::outln!("lattice    {}", path.display())?;
    }
    crate::outln!()?;
    crate::out!("{}", draw(&map, 120))?;
    Ok(())
}

/// The cost map as a Moving AI map (`type octile`, `height`, `width`, `map`, rows of `.` / `@`).
pub fn movingai_text(map: &CostMap) -> String {
    let mut s = format!(
        "type octile\nheight {}\nwidth {}\nmap\n",
        map.height(),
        map.width()
    );
    for row in 0..map.height() {
        for col in 0..map.width() {
            s.push(if map.is_obstacle(map.index(col, row)) {
                '@'
            } else {
                '.'
            });
        }
        s.push('\n');
    }
    s
}

/// The map as text (`#` obstacle, `.` free), scaled down to at most `max_cols` columns, with
/// the cells' coordinates: a ruler of column numbers on top (every tenth character, the column
/// of the first cell it covers) and each line's row on the left, so that `--from COL,ROW,H` and
/// `--to` can be read off it.
pub fn draw(map: &CostMap, max_cols: usize) -> String {
    let step = map.width().div_ceil(max_cols.max(1)).max(1);
    let cols: Vec<usize> = (0..map.width()).step_by(step).collect();
    let margin = format!("{}", map.height().saturating_sub(1)).len().max(3) + 2;
    let mut ruler = vec![' '; cols.len() + 8];
    for (i, &col) in cols.iter().enumerate().step_by(10) {
        for (k, ch) in col.to_string().chars().enumerate() {
            if let Some(slot) = ruler.get_mut(i + k) {
                *slot = ch;
            }
        }
    }
    let ruler: String = ruler.into_iter().collect();
    let mut s = format!("{}{}\n", " ".repeat(margin), ruler.trim_end());
    for row in (0..map.height()).step_by(step) {
        s += &format!("{row:>w$}  ", w = margin - 2);
        for &col in &cols {
            let blocked = (row..(row + step).min(map.height()))
                .flat_map(|r| (col..(col + step).min(map.width())).map(move |c| (c, r)))
                .filter(|&(c, r)| map.is_obstacle(map.index(c, r)))
                .count();
            let total = step.min(map.width() - col) * step.min(map.height() - row);
            s.push(if 2 * blocked > total { '#' } else { '.' });
        }
        s.push('\n');
    }
    if step > 1 {
        s += &format!("(each character: {step} × {step} cells; columns and rows count cells)\n");
    } else {
        s += "(columns and rows count cells: --from COL,ROW,HEADING)\n";
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_drawing_has_column_and_row_numbers() {
        let text = draw(&CostMap::campus(), 120);
        let lines: Vec<&str> = text.lines().collect();
        assert_eq!(
            lines[0],
            format!(
                "{}0         10        20        30        40        50        60",
                " ".repeat(5)
            )
        );
        assert!(lines[1].starts_with("  0  #"), "{}", lines[1]);
        assert!(lines[43].starts_with(" 42  #"), "{}", lines[43]);
        // the cell a row and column name is the one drawn there
        let map = CostMap::campus();
        let (col, row) = (17, 7);
        let ch = lines[1 + row].as_bytes()[5 + col] as char;
        assert_eq!(ch == '#', map.is_obstacle(map.index(col, row)));
    }
}
