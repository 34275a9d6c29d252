//! The loss-augmented margin (`--margin-loss A`) and the adaptive per-correction confidence
//! (`--slack C --confidence adaptive`): on noisy 18-step sequences (some corrections reversed,
//! some the exact reverse of the one before) the dual active-set method and polished Clarabel
//! agree to 1e-6 on every iterate, and each answer passes the independent KKT check — of the
//! hard or soft problem with the margins `ε_k = A · |cells(P) △ cells(Q)|`, and of the soft
//! problem with the learned penalties `C_k` (recomputed here from the answer: the fixed point
//! `C_k = C ε_k / (ε_k + ξ_k)`); a contradicted correction ends with a lower confidence than
//! the consistent ones; pushing rows one by one equals resetting to them (resume).

mod common;

use common::{max_abs_diff, Scenario, DEFAULT};
use learner::{
    kkt, new_update, new_update_with_slack, unshared_cells, Confidence, Correction, LearnError,
    Margin, Method, Slack, SolveStatus,
};

const AGREE: f64 = 1e-6;
const KKT: f64 = 1e-7;
/// The learned penalties are a fixed point to `CAP_TOL · C` = 1e-7 · C, so the KKT check with
/// the penalties recomputed from the answer holds to about that times the rows' entries.
const KKT_ADAPTIVE: f64 = 1e-5;

/// Corrections of a noisy sequence as in `slack.rs`: every `flip_every`-th reversed, the one
/// after it the exact reverse of the row before; margins by `margin`.
fn noisy_rows(seed: u64, margin: Margin, steps: usize, flip_every: usize) -> Vec<Correction> {
    let mut sc = Scenario::new(DEFAULT, seed);
    let mut hard = new_update(Method::Dual, DEFAULT, 0.5).unwrap();
    let mut rows: Vec<Correction> = Vec::new();
    for k in 0..steps {
        let (w, u) = hard.weights();
        let mut c = sc.informative(3.0, w, u);
        if k % flip_every == flip_every - 1 {
            std::mem::swap(&mut c.presented, &mut c.corrected);
        } else if k % flip_every == 0 && k > 0 {
            c = rows[k - 1].clone();
            std::mem::swap(&mut c.presented, &mut c.corrected);
        }
        c.margin = margin.of(&c.presented, &c.corrected, 1.0);
        // the hard learner only steers the sequence; it may become infeasible
        let _ = hard.push(&c);
        rows.push(c);
    }
    rows
}

/// The penalties `C_k = C ε_k / (ε_k + ξ_k)` at `(w, u)`.
fn caps_at(c: f64, rows: &[Correction], w: &[f64], u: &[f64]) -> Vec<f64> {
    rows.iter()
        .map(|r| {
            let xi = (r.corrected.cost(w, u) - r.presented.cost(w, u) + r.margin).max(0.0);
            c * r.margin / (r.margin + xi)
        })
        .collect()
}

/// Dual and Clarabel with `slack` on every prefix of `rows`: agreement and the KKT check.
fn agree_on(rows: &[Correction], slack: Slack, label: &str) -> (Vec<f64>, Vec<f64>) {
    let mut dual = new_update_with_slack(Method::Dual, DEFAULT, 0.5, slack).unwrap();
    let mut clar = new_update_with_slack(Method::Clarabel, DEFAULT, 0.5, slack).unwrap();
    let mut last = (Vec::new(), Vec::new());
    for k in 0..rows.len() {
        let ud = dual.push(&rows[k]);
        let uc = clar.push(&rows[k]);
        let (ud, uc) = match (ud, uc) {
            (Ok(a), Ok(b)) => (a, b),
            (Err(LearnError::Infeasible { .. }), Err(LearnError::Infeasible { .. }))
                if slack == Slack::Hard =>
            {
                return last;
            }
            (a, b) => panic!("{label} step {k}: dual {a:?} clarabel {b:?}"),
        };
        assert_eq!(ud.status, SolveStatus::Solved, "{label} step {k}");
        assert_eq!(uc.status, SolveStatus::Solved, "{label} step {k}");
        let diff = max_abs_diff(&ud.w, &uc.w).max(max_abs_diff(&ud.u, &uc.u));
        assert!(
            diff <= AGREE,
            "{label} step {k}: dual and clarabel differ by {diff:.3e}"
        );
        let seen = &rows[..=k];
        for (name, up) in [("dual", &ud), ("clarabel", &uc)] {
            let rep = match slack {
                Slack::Hard => kkt::check(&DEFAULT, 0.5, seen, &up.w, &up.u),
                Slack::Penalty(c) => kkt::check_soft(&DEFAULT, 0.5, c, seen, &up.w, &up.u),
                Slack::Adaptive(c) => {
                    let caps = caps_at(c, seen, &up.w, &up.u);
                    kkt::check_soft_caps(&DEFAULT, 0.5, &caps, seen, &up.w, &up.u)
                }
            }
            .unwrap();
            let tol = if matches!(slack, Slack::Adaptive(_)) {
                KKT_ADAPTIVE
            } else {
                KKT
            };
            assert!(
                rep.max_violation() <= tol,
                "{label} step {k}: {name} fails the KKT check: {rep:?}"
            );
        }
        last = (ud.w, ud.u);
    }
    last
}

