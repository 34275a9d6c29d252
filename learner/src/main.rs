//! `learner`: serves the weight update of eq. (11) for one trial over IPC.

use std::process::ExitCode;

use anyhow::{Context, Result};
use clap::Parser;
use learner::LearnerService;
use learner::{Margin, Method, QpShape};
use lfc_shared::{RunId, LEARNER};
use planner::WorldArgs;

/// Serve weight updates to the orchestrator of run `--run-id`.
#[derive(Debug, Parser)]
#[command(version, about)]
struct Args {
    /// The run's id (the orchestrator passes it).
    #[arg(long)]
    run_id: String,
    /// The map (its size fixes `w`) and the primitive set (its motion classes fix `u`).
    #[command(flatten)]
    world: WorldArgs,
    /// `dual` (exact active set), `clarabel` (interior point) or `naive` (eq. 13).
    #[arg(long, value_enum, default_value_t = Method::default())]
    method: Method,
    /// Generalisation weight λ ∈ [0, 1) of eq. (12).
    #[arg(long, default_value_t = learner::DEFAULT_LAMBDA)]
    lambda: f64,
    /// Margin ε of every correction's inequality, in cost units.
    #[arg(long, default_value_t = learner::DEFAULT_EPSILON, conflicts_with = "epsilon_relative")]
    epsilon: f64,
    /// Margin as a share of the presented path's cost: ε_k = r · C(P^k, w^k, u^k).
    #[arg(long, conflicts_with = "margin_loss")]
    epsilon_relative: Option<f64>,
    /// Margin of A cost units per cell only one of P^k, Q^k crosses (loss-augmented).
    #[arg(long, value_name = "A", conflicts_with = "epsilon")]
    margin_loss: Option<f64>,
    /// Soft correction rows: a slack ξ_k ≥ 0 per correction, penalised by C · Σ ξ_k (without
    /// it, the paper's hard rows).
    #[arg(long, value_name = "C")]
    slack: Option<f64>,
    /// `fixed` (one C for all) or `adaptive` (a learned C_k ≤ C per correction; needs --slack).
    #[arg(long, value_enum, default_value_t = learner::Confidence::default())]
    confidence: learner::Confidence,
    /// `per-primitive` (the paper's: one weight per motion class) or `per-direction` (one per
    /// turn direction, shared by the classes that turn that way).
    #[arg(long, value_enum, default_value_t = learner::MotionWeights::default())]
    motion_weights: learner::MotionWeights,
}

/// The learner's update from the flags (an error here is bad input, exit 2).
fn setup(args: Args) -> Result<(RunId, Method, LearnerService)> {
    let run = RunId::new(&args.run_id).context("--run-id")?;
    let world = &args.world;
    let (map, set) = world
        .load()
        .with_context(|| format!("--map {} --primitives {}", world.map, world.primitives))?;
    let method = args.method;
    let margin = Margin::from_flags(args.epsilon, args.epsilon_relative, args.margin_loss);
    margin.validate()?;
    let shape = QpShape {
        width: map.width(),
        height: map.height(),
        primitives: set.len(),
    };
    let slack = learner::Slack::from_flags(args.slack, args.confidence)?;
    slack.validate()?;
    let tying = learner::MotionTying::for_set(args.motion_weights, &set);
    let update = learner::new_update_tied(method, shape, args.lambda, slack, tying.clone())
        .context("--lambda / --method / --slack / --motion-weights")?;
    let handler = LearnerService::new(update, margin, shape.cells(), shape.primitives)
        .with_sampler(learner::Sampler::new(shape, args.lambda).with_tying(tying));
    Ok((run, method, handler))
}

/// Exit codes and signals: `lfc_shared::process` (0 clean, also after SIGTERM / SIGINT; 1
/// iceoryx2 failure; 2 bad input).
fn main() -> ExitCode {
    lfc_shared::child_main(
        "learner",
        setup,
        |(run, method, mut handler), should_stop| {
            lfc_shared::serve_until_done(
                &run,
                LEARNER,
                format!("learner {method} {}", env!("CARGO_PKG_VERSION")),
                &mut handler,
                should_stop,
            )
            .with_context(|| format!("serving the learner of run {run}"))
        },
    )
}
