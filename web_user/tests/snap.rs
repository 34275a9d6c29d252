//! Snapping via-points and strokes on the campus map: the path passes the via-points in order
//! and is the cheapest over every choice of headings (checked against planning each leg with
//! the planner's A* for all heading combinations); bad points are refused with the reason.

use std::sync::Arc;

/// What a test needs from outside the repository (skip, or fail under `CI=true`): the one
/// helper of the workspace, shared with the tests crate.
#[path = "../../tests/src/needs.rs"]
mod needs;

use lfc_shared::testkit::random_weights;
use planner::{CostMap, Lattice, Planner, Pose, PrimitiveSet, VertexId, HEADINGS};
use rand::{Rng, SeedableRng};
use web_user::{path_cost, Edit, SnapError, Snapper};

fn campus() -> (Arc<CostMap>, Arc<Lattice>) {
    let map = CostMap::campus();
    let lattice = Lattice::build(&map, &PrimitiveSet::paper());
    (Arc::new(map), Arc::new(lattice))
}

fn vertex(lat: &Lattice, col: usize, row: usize, heading: usize) -> VertexId {
    lat.vertex(Pose { col, row, heading }).expect("on the map")
}

/// Free cells every neighbour of which is free, drawn at random.
fn interior_cells(map: &CostMap, rng: &mut rand_chacha::ChaCha8Rng, n: usize) -> Vec<[i64; 2]> {
    let mut out = Vec::new();
    while out.len() < n {
        let col = rng.random_range(1..map.width() as i64 - 1);
        let row = rng.random_range(1..map.height() as i64 - 1);
        if (-1..=1).all(|d| (-1..=1).all(|e| map.is_free(col + e, row + d))) {
            out.push([col, row]);
        }
    }
    out
}

fn cells(lat: &Lattice, path: &[VertexId]) -> Vec<[i64; 2]> {
    path.iter()
        .map(|&v| {
            let p = lat.pose(v).expect("a vertex");
            [p.col as i64, p.row as i64]
        })
        .collect()
}

/// The cheapest cost through the via-points by brute force: every heading at every via-point,
/// each leg planned by the planner.
fn brute_force(
    planner: &mut Planner,
    lat: &Lattice,
    task: (VertexId, VertexId),
    via: &[[i64; 2]],
    w: &[f64],
    u: &[f64],
) -> Option<f64> {
    let n = via.len();
    let mut best: Option<f64> = None;
    for combo in 0..HEADINGS.pow(n as u32) {
        let mut stops = vec![task.0];
        let mut c = combo;
        for v in via {
            stops.push(vertex(lat, v[0] as usize, v[1] as usize, c % HEADINGS));
            c /= HEADINGS;
        }
        stops.push(task.1);
        let mut total = 0.0;
        let mut ok = true;
        for leg in stops.windows(2) {
            if leg[0] == leg[1] {
                continue;
            }
            match planner.plan(w, u, leg[0], leg[1]) {
                Ok(p) => total += p.cost,
                Err(_) => {
                    ok = false;
                    break;
                }
            }
        }
        if ok && best.is_none_or(|b| total < b) {
            best = Some(total);
        }
    }
    best
}

#[test]
fn via_points_are_passed_in_order_at_the_least_cost_over_all_headings() {
    let (map, lat) = campus();
    let snapper = Snapper::new(Arc::clone(&map), Arc::clone(&lat));
    let mut planner = Planner::shared(Arc::clone(&lat));
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(15);
    let mut checked = 0;
    for trial in 0..12 {
        let (w, u) = random_weights(&mut rng, lat.cells(), lat.primitives().len());
        let ends = interior_cells(&map, &mut rng, 2);
        let task = (
            vertex(
                &lat,
                ends[0][0] as usize,
                ends[0][1] as usize,
                rng.random_range(0..4),
            ),
            vertex(
                &lat,
                ends[1][0] as usize,
                ends[1][1] as usize,
                rng.random_range(0..4),
            ),
        );
        let via = interior_cells(&map, &mut rng, 1 + trial % 3);
        let expected = brute_force(&mut planner, &lat, task, &via, &w, &u);
        match (
            snapper.snap(&Edit::Via(via.clone()), task, &w, &u),
            expected,
        ) {
            (Ok(s), Some(best)) => {
                lat.path_features(&s.vertices).expect("a lattice path");
                assert_eq!((s.vertices[0], *s.vertices.last().unwrap()), task);
                let passed = cells(&lat, &s.vertices);
                let mut at = 0;
                for v in &via {
                    at += passed[at..]
                        .iter()
                        .position(|c| c == v)
                        .unwrap_or_else(|| panic!("trial {trial}: {v:?} not passed in order"));
                }
                assert!(
                    (s.cost - best).abs() <= 1e-9 * best.max(1.0),
                    "trial {trial}: snapped {} vs best over all headings {best}",
                    s.cost
                );
                assert_eq!(s.cost, path_cost(&lat, &s.vertices, &w, &u));
                checked += 1;
            }
            (Err(SnapError::Unreachable { .. }), None) => {}
            (got, want) => panic!("trial {trial}: snapped {got:?}, brute force {want:?}"),
        }
    }
    assert!(checked >= 8, "only {checked} of 12 trials had a path");
}

