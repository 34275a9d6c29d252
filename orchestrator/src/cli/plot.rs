//! `orchestrator plot DIR`: draw (or redraw) the figures of saved results.

use std::path::{Path, PathBuf};

use anyhow::{Context, Result};
use planner::{Planner, Task};

use crate::exit::InputError;
use crate::experiment::{summarise, Arm, ArmSummary, FinishedTrial};
use crate::figures::{learning_curves, map_figure, MapFigure};
use crate::results::load_state_file;
use crate::results::{hidden_of, Comparison};
use crate::trial::TrialState;
use crate::trial::World;

/// Options of `orchestrator plot`.
#[derive(Debug, clap::Args)]
pub struct PlotArgs {
    /// A results folder written by `run` or `experiment`.
    pub dir: PathBuf,
}

/// Redraw the figures of `args.dir` and list them.
pub fn run(args: &PlotArgs) -> Result<()> {
    print_drawn(&draw_all(&args.dir)?)?;
    Ok(())
}

/// Draw the figures after a run and return the files drawn; a failure (no font, say) is a
/// warning, not a lost run: the results are saved already and `orchestrator plot DIR` can draw
/// them later.
pub fn draw_or_warn(dir: &Path) -> Vec<PathBuf> {
    draw_all(dir).unwrap_or_else(|e| {
        tracing::warn!("figures not drawn: {e:#} (the results are saved; `orchestrator plot {}` draws them later)", dir.display());
        Vec::new()
    })
}

/// Print the files drawn, one `wrote FILE` line each.
pub fn print_drawn(files: &[PathBuf]) -> std::io::Result<()> {
    for f in files {
        crate::outln!("wrote {}", f.display())?;
    }
    Ok(())
}

/// Draw every figure the results in `dir` allow: one learning-curve figure per experiment (from
/// `summary.json`, or from the single trial of a `run`), and the map figure of one trial.
pub fn draw_all(dir: &Path) -> Result<Vec<PathBuf>> {
    let mut files = Vec::new();
    let summary_path = dir.join("summary.json");
    let text = std::fs::read_to_string(&summary_path).map_err(|e| {
        InputError(format!(
            "{}: cannot read ({e}); expected a folder written by `orchestrator run` or `experiment`",
            summary_path.display()
        ))
    })?;
    let value: serde_json::Value = serde_json::from_str(&text)
        .map_err(|e| InputError(format!("{}: not JSON: {e}", summary_path.display())))?;
    // The trial the map figure shows: the first learned with the QP at λ = 0.5, else the first
    // trial. States are read one at a time: a folder of 1,000 trials is never all in memory.
    let mut pick: Option<(PathBuf, TrialState)> = None;
    let state_dir = dir.join("state");
    if let Ok(entries) = std::fs::read_dir(&state_dir) {
        let mut paths: Vec<PathBuf> = entries
            .filter_map(|e| e.ok().map(|e| e.path()))
            .filter(|p| p.extension().is_some_and(|x| x == "bin"))
            .collect();
        paths.sort();
        for p in paths {
            let state = load_state_file(&p)?;
            let preferred = state.config.method != learner::Method::Naive
                && state.config.lambda == learner::DEFAULT_LAMBDA;
            if pick.is_none() || preferred {
                pick = Some((p, state));
            }
            if preferred {
                break;
            }
        }
    }
    if let Some(arms) = value.get("arms") {
        let arms: Vec<ArmSummary> = serde_json::from_value(arms.clone())
            .with_context(|| format!("{}: arms", summary_path.display()))?;
        let mut names: Vec<&str> = arms.iter().map(|a| a.experiment.as_str()).collect();
        names.dedup();
        for name in names {
            let group: Vec<&ArmSummary> = arms.iter().filter(|a| a.experiment == name).collect();
            files.extend(learning_curves(
                dir,
                &format!("curves_{name}"),
                name,
                &group,
            )?);
            files.extend(crate::figures::sweep_figures(dir, name, name, &group)?);
        }
    } else if let Some((_, state)) = &pick {
        let arm = Arm {
            name: "trial".into(),
            config: state.config.clone(),
            paper: String::new(),
            paper_medians: (None, None),
        };
        // The curves need only the state (the weights' comparison is in `summary.json`).
        let trial = FinishedTrial::of(0, state, Comparison::default());
        let s = summarise("run", &arm, std::slice::from_ref(&trial));
        files.extend(learning_curves(dir, "curves_run", "run", &[&s])?);
    }
    if let Some((path, state)) = &pick {
        let trial = path
            .file_stem()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_default();
        match map_of(state, trial)? {
            Some(f) => files.extend(f(dir)?),
            None => tracing::info!(
                "{}: no map figure: the user holds no hidden weights known here (a person not in study mode)",
                path.display()
            ),
        }
    }
    Ok(files)
}

type Drawer = Box<dyn Fn(&Path) -> Result<Vec<PathBuf>>>;

/// The map figure of a trial: hidden weights rebuilt from the trial's seed (a simulated user's
/// are a function of the map, the seed and the configuration), learned ones from its state.
fn map_of(state: &TrialState, trial: String) -> Result<Option<Drawer>> {
    let world = World::load(&state.config)?;
    let Some(hidden) = hidden_of(&world, &state.config)? else {
        return Ok(None);
    };
    let set = world.lattice.primitives();
    let mut planner = Planner::shared(std::sync::Arc::clone(&world.lattice));
    let task: Task = state.train[0];
    let lat = std::sync::Arc::clone(&world.lattice);
    let centres = |path: &[u32]| -> Vec<(f64, f64)> {
        path.iter()
            .filter_map(|&v| lat.pose(v))
            .map(|p| (p.col as f64 + 0.5, p.row as f64 + 0.5))
            .collect()
    };
    let learned = planner.plan(&state.w, &state.u, task.start, task.goal)?;
    let optimal = planner.plan(hidden.w(), hidden.u(), task.start, task.goal)?;
    let learned_path = centres(&learned.vertices);
    let optimal_path = centres(&optimal.vertices);
    let names: Vec<String> = set.iter().map(|p| p.name.clone()).collect();
    let (hw, hu) = (hidden.w().to_vec(), hidden.u().to_vec());
    let (lw, lu) = (state.w.clone(), state.u.clone());
    let map = world.map.clone();
    Ok(Some(Box::new(move |dir: &Path| {
        map_figure(
            dir,
            "map_weights",
            &MapFigure {
                width: map.width(),
                height: map.height(),
                obstacles: map.obstacles(),
                hidden_w: &hw,
                learned_w: &lw,
                hidden_u: &hu,
                learned_u: &lu,
                primitive_names: &names,
                learned_path: &learned_path,
                optimal_path: &optimal_path,
                trial: &trial,
            },
        )
    })))
}
