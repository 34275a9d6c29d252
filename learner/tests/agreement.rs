//! Cross-check of the two exact solvers: on every iterate of random 20-step sequences the dual
//! active-set method and polished Clarabel agree to 1e-6 (max abs over all w, u), both satisfy
//! every row to 1e-9, and both pass the independent KKT check to 1e-7.

mod common;

use common::{max_abs_diff, worst_row, Scenario, DEFAULT};
use learner::{kkt, new_update, Method, QpShape, SolveStatus};

const AGREE: f64 = 1e-6;
const KKT: f64 = 1e-7;
const ROW: f64 = 1e-9;

/// Runs one sequence; returns (max disagreement, most cells at w = 0 seen). With `candidates`
/// above 1 each row is the most violated of that many (large steps, many cells at the bound).
fn run_sequence(
    shape: QpShape,
    seed: u64,
    lambda: f64,
    eps: f64,
    steps: usize,
    candidates: usize,
) -> (f64, usize) {
    let mut sc = Scenario::new(shape, seed);
    sc.candidates = candidates;
    let mut rows = Vec::new();
    let mut dual = new_update(Method::Dual, shape, lambda).unwrap();
    let mut clar = new_update(Method::Clarabel, shape, lambda).unwrap();
    let mut worst = 0.0f64;
    let mut bounds = 0;
    for k in 0..steps {
        // each row is violated at the current weights, as a planner's path and a user's
        // correction would be
        let (w, u) = dual.weights();
        let c = &sc.informative(eps, w, u);
        rows.push(c.clone());
        let ud = dual
            .push(c)
            .unwrap_or_else(|e| panic!("seed {seed} step {k}: dual failed: {e}"));
        let uc = clar
            .push(c)
            .unwrap_or_else(|e| panic!("seed {seed} step {k}: clarabel failed: {e}"));
        assert_eq!(ud.status, SolveStatus::Solved);
        assert_eq!(
            uc.status,
            SolveStatus::Solved,
            "seed {seed} step {k}: polishing failed"
        );
        let diff = max_abs_diff(&ud.w, &uc.w).max(max_abs_diff(&ud.u, &uc.u));
        assert!(
            diff <= AGREE,
            "seed {seed} (lambda {lambda}, eps {eps}) step {k}: dual and clarabel differ by {diff:.3e}"
        );
        worst = worst.max(diff);
        bounds = bounds.max(ud.w.iter().filter(|&&w| w == 0.0).count());
        let seen = &rows[..=k];
        for (name, up) in [("dual", &ud), ("clarabel", &uc)] {
            let v = worst_row(seen, &up.w, &up.u);
            assert!(
                v <= ROW,
                "seed {seed} step {k}: {name} violates a row by {v:.3e}"
            );
            assert!(up.w.iter().all(|&w| w >= 0.0) && up.u.iter().all(|&u| u >= 1.0));
            let rep = kkt::check(&shape, lambda, seen, &up.w, &up.u).unwrap();
            assert!(
                rep.max_violation() <= KKT,
                "seed {seed} step {k}: {name} fails KKT: {rep:?}"
            );
        }
        let (w, u) = dual.weights();
        assert_eq!((w, u), (&ud.w[..], &ud.u[..]));
        assert_eq!(dual.len(), k + 1);
    }
    (worst, bounds)
}

/// 50 sequences at 64 × 43, split over several tests so they can run in parallel.
fn batch(first: u64) {
    const LAMBDAS: [f64; 5] = [0.5, 0.0, 0.9, 0.99, 0.5];
    const EPS: [f64; 6] = [3.0, 10.0, 1.0, 3.0, 0.3, 10.0];
    let mut summary = Vec::new();
    for seed in first..first + 10 {
        let lambda = LAMBDAS[seed as usize % LAMBDAS.len()];
        let eps = EPS[seed as usize % EPS.len()];
        let (d, b) = run_sequence(DEFAULT, seed, lambda, eps, 20, 1);
        summary.push(format!(
            "seed {seed} λ {lambda} ε {eps}: max diff {d:.1e}, cells at 0: {b}"
        ));
    }
    println!("{}", summary.join("\n"));
}

#[test]
fn agree_64x43_seeds_0_9() {
    batch(0);
}
#[test]
fn agree_64x43_seeds_10_19() {
    batch(10);
}
#[test]
fn agree_64x43_seeds_20_29() {
    batch(20);
}
#[test]
fn agree_64x43_seeds_30_39() {
    batch(30);
}
#[test]
fn agree_64x43_seeds_40_49() {
    batch(40);
}

/// Large, strongly violated corrections push many cells to the bound w = 0.
#[test]
fn agree_with_many_active_bounds() {
    let mut most = 0;
    for (seed, lambda, eps) in [
        (103, 0.0, 10.0),
        (100, 0.0, 10.0),
        (102, 0.0, 3.0),
        (100, 0.0, 30.0),
        (105, 0.5, 100.0),
    ] {
        let (_, b) = run_sequence(DEFAULT, seed, lambda, eps, 20, 30);
        println!("seed {seed} λ {lambda} ε {eps}: up to {b} cells at w = 0");
        most = most.max(b);
    }
    assert!(
        most >= 20,
        "expected many cells at w = 0, saw at most {most}"
    );
}

#[test]
fn agree_64x64() {
    let shape = QpShape {
        width: 64,
        height: 64,
        primitives: 7,
    };
    for (seed, lambda, eps) in [(200, 0.5, 3.0), (201, 0.9, 10.0), (202, 0.0, 3.0)] {
        run_sequence(shape, seed, lambda, eps, 20, 1);
    }
}