#[test]
fn bad_points_are_refused_with_the_reason() {
    let (map, lat) = campus();
    let snapper = Snapper::new(Arc::clone(&map), Arc::clone(&lat));
    let (w, u) = (vec![1.0; lat.cells()], vec![1.0; lat.primitives().len()]);
    let free = (0..map.height())
        .flat_map(|r| (0..map.width()).map(move |c| (c, r)))
        .filter(|&(c, r)| {
            map.is_free(c as i64, r as i64) && lat.out_degree(vertex(&lat, c, r, 0)) > 0
        })
        .collect::<Vec<_>>();
    let task = (
        vertex(&lat, free[0].0, free[0].1, 0),
        vertex(&lat, free[free.len() - 1].0, free[free.len() - 1].1, 0),
    );
    let obstacle = (0..map.cells())
        .find(|&j| map.is_obstacle(j))
        .expect("an obstacle");
    let (oc, or) = (
        (obstacle % map.width()) as i64,
        (obstacle / map.width()) as i64,
    );
    let e = snapper
        .snap(&Edit::Via(vec![[oc, or]]), task, &w, &u)
        .unwrap_err();
    assert!(matches!(e, SnapError::Obstacle { .. }), "{e}");
    assert!(
        e.to_string().contains("via-point 1") && e.to_string().contains("obstacle"),
        "{e}"
    );
    let e = snapper
        .snap(&Edit::Via(vec![[-1, 3]]), task, &w, &u)
        .unwrap_err();
    assert!(matches!(e, SnapError::OffMap { .. }), "{e}");
    assert_eq!(
        snapper.snap(&Edit::Via(vec![]), task, &w, &u).unwrap_err(),
        SnapError::Empty
    );
    let e = snapper
        .snap(
            &Edit::Stroke(vec![[1.5, 1.5], [f64::NAN, 2.0]]),
            task,
            &w,
            &u,
        )
        .unwrap_err();
    assert_eq!(e, SnapError::BadPoint { index: 1 });
    let e = snapper
        .snap(
            &Edit::Via(vec![[free[1].0 as i64, free[1].1 as i64]]),
            task,
            &w,
            &[1.0],
        )
        .unwrap_err();
    assert!(matches!(e, SnapError::Weights(_)), "{e}");
}

#[test]
fn a_stroke_is_followed_and_joined_to_the_start_and_goal() {
    let (map, lat) = campus();
    let snapper = Snapper::new(Arc::clone(&map), Arc::clone(&lat));
    let mut planner = Planner::shared(Arc::clone(&lat));
    let (w, u) = (vec![1.0; lat.cells()], vec![1.0; lat.primitives().len()]);
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
    let (mut followed, mut snapped) = (0, 0);
    for trial in 0..200 {
        let pts = interior_cells(&map, &mut rng, 3);
        let task = (
            vertex(&lat, pts[0][0] as usize, pts[0][1] as usize, 0),
            vertex(&lat, pts[2][0] as usize, pts[2][1] as usize, 0),
        );
        if planner.plan(&w, &u, task.0, task.1).is_err() {
            continue;
        }
        // A stroke from the start's cell through the middle point to the goal's cell.
        let centre = |p: [i64; 2]| (p[0] as f64 + 0.5, p[1] as f64 + 0.5);
        let mut stroke = Vec::new();
        for (a, b) in [
            (centre(pts[0]), centre(pts[1])),
            (centre(pts[1]), centre(pts[2])),
        ] {
            for i in 0..20 {
                let t = i as f64 / 20.0;
                stroke.push([a.0 + t * (b.0 - a.0), a.1 + t * (b.1 - a.1)]);
            }
        }
        stroke.push([centre(pts[2]).0, centre(pts[2]).1]);
        // A person draws through free space: strokes across obstacles are not this test's.
        if stroke
            .iter()
            .any(|p| !map.is_free(p[0].floor() as i64, p[1].floor() as i64))
        {
            continue;
        }
        let Ok(s) = snapper.snap(&Edit::Stroke(stroke), task, &w, &u) else {
            continue;
        };
        snapped += 1;
        lat.path_features(&s.vertices).expect("a lattice path");
        assert_eq!(
            (s.vertices[0], *s.vertices.last().unwrap()),
            task,
            "trial {trial}"
        );
        let near = cells(&lat, &s.vertices)
            .iter()
            .any(|c| (c[0] - pts[1][0]).abs() <= 2 && (c[1] - pts[1][1]).abs() <= 2);
        followed += near as usize;
    }
    println!("{followed} of {snapped} snapped strokes pass within 2 cells of their middle point");
    assert!(
        snapped >= 10,
        "only {snapped} strokes through free space snapped"
    );
    // The checkpoints keep the correction on the stroke in order (a corridor alone lets 11 of
    // these 20 strokes be cut short).
    assert!(
        followed * 10 >= snapped * 9,
        "only {followed} of {snapped} strokes were followed near their middle point"
    );
}

