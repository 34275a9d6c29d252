//! Soft correction rows (`--slack C`): on every iterate of random sequences in which some
//! corrections contradict the hidden user (as a mistaken or noisy person's would), the dual
//! active-set method and polished Clarabel agree to 1e-6, both pass the independent KKT check
//! of the soft problem to 1e-7, and neither is ever infeasible; a correction and its exact
//! reverse make the hard QP infeasible but not the soft one; and when every hard multiplier is
//! below `C` the soft answer is the hard one.

mod common;

use common::{max_abs_diff, Scenario, DEFAULT};
use learner::{
    kkt, new_update, new_update_with_slack, Correction, LearnError, Method, Slack, SolveStatus,
};

const AGREE: f64 = 1e-6;
const KKT: f64 = 1e-7;

/// A sequence of `steps` corrections, each violated at the current weights where one is found;
/// every `flip_every`-th one is reversed (it then contradicts the hidden user), and the one after
/// it is the exact reverse of the row before (a contradiction no weights satisfy).
fn noisy_sequence(seed: u64, lambda: f64, eps: f64, c: f64, steps: usize, flip_every: usize) {
    let mut sc = Scenario::new(DEFAULT, seed);
    let slack = Slack::Penalty(c);
    let mut dual = new_update_with_slack(Method::Dual, DEFAULT, lambda, slack).unwrap();
    let mut clar = new_update_with_slack(Method::Clarabel, DEFAULT, lambda, slack).unwrap();
    let mut rows: Vec<Correction> = Vec::new();
    let mut worst = 0.0f64;
    let mut saturated_seen = 0;
    for k in 0..steps {
        let (w, u) = dual.weights();
        let mut c = sc.informative(eps, w, u);
        if k % flip_every == flip_every - 1 {
            std::mem::swap(&mut c.presented, &mut c.corrected);
        } else if k % flip_every == 0 && k > 0 {
            c = rows[k - 1].clone();
            std::mem::swap(&mut c.presented, &mut c.corrected);
        }
        rows.push(c.clone());
        let ud = dual
            .push(&c)
            .unwrap_or_else(|e| panic!("seed {seed} C {c:?} step {k}: dual failed: {e}"));
        let uc = clar
            .push(&c)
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
            "seed {seed} (λ {lambda}, ε {eps}, C {c:?}) step {k}: dual and clarabel differ by {diff:.3e}",
            c = slack
        );
        worst = worst.max(diff);
        for (name, up) in [("dual", &ud), ("clarabel", &uc)] {
            assert!(up.w.iter().all(|&w| w >= 0.0) && up.u.iter().all(|&u| u >= 1.0));
            let rep = kkt::check_soft(
                &DEFAULT,
                lambda,
                slack.penalty().unwrap(),
                &rows,
                &up.w,
                &up.u,
            )
            .unwrap();
            assert!(
                rep.max_violation() <= KKT,
                "seed {seed} step {k}: {name} fails the soft KKT check: {rep:?}"
            );
        }
        saturated_seen = saturated_seen.max(
            rows.iter()
                .filter(|r| {
                    r.corrected.cost(&ud.w, &ud.u) - r.presented.cost(&ud.w, &ud.u) + r.margin
                        > 1e-6
                })
                .count(),
        );
    }
    println!("seed {seed} λ {lambda} ε {eps} C {:?}: max diff {worst:.1e}, up to {saturated_seen} rows left violated", slack);
    assert!(
        saturated_seen > 0,
        "seed {seed}: no row was ever left violated, the slack was not exercised"
    );
}

#[test]
fn soft_rows_agree_small_c() {
    for (seed, lambda) in [(300, 0.5), (301, 0.0), (302, 0.9)] {
        noisy_sequence(seed, lambda, 3.0, 0.1, 18, 4);
    }
}

#[test]
fn soft_rows_agree_medium_c() {
    for (seed, lambda) in [(310, 0.5), (311, 0.99)] {
        noisy_sequence(seed, lambda, 3.0, 1.0, 18, 3);
    }
}

#[test]
fn soft_rows_agree_large_c() {
    for (seed, lambda, eps) in [(320, 0.5, 10.0), (321, 0.5, 1.0)] {
        noisy_sequence(seed, lambda, eps, 10.0, 18, 3);
    }
}

#[test]
fn contradiction_is_infeasible_hard_and_solved_soft() {
    let mut sc = Scenario::new(DEFAULT, 330);
    let c = sc.correction(3.0);
    let mut reverse = c.clone();
    std::mem::swap(&mut reverse.presented, &mut reverse.corrected);
    for method in [Method::Dual, Method::Clarabel] {
        let mut hard = new_update(method, DEFAULT, 0.5).unwrap();
        hard.push(&c).unwrap();
        let e = hard.push(&reverse).unwrap_err();
        assert!(matches!(e, LearnError::Infeasible { .. }), "{method}: {e}");
        assert_eq!(hard.len(), 1, "{method}: the failed row is not kept");
        let mut soft = new_update_with_slack(method, DEFAULT, 0.5, Slack::Penalty(1.0)).unwrap();
        soft.push(&c).unwrap();
        let up = soft.push(&reverse).unwrap();
        assert_eq!(up.status, SolveStatus::Solved, "{method}");
        let rep = kkt::check_soft(
            &DEFAULT,
            0.5,
            1.0,
            &[c.clone(), reverse.clone()],
            &up.w,
            &up.u,
        )
        .unwrap();
        assert!(rep.max_violation() <= KKT, "{method}: {rep:?}");
    }
}

#[test]
fn large_c_is_the_hard_qp() {
    // consistent corrections: once C exceeds every hard multiplier the slack is 0 everywhere
    let mut sc = Scenario::new(DEFAULT, 340);
    let rows = sc.sequence(12, 3.0);
    let mut hard = new_update(Method::Dual, DEFAULT, 0.5).unwrap();
    let h = hard.reset(&rows).unwrap();
    let mut soft = new_update_with_slack(Method::Dual, DEFAULT, 0.5, Slack::Penalty(1e6)).unwrap();
    let s = soft.reset(&rows).unwrap();
    let diff = max_abs_diff(&h.w, &s.w).max(max_abs_diff(&h.u, &s.u));
    assert!(
        diff <= 1e-9,
        "soft with C = 1e6 differs from hard by {diff:.3e}"
    );
    // a small C gives a different, softer answer
    let mut small =
        new_update_with_slack(Method::Dual, DEFAULT, 0.5, Slack::Penalty(0.01)).unwrap();
    let t = small.reset(&rows).unwrap();
    assert!(
        max_abs_diff(&h.w, &t.w) > 1e-3,
        "C = 0.01 should leave rows violated"
    );
}

#[test]
fn bad_slack_is_refused() {
    for c in [0.0, -1.0, f64::NAN, f64::INFINITY] {
        let Err(e) = new_update_with_slack(Method::Dual, DEFAULT, 0.5, Slack::Penalty(c)) else {
            panic!("--slack {c} was accepted");
        };
        assert!(e.to_string().contains("--slack"), "{e}");
    }
    let Err(e) = new_update_with_slack(Method::Naive, DEFAULT, 0.5, Slack::Penalty(1.0)) else {
        panic!("--slack with the naive method was accepted");
    };
    assert!(e.to_string().contains("--slack"), "{e}");
}
