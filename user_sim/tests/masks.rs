//! Hidden cell weights from the depot's ROS keepout and speed masks.

mod common;

use planner::CostMap;
use user_sim::{keepout_weights, mask_weights, speed_weights, KEEPOUT_WEIGHT};
use user_sim::{HiddenPreferences, MotionPreferences, UserError};

#[test]
fn depot_masks_give_strong_and_mild_penalties() {
    let (Some(depot), Some(keepout), Some(speed)) = (
        common::shared_map("depot.yaml"),
        common::shared_map("depot_keepout.yaml"),
        common::shared_map("depot_speed.yaml"),
    ) else {
        return;
    };
    let map = CostMap::load(depot.to_str().expect("utf-8"), 10).expect("depot");
    assert_eq!((map.width(), map.height()), (61, 31));

    let k = keepout_weights(&keepout, &map, 10).expect("keepout");
    let strong_free = (0..map.cells())
        .filter(|&j| k[j] == KEEPOUT_WEIGHT && !map.is_obstacle(j))
        .count();
    assert!(
        k.iter().all(|&x| x == 1.0 || x == KEEPOUT_WEIGHT),
        "keepout weights are 1 or 10"
    );
    assert!(
        strong_free > 20,
        "only {strong_free} free cells are keep-out"
    );

    let s = speed_weights(&speed, &map, 10).expect("speed");
    assert!(s.iter().all(|&x| x.is_finite() && (1.0..=4.0).contains(&x)));
    let mild = (0..map.cells())
        .filter(|&j| s[j] > 1.2 && !map.is_obstacle(j))
        .count();
    assert!(mild > 50, "only {mild} free cells in speed zones");
    // Walls copied into the speed mask are not speed zones: most free cells keep weight 1.
    let plain = (0..map.cells())
        .filter(|&j| s[j] == 1.0 && !map.is_obstacle(j))
        .count();
    assert!(
        plain > map.free_cells() / 2,
        "{plain} of {} free cells unpenalised",
        map.free_cells()
    );
    // The two zone greys of the depot (191 and 127) give about 1.75 and 2.5 inside the zones.
    assert!(s.iter().any(|&x| (x - 2.5).abs() < 0.02), "no cell at 2.5");
    assert!(
        s.iter().any(|&x| (x - 1.75).abs() < 0.02),
        "no cell at 1.75"
    );

    eprintln!(
        "depot at factor 10: {strong_free} free keep-out cells (weight 10), {mild} free cells in speed zones, {plain} of {} free cells at 1",
        map.free_cells()
    );
    for row in 0..map.height() {
        let line: String = (0..map.width())
            .map(|col| {
                let j = map.index(col, row);
                if map.is_obstacle(j) {
                    '@'
                } else if k[j] > 1.0 {
                    'K'
                } else if s[j] > 1.0 {
                    char::from_digit(((s[j] - 1.0) * 3.0).round() as u32, 10).unwrap_or('?')
                } else {
                    '.'
                }
            })
            .collect();
        eprintln!("{line}");
    }
    let both = mask_weights(&map, 10, Some(&keepout), Some(&speed)).expect("both");
    for j in 0..map.cells() {
        assert_eq!(both[j], k[j].max(s[j]));
        assert!(both[j] >= 0.0);
    }
    let u = MotionPreferences::default().weights(&planner::PrimitiveSet::paper());
    let hidden =
        HiddenPreferences::from_ros_masks(&map, 10, Some(&keepout), Some(&speed), u.clone())
            .expect("hidden");
    assert_eq!(hidden.w(), &both[..]);
    assert!(hidden.w().iter().all(|&x| x >= 0.0));

    // A mask that does not fit the map at this factor, and no mask at all.
    let coarse = CostMap::load(depot.to_str().expect("utf-8"), 20).expect("depot");
    let e = keepout_weights(&keepout, &coarse, 10).expect_err("size mismatch");
    assert!(matches!(e, UserError::File { .. }), "{e}");
    assert!(e.to_string().contains("depot_keepout.yaml"), "{e}");
    assert!(matches!(
        HiddenPreferences::from_ros_masks(&map, 10, None, None, u),
        Err(UserError::Parameter(_))
    ));
    assert!(keepout_weights(&keepout, &map, 0).is_err());
}
