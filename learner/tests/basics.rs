//! Behaviour of the public API: the prior, feasibility of every row, the effect of λ,
//! infeasibility and roll-back, input validation, and the independent KKT checker.

mod common;

use common::{max_abs_diff, worst_row, Scenario, DEFAULT};
use learner::roughness;
use learner::{kkt, new_update, Correction, LearnError, Method, PathFeatures, QpShape};

const ALL: [Method; 3] = [Method::Dual, Method::Clarabel, Method::Naive];
const EXACT: [Method; 2] = [Method::Dual, Method::Clarabel];

fn small() -> QpShape {
    QpShape {
        width: 6,
        height: 5,
        primitives: 2,
    }
}

fn path(cells: &[(u32, f64)], motion: &[f64]) -> PathFeatures {
    PathFeatures {
        env: cells.to_vec(),
        motion: motion.to_vec(),
    }
}

#[test]
fn no_rows_gives_exactly_the_prior() {
    for m in ALL {
        let mut l = new_update(m, DEFAULT, 0.5).unwrap();
        let (w, u) = l.weights();
        assert!(w.iter().all(|&x| x == 1.0) && w.len() == 64 * 43, "{m}");
        assert!(u.iter().all(|&x| x == 1.0) && u.len() == 7, "{m}");
        assert_eq!(l.len(), 0);
        assert!(l.is_empty());
        assert_eq!(l.method(), m);
        let up = l.reset(&[]).unwrap();
        assert!(up.w.iter().all(|&x| x == 1.0) && up.u.iter().all(|&x| x == 1.0));
        // after some rows, reset to none returns to the prior exactly
        let mut sc = Scenario::new(DEFAULT, 7);
        for c in sc.sequence(3, 3.0) {
            l.push(&c).unwrap();
        }
        assert_ne!(
            l.weights().0,
            &vec![1.0; 64 * 43][..],
            "{m}: rows had no effect"
        );
        l.reset(&[]).unwrap();
        assert!(l.weights().0.iter().all(|&x| x == 1.0), "{m}");
        assert!(l.weights().1.iter().all(|&x| x == 1.0), "{m}");
        assert_eq!(l.len(), 0);
    }
}

#[test]
fn every_row_holds_after_each_push() {
    for m in EXACT {
        for (seed, lambda, eps) in [(1, 0.5, 3.0), (2, 0.0, 10.0), (3, 0.99, 0.3)] {
            let mut sc = Scenario::new(DEFAULT, seed);
            let rows = sc.sequence(15, eps);
            let mut l = new_update(m, DEFAULT, lambda).unwrap();
            for k in 0..rows.len() {
                let up = l.push(&rows[k]).unwrap();
                let v = worst_row(&rows[..=k], &up.w, &up.u);
                assert!(
                    v <= 1e-9,
                    "{m} seed {seed} step {k}: a row is violated by {v:e}"
                );
                assert!(up.w.iter().all(|&x| x >= 0.0) && up.u.iter().all(|&x| x >= 1.0));
            }
        }
    }
}

#[test]
fn strong_smoothing_gives_smoother_weights() {
    let mut sc = Scenario::new(DEFAULT, 11);
    let rows = sc.sequence(20, 3.0);
    let mut rough = Vec::new();
    for lambda in [0.0, 0.99] {
        let mut l = new_update(Method::Dual, DEFAULT, lambda).unwrap();
        let up = l.reset(&rows).unwrap();
        rough.push(roughness(&DEFAULT, &up.w));
    }
    assert!(
        rough[1] < 0.25 * rough[0],
        "roughness at λ = 0.99 ({:.3e}) should be far below λ = 0 ({:.3e})",
        rough[1],
        rough[0]
    );
}

