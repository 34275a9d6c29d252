//! The constraint library: placement, determinism, drawing and painting (docs/DESIGN.md §5).

mod common;

use planner::CostMap;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use user_sim::UserError;
use user_sim::{
    clearance, hidden_cell_weights, Area, AreaKind, ConstraintLibrary, LIBRARY_SIZE, MAX_SIDE,
    MIN_SIDE, TRIAL_AREAS, W_MAX,
};

/// Clearance by brute force: chessboard distance to the nearest obstacle or outside cell.
fn brute_clearance(map: &CostMap) -> Vec<u32> {
    let (w, h) = (map.width() as i64, map.height() as i64);
    let mut out = vec![0; map.cells()];
    for r in 0..h {
        for c in 0..w {
            let j = map.index(c as usize, r as usize);
            if map.is_obstacle(j) {
                continue;
            }
            // Distance to the outside ring.
            let mut best = (c + 1).min(r + 1).min(w - c).min(h - r);
            for rr in 0..h {
                for cc in 0..w {
                    if map.is_obstacle(map.index(cc as usize, rr as usize)) {
                        best = best.min((cc - c).abs().max((rr - r).abs()));
                    }
                }
            }
            out[j] = best as u32;
        }
    }
    out
}

#[test]
fn clearance_is_the_chessboard_distance_to_walls() {
    let mut obstacle = vec![false; 7 * 5];
    obstacle[2 * 7 + 3] = true;
    let small = CostMap::new(7, 5, obstacle).expect("map");
    let c = clearance(&small);
    assert_eq!(c, brute_clearance(&small));
    assert_eq!(c[small.index(3, 2)], 0);
    assert_eq!(c[small.index(0, 0)], 1);
    assert_eq!(c[small.index(1, 1)], 2);
    let campus = CostMap::campus();
    assert_eq!(clearance(&campus), brute_clearance(&campus));
}

/// Mean clearance over the free cells that areas of `kind` cover.
fn mean_clearance(map: &CostMap, lib: &ConstraintLibrary, kind: AreaKind, clear: &[u32]) -> f64 {
    let (mut sum, mut n) = (0.0, 0usize);
    for a in lib.areas().iter().filter(|a| a.kind == kind) {
        for j in a.cells(map) {
            if !map.is_obstacle(j) {
                sum += clear[j] as f64;
                n += 1;
            }
        }
    }
    assert!(n > 0, "no free cells under {kind:?} areas");
    sum / n as f64
}

fn check_library(name: &str, map: &CostMap) {
    let lib = ConstraintLibrary::generate(map, 42, LIBRARY_SIZE).expect("library");
    assert_eq!(lib.len(), 60);
    let (mut penalties, mut rewards) = (0, 0);
    for a in lib.areas() {
        assert!(
            a.col + a.width <= map.width() && a.row + a.height <= map.height(),
            "{a:?} leaves the map"
        );
        assert!((MIN_SIDE..=MAX_SIDE).contains(&a.width), "{a:?}");
        assert!((MIN_SIDE..=MAX_SIDE).contains(&a.height), "{a:?}");
        let (cc, cr) = a.centre();
        assert!(
            !map.is_obstacle(map.index(cc, cr)),
            "{a:?} is centred on an obstacle"
        );
        assert!(a.free_share(map) >= 0.5, "{a:?} is mostly over obstacles");
        match a.kind {
            AreaKind::Penalty => {
                penalties += 1;
                assert!((2.0..=W_MAX).contains(&a.weight), "{a:?}");
            }
            AreaKind::Reward => {
                rewards += 1;
                assert!((0.1..=0.5).contains(&a.weight), "{a:?}");
            }
        }
    }
    assert_eq!((penalties, rewards), (30, 30));
    let again = ConstraintLibrary::generate(map, 42, LIBRARY_SIZE).expect("library");
    assert_eq!(lib, again, "same seed must give the same library");
    let other = ConstraintLibrary::generate(map, 43, LIBRARY_SIZE).expect("library");
    assert_ne!(
        lib.areas(),
        other.areas(),
        "another seed must give another library"
    );

    // Penalties sit on narrower places than rewards, for several seeds.
    let clear = brute_clearance(map);
    for seed in [42, 43, 44] {
        let lib = ConstraintLibrary::generate(map, seed, LIBRARY_SIZE).expect("library");
        let p = mean_clearance(map, &lib, AreaKind::Penalty, &clear);
        let r = mean_clearance(map, &lib, AreaKind::Reward, &clear);
        eprintln!(
            "{name} seed {seed}: mean clearance under penalties {p:.2}, under rewards {r:.2}"
        );
        assert!(
            p < r,
            "{name} seed {seed}: penalties at clearance {p:.2}, rewards at {r:.2}"
        );
    }
}

