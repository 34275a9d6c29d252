//! The naive baseline against eq. (13) on hand-made cases.

use learner::{new_update, Correction, Method, PathFeatures, QpShape, SolveStatus};

const SHAPE: QpShape = QpShape {
    width: 4,
    height: 2,
    primitives: 3,
};

fn path(cells: &[(u32, f64)]) -> PathFeatures {
    PathFeatures {
        env: cells.to_vec(),
        motion: vec![1.0, 2.0, 0.0],
    }
}

#[test]
fn eq_13_cases() {
    let mut l = new_update(Method::Naive, SHAPE, 0.5).unwrap();
    // cell 0: both paths; 1: only P; 2: only Q; 3: neither; 5: P with zero length (not crossed)
    let c = Correction::new(
        path(&[(0, 1.0), (1, 0.5), (5, 0.0)]),
        path(&[(0, 2.0), (2, 1.0)]),
        3.0,
    );
    let up = l.push(&c).unwrap();
    assert_eq!(up.w, vec![1.0, 2.0, 0.5, 1.0, 1.0, 1.0, 1.0, 1.0]);
    assert_eq!(up.u, vec![1.0; 3]);
    assert_eq!(up.status, SolveStatus::Heuristic);
    // repeated: doubling and halving compound, the shared cell never changes
    for _ in 0..3 {
        l.push(&c).unwrap();
    }
    let (w, u) = l.weights();
    assert_eq!(w, &[1.0, 16.0, 1.0 / 16.0, 1.0, 1.0, 1.0, 1.0, 1.0][..]);
    assert_eq!(u, &[1.0; 3][..]);
    assert_eq!(l.len(), 4);
    // the reverse correction undoes one step
    let back = Correction::new(c.corrected.clone(), c.presented.clone(), 3.0);
    let up = l.push(&back).unwrap();
    assert_eq!(up.w[1], 8.0);
    assert_eq!(up.w[2], 1.0 / 8.0);
}

#[test]
fn margin_and_lambda_do_not_matter() {
    let c1 = Correction::new(path(&[(4, 1.0)]), path(&[(7, 1.0)]), 0.01);
    let c2 = Correction::new(path(&[(4, 1.0)]), path(&[(7, 1.0)]), 100.0);
    let mut a = new_update(Method::Naive, SHAPE, 0.0).unwrap();
    let mut b = new_update(Method::Naive, SHAPE, 0.99).unwrap();
    assert_eq!(a.push(&c1).unwrap().w, b.push(&c2).unwrap().w);
}

#[test]
fn reset_replays_from_the_prior() {
    let c = Correction::new(path(&[(1, 1.0)]), path(&[(2, 1.0)]), 1.0);
    let mut l = new_update(Method::Naive, SHAPE, 0.5).unwrap();
    l.push(&c).unwrap();
    l.push(&c).unwrap();
    let up = l.reset(std::slice::from_ref(&c)).unwrap();
    assert_eq!(up.w[1], 2.0);
    assert_eq!(up.w[2], 0.5);
    assert_eq!(l.len(), 1);
}