#[test]
fn loss_margins_grow_with_the_change_and_both_solvers_agree() {
    let margin = Margin::Loss(0.2);
    let rows = noisy_rows(400, margin, 18, 4);
    for r in &rows {
        let d = unshared_cells(&r.presented, &r.corrected).max(1) as f64;
        assert_eq!(r.margin, 0.2 * d);
    }
    let spread = rows.iter().map(|r| r.margin).fold(0.0f64, f64::max)
        / rows.iter().map(|r| r.margin).fold(f64::INFINITY, f64::min);
    assert!(spread > 1.5, "the margins do not vary ({spread})");
    agree_on(&rows, Slack::Hard, "margin-loss hard");
    agree_on(&rows, Slack::Penalty(1.0), "margin-loss C = 1");
    agree_on(&rows, Slack::Adaptive(1.0), "margin-loss adaptive C = 1");
}

#[test]
fn adaptive_confidence_agrees_and_distrusts_contradictions() {
    for (seed, c) in [(410, 1.0), (411, 10.0)] {
        let rows = noisy_rows(seed, Margin::Absolute(3.0), 18, 3);
        let (w, u) = agree_on(&rows, Slack::Adaptive(c), &format!("seed {seed} C {c}"));
        let caps = caps_at(c, &rows, &w, &u);
        let low = caps.iter().filter(|&&k| k < 0.5 * c).count();
        let full = caps.iter().filter(|&&k| k > (1.0 - 1e-6) * c).count();
        println!("seed {seed} C {c}: caps {caps:.3?}");
        assert!(
            low > 0,
            "seed {seed}: no correction lost confidence: {caps:?}"
        );
        assert!(
            full > low,
            "seed {seed}: most corrections should keep C: {caps:?}"
        );
        // pushing row by row equals a reset to the rows (resume)
        let mut again =
            new_update_with_slack(Method::Dual, DEFAULT, 0.5, Slack::Adaptive(c)).unwrap();
        again.push(&rows[rows.len() - 1]).unwrap();
        let r = again.reset(&rows).unwrap();
        assert!(
            r.w == w && r.u == u,
            "seed {seed}: reset differs from the pushes by {:.3e}",
            max_abs_diff(&r.w, &w).max(max_abs_diff(&r.u, &u))
        );
    }
}

#[test]
fn adaptive_confidence_needs_slack_and_a_qp() {
    let e = Slack::from_flags(None, Confidence::Adaptive).unwrap_err();
    assert!(e.to_string().contains("--confidence adaptive") && e.to_string().contains("--slack"));
    assert_eq!(
        Slack::from_flags(Some(2.0), Confidence::Adaptive).unwrap(),
        Slack::Adaptive(2.0)
    );
    for c in [0.0, -1.0, f64::NAN] {
        let Err(e) = new_update_with_slack(Method::Dual, DEFAULT, 0.5, Slack::Adaptive(c)) else {
            panic!("adaptive --slack {c} was accepted");
        };
        assert!(e.to_string().contains("--slack"), "{e}");
    }
    assert!(new_update_with_slack(Method::Naive, DEFAULT, 0.5, Slack::Adaptive(1.0)).is_err());
}