#[test]
fn library_on_campus() {
    check_library("campus", &CostMap::campus());
}

#[test]
fn library_on_random_64_64_20() {
    let Some(path) = common::shared_map("random-64-64-20.map") else {
        return;
    };
    let map = CostMap::load(path.to_str().expect("utf-8 path"), 1).expect("map");
    check_library("random-64-64-20", &map);
}

#[test]
fn draw_is_without_replacement_and_seeded() {
    let map = CostMap::campus();
    let lib = ConstraintLibrary::generate(&map, 3, LIBRARY_SIZE).expect("library");
    let draw = |seed| {
        lib.draw(TRIAL_AREAS, &mut ChaCha8Rng::seed_from_u64(seed))
            .expect("draw")
    };
    let a = draw(9);
    assert_eq!(a.len(), 25);
    for (i, x) in a.iter().enumerate() {
        assert!(lib.areas().contains(x));
        assert!(!a[..i].contains(x), "area drawn twice");
    }
    assert_eq!(a, draw(9));
    assert_ne!(a, draw(10));
    let all = lib
        .draw(60, &mut ChaCha8Rng::seed_from_u64(1))
        .expect("draw all");
    assert_eq!(all.len(), 60);
    match lib.draw(61, &mut ChaCha8Rng::seed_from_u64(1)) {
        Err(UserError::Draw {
            requested: 61,
            available: 60,
        }) => {}
        other => panic!("expected a draw error, got {other:?}"),
    }
}

#[test]
fn later_drawn_area_wins_and_outside_is_one() {
    let map = CostMap::open(10, 8).expect("map");
    let first = Area {
        col: 1,
        row: 1,
        width: 4,
        height: 3,
        weight: 7.0,
        kind: AreaKind::Penalty,
    };
    let second = Area {
        col: 3,
        row: 2,
        width: 3,
        height: 4,
        weight: 0.2,
        kind: AreaKind::Reward,
    };
    let w = hidden_cell_weights(&map, &[first, second]);
    for r in 0..8 {
        for c in 0..10 {
            let expected = if second.contains(c, r) {
                0.2
            } else if first.contains(c, r) {
                7.0
            } else {
                1.0
            };
            assert_eq!(w[map.index(c, r)], expected, "cell ({c}, {r})");
        }
    }
    // The overlap (columns 3–4, rows 2–3) takes the later area's weight; reversed order, the
    // earlier one.
    let w2 = hidden_cell_weights(&map, &[second, first]);
    assert_eq!(w2[map.index(3, 2)], 7.0);
    assert_eq!(w2[map.index(5, 5)], 0.2);
    assert_eq!(w[map.index(3, 2)], 0.2);
}

#[test]
fn library_rejects_maps_without_room() {
    let thin = CostMap::open(1, 9).expect("map");
    assert!(matches!(
        ConstraintLibrary::generate(&thin, 1, 60),
        Err(UserError::Library(_))
    ));
    let full = CostMap::new(5, 5, vec![true; 25]).expect("map");
    let err = ConstraintLibrary::generate(&full, 1, 60).expect_err("no free cells");
    assert!(err.to_string().contains("no free cells"), "{err}");
}
