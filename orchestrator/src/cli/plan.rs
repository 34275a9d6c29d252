//! `orchestrator plan`: one shortest path on a map, with its cost and features.

use anyhow::{Context, Result};
use planner::{Lattice, Planner, Pose, HEADINGS};
use serde_json::json;

use crate::exit::input;
use planner::WorldArgs;

/// Options of `orchestrator plan`.
#[derive(Debug, clap::Args)]
pub struct PlanArgs {
    /// Start pose `COL,ROW,HEADING` (heading 0 east, 1 north, 2 west, 3 south; a primitive
    /// file's headings are `0..N` counter-clockwise from east).
    #[arg(long)]
    pub from: String,
    /// Goal pose `COL,ROW,HEADING`; the path must arrive with that heading.
    #[arg(long)]
    pub to: String,
    /// Print JSON instead of text.
    #[arg(long)]
    pub json: bool,
    /// The map and the primitive set.
    #[command(flatten)]
    pub world: WorldArgs,
}

/// Parse `COL,ROW,HEADING` for the flag `flag`, on a lattice of `headings` headings.
pub fn parse_pose(flag: &str, s: &str, headings: usize) -> Result<Pose> {
    let parts: Vec<&str> = s.split(',').map(str::trim).collect();
    let nums: Option<Vec<usize>> = parts.iter().map(|p| p.parse().ok()).collect();
    match nums.as_deref() {
        Some(&[col, row, heading]) if heading < headings => Ok(Pose { col, row, heading }),
        _ if headings == HEADINGS => Err(input(format!(
            "{flag} {s:?}: expected COL,ROW,HEADING with whole numbers and HEADING 0 (east), 1 (north), 2 (west) or 3 (south)"
        ))),
        _ => Err(input(format!(
            "{flag} {s:?}: expected COL,ROW,HEADING with whole numbers and HEADING 0 to {} (the primitive file's headings)",
            headings - 1
        ))),
    }
}

/// Plan at the prior weights (w = 1, u = 1) and print the path.
pub fn run(args: &PlanArgs) -> Result<()> {
    let (map, set) = args.world.load().map_err(input)?;
    let lattice = Lattice::build(&map, &set);
    let mut ids = Vec::new();
    for (flag, text) in [("--from", &args.from), ("--to", &args.to)] {
        let pose = parse_pose(flag, text, lattice.headings())?;
        let v = lattice.vertex(pose).ok_or_else(|| {
            input(format!(
                "{flag} {text}: outside the {} × {} map",
                map.width(),
                map.height()
            ))
        })?;
        if map.is_obstacle(map.index(pose.col, pose.row)) {
            return Err(input(format!("{flag} {text}: that cell is an obstacle")));
        }
        ids.push(v);
    }
    let (w, u) = (
        vec![1.0; lattice.cells()],
        vec![1.0; lattice.primitives().len()],
    );
    let names: Vec<String> = lattice
        .primitives()
        .iter()
        .map(|p| p.name.clone())
        .collect();
    let mut planner = Planner::new(lattice);
    let plan = planner
        .plan(&w, &u, ids[0], ids[1])
        .map_err(input)
        .context("planning failed")?;
    let poses: Vec<[usize; 3]> = plan
        .vertices
        .iter()
        .filter_map(|&v| planner.lattice().pose(v))
        .map(|p| [p.col, p.row, p.heading])
        .collect();
    if args.json {
        let out = json!({
            "cost": plan.cost,
            "length": plan.features.length(),
            "vertices": plan.vertices,
            "poses": poses,
            "env_features": plan.features.env,
            "motion_features": plan.features.motion,
            "primitives": names,
            "expanded": plan.expanded,
        });
        crate::outln!("{out}")?;
    } else {
        crate::outln!("cost      {:.6}", plan.cost)?;
        crate::outln!("length    {:.6} cells", plan.features.length())?;
        crate::outln!("vertices  {}", plan.vertices.len())?;
        let motion: Vec<String> = names
            .iter()
            .zip(&plan.features.motion)
            .filter(|(_, &t)| t > 0.0)
            .map(|(n, t)| format!("{n} {t:.3}s"))
            .collect();
        crate::outln!("motion    {}", motion.join(", "))?;
        let path: Vec<String> = poses
            .iter()
            .map(|p| format!("({},{},{})", p[0], p[1], p[2]))
            .collect();
        crate::outln!("path      {}", path.join(" "))?;
    }
    Ok(())
}