#[test]
fn infeasible_pair_is_rejected_and_state_kept() {
    let shape = small();
    let p = path(&[(0, 1.0), (1, 1.0)], &[2.0, 0.0]);
    let q = path(&[(6, 1.0), (7, 1.5)], &[1.0, 1.0]);
    let third = Correction::new(
        path(&[(20, 2.0)], &[1.0, 0.0]),
        path(&[(21, 1.0)], &[1.0, 0.0]),
        0.5,
    );
    for m in EXACT {
        let mut l = new_update(m, shape, 0.5).unwrap();
        let first = Correction::new(p.clone(), q.clone(), 0.5);
        l.push(&first).unwrap();
        let (w0, u0) = (l.weights().0.to_vec(), l.weights().1.to_vec());
        // g and −g with positive margins: g·x ≤ −ε and −g·x ≤ −ε cannot both hold
        let reverse = Correction::new(q.clone(), p.clone(), 0.5);
        match l.push(&reverse) {
            Err(LearnError::Infeasible { reason }) => assert!(!reason.is_empty()),
            other => panic!("{m}: expected Infeasible, got {other:?}"),
        }
        assert_eq!(l.len(), 1, "{m}: the rejected row must not be kept");
        assert_eq!(l.weights().0, &w0[..], "{m}: weights changed");
        assert_eq!(l.weights().1, &u0[..], "{m}: weights changed");
        // the learner goes on as if the bad row never came
        let up = l.push(&third).unwrap();
        let mut fresh = new_update(m, shape, 0.5).unwrap();
        fresh.push(&first).unwrap();
        let ref_up = fresh.push(&third).unwrap();
        assert!(max_abs_diff(&up.w, &ref_up.w) < 1e-12 && max_abs_diff(&up.u, &ref_up.u) < 1e-12);
        // reset with an infeasible set fails and keeps the state too
        let before = l.weights().0.to_vec();
        assert!(matches!(
            l.reset(&[first.clone(), reverse.clone()]),
            Err(LearnError::Infeasible { .. })
        ));
        assert_eq!(l.len(), 2);
        assert_eq!(l.weights().0, &before[..]);
    }
}

#[test]
fn identical_paths_are_infeasible() {
    let p = path(&[(3, 1.0)], &[1.0, 0.0]);
    for m in EXACT {
        let mut l = new_update(m, small(), 0.5).unwrap();
        let r = l.push(&Correction::new(p.clone(), p.clone(), 1.0));
        assert!(
            matches!(r, Err(LearnError::Infeasible { .. })),
            "{m}: {r:?}"
        );
        assert_eq!(l.len(), 0);
    }
}

#[test]
fn bad_lambda_is_rejected() {
    for m in ALL {
        for lambda in [1.0, -0.1, f64::NAN, 1.5, f64::INFINITY] {
            match new_update(m, small(), lambda) {
                Err(e @ LearnError::InvalidLambda(_)) => {
                    assert!(e.to_string().contains("lambda"), "{e}")
                }
                Err(e) => panic!("{m} λ = {lambda}: wrong error {e}"),
                Ok(_) => panic!("{m} λ = {lambda} accepted"),
            }
        }
        for lambda in [0.0, 0.5, 0.999] {
            assert!(new_update(m, small(), lambda).is_ok());
        }
    }
}

#[test]
fn bad_margin_is_rejected() {
    let p = path(&[(0, 1.0)], &[1.0, 0.0]);
    let q = path(&[(1, 1.0)], &[1.0, 0.0]);
    for m in ALL {
        let mut l = new_update(m, small(), 0.5).unwrap();
        for eps in [0.0, -1.0, f64::NAN, f64::INFINITY] {
            match l.push(&Correction::new(p.clone(), q.clone(), eps)) {
                Err(e @ LearnError::InvalidMargin { .. }) => {
                    assert!(e.to_string().contains("margin"), "{e}")
                }
                other => panic!("{m} ε = {eps}: expected InvalidMargin, got {other:?}"),
            }
        }
        assert_eq!(l.len(), 0);
        assert!(l.weights().0.iter().all(|&x| x == 1.0));
    }
}

#[test]
fn features_must_fit_the_shape() {
    let shape = small();
    for m in ALL {
        let mut l = new_update(m, shape, 0.5).unwrap();
        let ok = path(&[(0, 1.0)], &[1.0, 0.0]);
        let out_of_map = path(&[(30, 1.0)], &[1.0, 0.0]);
        let short_motion = path(&[(1, 1.0)], &[1.0]);
        let negative = path(&[(1, -1.0)], &[1.0, 0.0]);
        let r = l.push(&Correction::new(ok.clone(), out_of_map, 1.0));
        assert!(
            matches!(
                r,
                Err(LearnError::ShapeMismatch {
                    expected: 30,
                    got: 30,
                    ..
                })
            ),
            "{r:?}"
        );
        let r = l.push(&Correction::new(short_motion, ok.clone(), 1.0));
        assert!(
            matches!(
                r,
                Err(LearnError::ShapeMismatch {
                    expected: 2,
                    got: 1,
                    ..
                })
            ),
            "{r:?}"
        );
        let r = l.push(&Correction::new(ok.clone(), negative, 1.0));
        assert!(
            matches!(r, Err(LearnError::InvalidFeatures { .. })),
            "{r:?}"
        );
        assert_eq!(l.len(), 0);
    }
    let r = new_update(
        Method::Dual,
        QpShape {
            width: 0,
            height: 3,
            primitives: 7,
        },
        0.5,
    );
    assert!(matches!(r, Err(LearnError::InvalidShape { .. })));
}

