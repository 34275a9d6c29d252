//! Motion weights tied by direction (`--motion-weights per-direction`): on random 20-step
//! sequences of the paper's seven primitives, the dual and Clarabel solvers of the tied
//! problem agree to 1e-6 and pass the KKT check of the tied problem to 1e-7; every correction
//! of the original problem stays satisfied with its margin (the completeness argument of
//! Algorithm 1); the motion weights are equal within a direction; a reset to the rows gives
//! the pushes' weights; and the sampler's draws keep the tying and satisfy every row.

mod common;

use common::{max_abs_diff, worst_row, Scenario, DEFAULT};
use learner::{
    kkt, new_update_tied, Method, MotionTying, MotionWeights, Sampler, Slack, SolveStatus,
};

const AGREE: f64 = 1e-6;
const KKT: f64 = 1e-7;
const ROW: f64 = 1e-9;

/// The tying of the paper's seven primitives by direction: straight, three left, three right.
fn paper_tying() -> MotionTying {
    MotionTying::for_set(MotionWeights::PerDirection, &planner::PrimitiveSet::paper())
        .expect("a tying")
}

/// A scenario whose hidden motion weights are tied too (so every sequence is feasible).
fn tied_scenario(seed: u64, tying: &MotionTying) -> Scenario {
    let mut sc = Scenario::new(DEFAULT, seed);
    sc.u_star = tying.untie(&tying.tie_weights(&sc.u_star));
    sc
}

#[test]
fn both_solvers_of_the_tied_problem_agree_and_keep_every_correction() {
    let tying = paper_tying();
    assert_eq!(tying.group_of(), [0, 1, 1, 1, 2, 2, 2]);
    let tied_shape = tying.tied_shape(DEFAULT);
    for seed in 0..6u64 {
        let lambda = [0.5, 0.0, 0.9][seed as usize % 3];
        let eps = [3.0, 1.0, 10.0][seed as usize % 3];
        let mut sc = tied_scenario(seed, &tying);
        let new = |m| new_update_tied(m, DEFAULT, lambda, Slack::Hard, Some(tying.clone()));
        let mut dual = new(Method::Dual).unwrap();
        let mut clar = new(Method::Clarabel).unwrap();
        let mut rows = Vec::new();
        for k in 0..20 {
            let (w, u) = dual.weights();
            let c = sc.informative(eps, w, u);
            rows.push(c.clone());
            let ud = dual
                .push(&c)
                .unwrap_or_else(|e| panic!("seed {seed} step {k}: {e}"));
            let uc = clar
                .push(&c)
                .unwrap_or_else(|e| panic!("seed {seed} step {k}: {e}"));
            assert_eq!(
                (ud.status, uc.status),
                (SolveStatus::Solved, SolveStatus::Solved)
            );
            let diff = max_abs_diff(&ud.w, &uc.w).max(max_abs_diff(&ud.u, &uc.u));
            assert!(
                diff <= AGREE,
                "seed {seed} step {k}: the solvers differ by {diff:.2e}"
            );
            for (name, up) in [("dual", &ud), ("clarabel", &uc)] {
                // every correction of the original problem, with its margin
                let v = worst_row(&rows, &up.w, &up.u);
                assert!(
                    v <= ROW,
                    "seed {seed} step {k}: {name} violates a row by {v:.2e}"
                );
                assert!(up.w.iter().all(|&w| w >= 0.0) && up.u.iter().all(|&u| u >= 1.0));
                // one weight per direction
                assert_eq!(
                    tying.untie(&tying.tie_weights(&up.u)),
                    up.u,
                    "seed {seed} step {k}: {name}"
                );
                // the optimum of the tied problem
                let tied_rows: Vec<_> = rows.iter().map(|c| tying.tie(c).unwrap()).collect();
                let v = tying.tie_weights(&up.u);
                let rep = kkt::check(&tied_shape, lambda, &tied_rows, &up.w, &v).unwrap();
                assert!(
                    rep.max_violation() <= KKT,
                    "seed {seed} step {k}: {name} fails KKT: {rep:?}"
                );
            }
            assert_eq!(dual.weights().1, &ud.u[..]);
        }
        // resumed from its rows, the learner has the weights its pushes gave
        let mut resumed = new(Method::Dual).unwrap();
        let r = resumed.reset(&rows).unwrap();
        let (w, u) = dual.weights();
        assert!(
            max_abs_diff(&r.w, w).max(max_abs_diff(&r.u, u)) <= AGREE,
            "seed {seed}"
        );
        assert_eq!(resumed.len(), rows.len());
    }
}

#[test]
fn the_samples_keep_the_tying_and_every_correction() {
    let tying = paper_tying();
    let mut sc = tied_scenario(7, &tying);
    let mut dual =
        new_update_tied(Method::Dual, DEFAULT, 0.5, Slack::Hard, Some(tying.clone())).unwrap();
    let mut sampler = Sampler::new(DEFAULT, 0.5).with_tying(Some(tying.clone()));
    let mut rows = Vec::new();
    for _ in 0..8 {
        let (w, u) = dual.weights();
        let c = sc.informative(3.0, w, u);
        dual.push(&c).unwrap();
        sampler.push(&c);
        rows.push(c);
    }
    let set = sampler
        .sample(16, 11, learner::DEFAULT_SAMPLE_SCALE)
        .unwrap();
    let (n, m) = (DEFAULT.cells(), DEFAULT.primitives);
    assert!(set.drawn > 0);
    assert_eq!((set.w.len(), set.u.len()), (set.drawn * n, set.drawn * m));
    for s in 0..set.drawn {
        let (w, u) = (&set.w[s * n..(s + 1) * n], &set.u[s * m..(s + 1) * m]);
        assert!(worst_row(&rows, w, u) <= ROW, "sample {s} violates a row");
        assert_eq!(tying.untie(&tying.tie_weights(u)), u, "sample {s}");
    }
}

#[test]
fn the_naive_update_and_a_tying_of_another_set_are_refused() {
    let tying = paper_tying();
    let e = new_update_tied(
        Method::Naive,
        DEFAULT,
        0.5,
        Slack::Hard,
        Some(tying.clone()),
    )
    .err()
    .expect("naive refuses a tying");
    assert!(e.to_string().contains("needs a QP method"), "{e}");
    let other = learner::QpShape {
        primitives: 5,
        ..DEFAULT
    };
    let e = new_update_tied(Method::Dual, other, 0.5, Slack::Hard, Some(tying))
        .err()
        .expect("a tying of 7 classes on 5 primitives");
    assert!(e.to_string().contains("expected 5, got 7"), "{e}");
}
