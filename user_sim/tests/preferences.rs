//! Motion preferences and the validation of hidden preferences.

mod common;

use planner::{PrimitiveSet, Turn};
use user_sim::{ConstraintLibrary, HiddenPreferences, MotionPreferences, UserError};

#[test]
fn motion_weights_follow_the_turn_direction() {
    let set = PrimitiveSet::paper();
    let u = MotionPreferences::default().weights(&set);
    assert_eq!(u.len(), 7);
    for (p, &x) in set.iter().zip(&u) {
        let expected = match p.turn() {
            Turn::Straight => 1.0,
            Turn::Right => 1.5,
            Turn::Left => 4.0,
            Turn::InPlace | Turn::Reverse => unreachable!("the paper's set has neither"),
        };
        assert_eq!(x, expected, "{}", p.name);
    }
    // The paper's set: straight, three left turns, three right turns.
    assert_eq!(u, vec![1.0, 4.0, 4.0, 4.0, 1.5, 1.5, 1.5]);
    let custom = MotionPreferences {
        straight: 1.0,
        right: 2.0,
        left: 3.0,
        ..MotionPreferences::default()
    };
    assert_eq!(custom.weights(&set)[4], 2.0);
}

/// A primitive file's classes get the weight of their kind: straight 1, right 1.5, left 4,
/// turns in place 2, reverse 3.
#[test]
fn motion_weights_extend_to_turns_in_place_and_reverse() {
    let Some(path) = common::shared_primitives("sbpl_pr2_10cm.mprim") else {
        return;
    };
    let set = planner::load_primitive_file(&path, 1.0).expect("pr2 loads");
    let u = MotionPreferences::default().weights(&set);
    for (c, &x) in set.iter().zip(&u) {
        let expected = match c.turn() {
            Turn::Straight => 1.0,
            Turn::Right => 1.5,
            Turn::Left => 4.0,
            Turn::InPlace => 2.0,
            Turn::Reverse => 3.0,
        };
        assert_eq!(x, expected, "{}", c.name);
    }
    assert!(set.iter().any(|c| c.turn() == Turn::InPlace));
    assert!(set.iter().any(|c| c.turn() == Turn::Reverse));
}

#[test]
fn hidden_preferences_are_validated_and_not_printed() {
    assert!(HiddenPreferences::new(vec![0.0, 2.0], vec![1.0]).is_ok());
    for (w, u) in [
        (vec![-0.1, 1.0], vec![1.0]),
        (vec![f64::NAN], vec![1.0]),
        (vec![f64::INFINITY], vec![1.0]),
        (vec![1.0], vec![0.99]),
        (vec![1.0], vec![f64::NAN]),
        (vec![], vec![1.0]),
        (vec![1.0], vec![]),
    ] {
        let e = HiddenPreferences::new(w.clone(), u.clone()).expect_err("invalid");
        assert!(matches!(e, UserError::Weights(_)), "{e}");
        assert!(e.to_string().contains("expected"), "{e}");
    }
    let h = HiddenPreferences::new(vec![3.25; 4], vec![1.75; 2]).expect("prefs");
    let shown = format!("{h:?}");
    assert!(
        !shown.contains("3.25") && !shown.contains("1.75"),
        "{shown}"
    );
    assert!(h.check_sizes(4, 2).is_ok());
    assert!(matches!(h.check_sizes(5, 2), Err(UserError::Length { .. })));
    assert!(matches!(h.check_sizes(4, 3), Err(UserError::Length { .. })));
}

#[test]
fn trial_preferences_from_the_library_are_seeded() {
    let (map, lattice) = common::campus();
    let library = ConstraintLibrary::generate(&map, 1, 60).expect("library");
    let u = MotionPreferences::default().weights(lattice.primitives());
    let a = HiddenPreferences::from_library(&map, &library, 25, 5, u.clone()).expect("a");
    let b = HiddenPreferences::from_library(&map, &library, 25, 5, u.clone()).expect("b");
    let c = HiddenPreferences::from_library(&map, &library, 25, 6, u.clone()).expect("c");
    assert_eq!(a, b);
    assert_ne!(a.w(), c.w());
    assert_eq!(a.u(), &u[..]);
    assert!(a.w().iter().any(|&x| x > 1.0) && a.w().iter().any(|&x| x < 1.0));
    assert!(HiddenPreferences::from_library(&map, &library, 61, 5, u).is_err());
}