#[test]
fn edits_too_large_or_off_the_map_are_refused_before_any_search() {
    let (map, lat) = campus();
    let snapper = Snapper::new(Arc::clone(&map), Arc::clone(&lat));
    let (w, u) = (vec![1.0; lat.cells()], vec![1.0; lat.primitives().len()]);
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
    let pts = interior_cells(&map, &mut rng, 2);
    let task = (
        vertex(&lat, pts[0][0] as usize, pts[0][1] as usize, 0),
        vertex(&lat, pts[1][0] as usize, pts[1][1] as usize, 0),
    );
    let centre = |p: [i64; 2]| [p[0] as f64 + 0.5, p[1] as f64 + 0.5];
    // a middle point far off the map (its length would make millions of checkpoints)
    let e = snapper
        .snap(
            &Edit::Stroke(vec![centre(pts[0]), [1e9, 0.0], centre(pts[1])]),
            task,
            &w,
            &u,
        )
        .unwrap_err();
    assert!(matches!(e, SnapError::OffMap { .. }), "{e}");
    assert!(e.to_string().contains("stroke point 1"), "{e}");
    let e = snapper
        .snap(
            &Edit::Stroke(vec![[0.5, 0.5]; web_user::MAX_STROKE_POINTS + 1]),
            task,
            &w,
            &u,
        )
        .unwrap_err();
    assert!(matches!(e, SnapError::TooMany { .. }), "{e}");
    let e = snapper
        .snap(
            &Edit::Via(vec![pts[0]; web_user::MAX_VIA_POINTS + 1]),
            task,
            &w,
            &u,
        )
        .unwrap_err();
    assert!(e.to_string().contains("via-points"), "{e}");
    // A long zigzag over the whole map is followed through a bounded number of checkpoints:
    // it snaps (or is refused as unreachable) instead of growing the search without limit.
    let (wd, ht) = (map.width() as f64, map.height() as f64);
    let zigzag: Vec<[f64; 2]> = (0..2_000)
        .map(|i| {
            let x = (i % 200) as f64 / 200.0 * (wd - 1.0) + 0.5;
            let y = if (i / 200) % 2 == 0 { 0.5 } else { ht - 0.5 };
            [x, y]
        })
        .collect();
    if let Ok(s) = snapper.snap(&Edit::Stroke(zigzag), task, &w, &u) {
        assert!(
            s.expanded <= (web_user::MAX_CHECKPOINTS + 2) * lat.num_vertices(),
            "{} states expanded",
            s.expanded
        );
    }
}

#[test]
fn via_points_snap_on_a_sixteen_heading_lattice() {
    let Some(file) = needs::shared_primitives("nav2_diff_r0.5_res0.05.json") else {
        return;
    };
    let set =
        planner::load_primitive_file(&file, planner::DEFAULT_ANGULAR_SPEED).expect("Nav2 set");
    let map = Arc::new(CostMap::campus());
    let lat = Arc::new(Lattice::build(&map, &set));
    assert_eq!(lat.headings(), 16);
    let snapper = Snapper::new(Arc::clone(&map), Arc::clone(&lat));
    let mut planner = Planner::shared(Arc::clone(&lat));
    let (w, u) = (vec![1.0; lat.cells()], vec![1.0; lat.primitives().len()]);
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(11);
    let mut passed = 0;
    for _ in 0..40 {
        let pts = interior_cells(&map, &mut rng, 3);
        let task = (
            vertex(&lat, pts[0][0] as usize, pts[0][1] as usize, 0),
            vertex(&lat, pts[2][0] as usize, pts[2][1] as usize, 0),
        );
        if planner.plan(&w, &u, task.0, task.1).is_err() {
            continue;
        }
        let leaves = (0..16)
            .any(|h| lat.out_degree(vertex(&lat, pts[1][0] as usize, pts[1][1] as usize, h)) > 0);
        match snapper.snap(&Edit::Via(vec![pts[1]]), task, &w, &u) {
            Ok(s) => {
                assert!(leaves, "a cell no motion leaves was accepted: {:?}", pts[1]);
                lat.path_features(&s.vertices).expect("a lattice path");
                assert!(cells(&lat, &s.vertices).contains(&pts[1]));
                passed += 1;
            }
            Err(SnapError::Unreachable { .. }) => {}
            Err(e) => assert!(
                !leaves,
                "cell {:?} has motions but was refused: {e}",
                pts[1]
            ),
        }
    }
    assert!(passed >= 10, "only {passed} via-points snapped");
}