#[test]
fn reset_equals_pushing_one_by_one() {
    let mut sc = Scenario::new(DEFAULT, 21);
    let rows = sc.sequence(12, 3.0);
    for m in ALL {
        let mut a = new_update(m, DEFAULT, 0.5).unwrap();
        let mut last = None;
        for c in &rows {
            last = Some(a.push(c).unwrap());
        }
        let mut b = new_update(m, DEFAULT, 0.5).unwrap();
        let r = b.reset(&rows).unwrap();
        let last = last.unwrap();
        assert!(max_abs_diff(&last.w, &r.w) < 1e-9, "{m}");
        assert!(max_abs_diff(&last.u, &r.u) < 1e-9, "{m}");
        assert_eq!(b.len(), rows.len());
    }
}

#[test]
fn method_names_round_trip() {
    for m in ALL {
        assert_eq!(m.to_string().parse::<Method>().unwrap(), m);
    }
    assert_eq!(" Dual ".parse::<Method>().unwrap(), Method::Dual);
    let e = "osqp".parse::<Method>().unwrap_err();
    assert!(e.to_string().contains("dual") && e.to_string().contains("osqp"));
    assert_eq!(Method::default(), Method::Dual);
}

#[test]
fn kkt_checker_detects_wrong_answers() {
    let mut sc = Scenario::new(DEFAULT, 31);
    let rows = sc.sequence(10, 3.0);
    let mut l = new_update(Method::Dual, DEFAULT, 0.5).unwrap();
    let up = l.reset(&rows).unwrap();
    let good = kkt::check(&DEFAULT, 0.5, &rows, &up.w, &up.u).unwrap();
    assert!(good.max_violation() < 1e-7, "{good:?}");
    assert!(good.active_rows > 0);
    // the prior violates the rows
    let ones = (vec![1.0; up.w.len()], vec![1.0; up.u.len()]);
    let rep = kkt::check(&DEFAULT, 0.5, &rows, &ones.0, &ones.1).unwrap();
    assert!(rep.primal > 1e-3, "{rep:?}");
    // a feasible but non-optimal point: move every weight up a little (costs of both paths rise,
    // rows still hold where the corrected path is shorter) — stationarity must fail
    let mut w2 = up.w.clone();
    for (j, w) in w2.iter_mut().enumerate() {
        *w += 1e-3 * ((j % 7) as f64);
    }
    let rep = kkt::check(&DEFAULT, 0.5, &rows, &w2, &up.u).unwrap();
    assert!(rep.max_violation() > 1e-4, "{rep:?}");
    // the optimum for another λ is not optimal here
    let mut other = new_update(Method::Dual, DEFAULT, 0.0).unwrap();
    let o = other.reset(&rows).unwrap();
    let rep = kkt::check(&DEFAULT, 0.5, &rows, &o.w, &o.u).unwrap();
    assert!(rep.stationarity > 1e-3 || rep.dual > 1e-3, "{rep:?}");
    // a wrong shape is an error, not a panic
    assert!(kkt::check(&DEFAULT, 0.5, &rows, &up.w[1..], &up.u).is_err());
}

#[test]
fn push_reports_its_work() {
    let mut sc = Scenario::new(DEFAULT, 41);
    let c = sc.sequence(1, 3.0).remove(0);
    let mut l = new_update(Method::Dual, DEFAULT, 0.5).unwrap();
    let up = l.push(&c).unwrap();
    assert!(up.iterations >= 1);
    assert!(up.solve_time.as_secs_f64() > 0.0);
    assert_eq!(l.weights().0, &up.w[..]);
}

#[test]
fn repeated_and_tightened_rows() {
    let mut sc = Scenario::new(DEFAULT, 51);
    let rows = sc.sequence(3, 3.0);
    let mut tighter = rows[1].clone();
    tighter.margin = 6.0;
    let seq = [
        rows[0].clone(),
        rows[1].clone(),
        rows[1].clone(),
        tighter,
        rows[2].clone(),
    ];
    let mut d = new_update(Method::Dual, DEFAULT, 0.5).unwrap();
    let mut c = new_update(Method::Clarabel, DEFAULT, 0.5).unwrap();
    for (k, r) in seq.iter().enumerate() {
        let a = d.push(r).unwrap();
        let b = c.push(r).unwrap();
        assert_eq!(b.status, learner::SolveStatus::Solved, "step {k}");
        let diff = max_abs_diff(&a.w, &b.w).max(max_abs_diff(&a.u, &b.u));
        assert!(diff < 1e-9, "step {k}: {diff:e}");
        let rep = kkt::check(&DEFAULT, 0.5, &seq[..=k], &a.w, &a.u).unwrap();
        assert!(rep.max_violation() < 1e-7, "step {k}: {rep:?}");
    }
}
