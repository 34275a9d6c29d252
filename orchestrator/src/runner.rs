//! Setting up and running one trial: the map, the ports (processes or in-process), the output.

use std::sync::Arc;

use anyhow::{Context, Result};
use planner::Planner;

use crate::config::{TrialConfig, UserSpec};
use crate::exit::input;
use crate::results::{OutDir, TrialKey};
use crate::trial::local::{LocalLearner, LocalPlanner, LocalUser};
use crate::trial::{restore_learner, run_trial, Ports, TrialState, World};

/// Run (or resume) one trial with every part in this process.
pub fn run_in_process(
    world: &World,
    state: &mut TrialState,
    key: &TrialKey,
    out: Option<&OutDir>,
) -> Result<()> {
    let config = state.config.clone();
    let mut planner = LocalPlanner::new(Planner::shared(Arc::clone(&world.lattice)));
    let mut learner = LocalLearner::new(
        config.method,
        world.shape(),
        config.lambda,
        config.margin,
        config.slack,
        config.motion_tying(world.lattice.primitives()),
    )?;
    let kind = match &config.user {
        UserSpec::Simulated(k) => *k,
        UserSpec::Command(_) => {
            return Err(input(
                "an in-process trial needs a simulated user, not --user-cmd",
            ))
        }
        UserSpec::Web(_) => {
            return Err(input(
                "an in-process trial needs a simulated user, not --user web",
            ))
        }
    };
    let session = user_sim::Session::with_noise(
        &world.map,
        &world.lattice,
        kind,
        config.preference_source(),
        config.seed,
        config.noise,
    )
    .map_err(input)?;
    let mut user = LocalUser::new(session);
    let mut ports = Ports {
        planner: &mut planner,
        learner: &mut learner,
        user: &mut user,
    };
    drive(world, state, &mut ports, key, out)
}

/// Bring the learner up to the saved corrections, then run the remaining iterations, saving
/// after each.
fn drive(
    world: &World,
    state: &mut TrialState,
    ports: &mut Ports<'_>,
    key: &TrialKey,
    out: Option<&OutDir>,
) -> Result<()> {
    restore_learner(state, ports)?;
    run_trial(state, ports, |s| save(world, out, key, s))
}

/// Run (or resume) one trial over the planner, learner and user processes.
pub fn run_over_ipc(
    world: &World,
    state: &mut TrialState,
    key: &TrialKey,
    out: Option<&OutDir>,
) -> Result<()> {
    let config = state.config.clone();
    let mut children = crate::trial::ipc::Children::start_with_lattice(
        &config,
        crate::trial::ipc::UserLattice {
            map: &world.map,
            lattice: &world.lattice,
            dir: out.map(OutDir::root),
        },
    )?;
    let result = {
        let crate::trial::ipc::Children {
            planner,
            learner,
            user,
            ..
        } = &mut children;
        let mut ports = Ports {
            planner,
            learner,
            user,
        };
        drive(world, state, &mut ports, key, out)
    };
    match result {
        Ok(()) => {
            if let (crate::config::UserSpec::Web(_), Some(out)) = (&config.user, out) {
                // before SHUTDOWN: the web user's summary shows w^K from it
                crate::results::leave_final_weights(out, world.map.width(), &state.w, &state.u)?;
            }
            children.shutdown()
        }
        Err(e) => Err(e),
    }
}

/// Save the state, then append the records the CSV does not have yet (and, with
/// `--save-weights every`, write the iteration's weights).
pub fn save(world: &World, out: Option<&OutDir>, key: &TrialKey, state: &TrialState) -> Result<()> {
    let Some(out) = out else { return Ok(()) };
    crate::results::save_iteration(out, world, key, state)?;
    out.save_state(key, state)?;
    out.save_answers(key, &state.answers)?;
    let have = out.recorded_iterations(key)?;
    if have < state.records.len() {
        out.append_records(key, &state.records[have..])?;
    }
    pause_point(out, key, state);
    Ok(())
}

/// The variable of the test-only pause point: `LFC_PAUSE_AFTER_ITERATION=k`.
pub const PAUSE_ENV: &str = "LFC_PAUSE_AFTER_ITERATION";

/// A test's hook to act between two iterations (kill a child after iteration `k`, say) without
/// watching the clock: with [`PAUSE_ENV`] set to `k`, once iteration `k` of a trial is saved
/// the run writes `<out>/paused-<stem>` and waits (up to a minute) until that file is removed.
fn pause_point(out: &OutDir, key: &TrialKey, state: &TrialState) {
    let Some(k) = std::env::var(PAUSE_ENV)
        .ok()
        .and_then(|v| v.parse::<usize>().ok())
    else {
        return;
    };
    if state.records.last().map(|r| r.iteration) != Some(k) {
        return;
    }
    let marker = out.root().join(format!("paused-{}", key.stem()));
    if std::fs::write(&marker, k.to_string()).is_err() {
        return;
    }
    let started = std::time::Instant::now();
    while marker.exists() && started.elapsed() < std::time::Duration::from_secs(60) {
        std::thread::sleep(std::time::Duration::from_millis(5));
    }
}

/// A fresh state for `config`, or the saved one when resuming.
pub fn start_state(
    world: &World,
    config: &TrialConfig,
    key: &TrialKey,
    out: Option<&OutDir>,
    resume: bool,
) -> Result<TrialState> {
    if resume {
        if let Some(out) = out {
            if let Some(s) = out.load_state(key)? {
                return Ok(s);
            }
        }
    }
    let mut planner = Planner::shared(Arc::clone(&world.lattice));
    TrialState::new(config.clone(), &mut planner).context("setting up the trial")
}
