//! Snapping via-points and strokes on the campus map: the path passes the via-points in order
//! and is the cheapest over every choice of headings (checked against planning each leg with
//! the planner's A* for all heading combinations); a stroke's path is the cheapest through its
//! checkpoints (checked against a plain Dijkstra over the layered lattice); bad points are
//! refused with the reason in words and the nearest cell that snaps; a cancel check stops a
//! snap; and on a real 256² map a stroke across buildings snaps with bounded work.

use std::sync::Arc;

/// What a test needs from outside the repository (skip, or fail under `CI=true`): the one
/// helper of the workspace, shared with the tests crate.
#[path = "../../tests/src/needs.rs"]
mod needs;

use lfc_shared::testkit::random_weights;
use planner::{CostMap, Lattice, Planner, Pose, PrimitiveSet, VertexId, HEADINGS};
use rand::{Rng, SeedableRng};
use web_user::{path_cost, Blocked, Edit, SnapError, Snapper, CANCEL_POLL};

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
            (Err(SnapError::Unpassable { .. } | SnapError::Unreachable { .. }), None) => {}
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
            Err(SnapError::Unpassable { .. } | SnapError::Unreachable { .. }) => {}
            Err(e) => assert!(
                !leaves,
                "cell {:?} has motions but was refused: {e}",
                pts[1]
            ),
        }
    }
    assert!(passed >= 10, "only {passed} via-points snapped");
}

/// A task drawn by the planner (its goal reachable from its start).
fn task_of(lat: &Arc<Lattice>, seed: u64) -> (VertexId, VertexId) {
    let mut planner = Planner::shared(Arc::clone(lat));
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    let t = planner::draw_tasks(&mut planner, &mut rng, 1, &[]).expect("a task")[0];
    (t.start, t.goal)
}

fn cell_vertices(lat: &Lattice, [col, row]: [i64; 2]) -> Vec<VertexId> {
    (0..lat.headings())
        .map(|heading| vertex(lat, col as usize, row as usize, heading))
        .collect()
}

#[test]
fn a_via_point_the_robot_cannot_pass_is_refused_with_why_and_the_nearest_cell_that_snaps() {
    let (map, lat) = campus();
    let snapper = Snapper::new(Arc::clone(&map), Arc::clone(&lat));
    let mut planner = Planner::shared(Arc::clone(&lat));
    let (w, u) = (vec![1.0; lat.cells()], vec![1.0; lat.primitives().len()]);
    let task = task_of(&lat, 4);
    let mut refused = [0usize; 3];
    for row in 0..map.height() as i64 {
        for col in 0..map.width() as i64 {
            let cell = [col, row];
            let vertices = cell_vertices(&lat, cell);
            if !vertices.iter().any(|&v| lat.out_degree(v) > 0) {
                continue;
            }
            let Err(e) = snapper.snap(&Edit::Via(vec![cell]), task, &w, &u) else {
                continue;
            };
            let SnapError::Unpassable { reason, .. } = e else {
                panic!("{cell:?}: a cell with motions refused as {e:?}");
            };
            // The reason agrees with which headings the start reaches and which reach the goal.
            let arrive: Vec<bool> = vertices
                .iter()
                .map(|&v| planner.reachable(task.0, v))
                .collect();
            let leave: Vec<bool> = vertices
                .iter()
                .map(|&v| planner.reachable(v, task.1))
                .collect();
            assert!(
                !(0..vertices.len()).any(|h| arrive[h] && leave[h]),
                "{cell:?} can be passed at some heading"
            );
            let expected = if arrive.iter().any(|&a| a) {
                Blocked::CannotLeave
            } else if leave.iter().any(|&l| l) {
                Blocked::CannotArrive
            } else {
                Blocked::CutOff
            };
            assert_eq!(reason, expected, "{cell:?}: {e}");
            let text = e.to_string();
            let words = match reason {
                Blocked::CannotLeave => "cannot drive on from there toward the goal",
                Blocked::CannotArrive => "cannot get to via-point 1",
                Blocked::CutOff => "nor drive from there to the goal",
            };
            assert!(text.contains(words), "{text}");
            assert!(text.contains(&format!("column {col}, row {row}")), "{text}");
            // The nearest cell that snaps is offered, and snaps.
            let (index, near) = e
                .suggestion()
                .unwrap_or_else(|| panic!("no cell offered: {text}"));
            assert_eq!(index, 0);
            assert!(
                text.contains(&format!("try column {}, row {}", near[0], near[1])),
                "{text}"
            );
            let s = snapper
                .snap(&Edit::Via(vec![near]), task, &w, &u)
                .unwrap_or_else(|e| panic!("{cell:?}: the offered {near:?} does not snap: {e}"));
            assert!(cells(&lat, &s.vertices).contains(&near));
            let d2 = |c: [i64; 2]| (c[0] - col).pow(2) + (c[1] - row).pow(2);
            for r in (row - 3)..=(row + 3) {
                for c in (col - 3)..=(col + 3) {
                    let closer = d2([c, r]) < d2(near) && [c, r] != cell;
                    if closer && map.contains(c, r) {
                        assert!(
                            snapper
                                .snap(&Edit::Via(vec![[c, r]]), task, &w, &u)
                                .is_err(),
                            "{cell:?}: {:?} is nearer than the offered {near:?} and snaps",
                            [c, r]
                        );
                    }
                }
            }
            refused[reason as usize] += 1;
        }
    }
    println!("refused cells with motions (cannot leave, cannot arrive, cut off): {refused:?}");
    assert!(refused[Blocked::CannotLeave as usize] > 0, "{refused:?}");
}

#[test]
fn a_via_point_in_an_obstacle_or_a_hemmed_cell_is_offered_the_nearest_cell_that_snaps() {
    let (map, lat) = campus();
    let snapper = Snapper::new(Arc::clone(&map), Arc::clone(&lat));
    let (w, u) = (vec![1.0; lat.cells()], vec![1.0; lat.primitives().len()]);
    let task = task_of(&lat, 4);
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(8);
    let good = interior_cells(&map, &mut rng, 1)[0];
    let mut offered = (0, 0);
    for j in (0..map.cells()).step_by(7) {
        let bad = [(j % map.width()) as i64, (j / map.width()) as i64];
        // the refused point second, after one that snaps
        let Err(e) = snapper.snap(&Edit::Via(vec![good, bad]), task, &w, &u) else {
            continue;
        };
        let hemmed = matches!(e, SnapError::Hemmed { .. });
        if !(matches!(e, SnapError::Obstacle { .. }) || hemmed) {
            continue;
        }
        let (index, near) = e
            .suggestion()
            .unwrap_or_else(|| panic!("no cell offered: {e}"));
        assert_eq!(index, 1, "{e}");
        let text = e.to_string();
        assert!(text.contains("via-point 2"), "{text}");
        assert!(
            text.contains(&format!("try column {}, row {}", near[0], near[1])),
            "{text}"
        );
        let moved = Edit::Via(vec![good, near]);
        let s = snapper
            .snap(&moved, task, &w, &u)
            .unwrap_or_else(|e| panic!("the offered {near:?} for {bad:?} does not snap: {e}"));
        assert!(cells(&lat, &s.vertices).contains(&near));
        if hemmed {
            offered.1 += 1;
        } else {
            offered.0 += 1;
        }
    }
    println!("offered cells for (obstacles, hemmed cells): {offered:?}");
    assert!(offered.0 >= 10, "{offered:?}");
}

#[test]
fn a_cancel_check_stops_a_snap_at_its_first_poll() {
    let (map, lat) = campus();
    let snapper = Snapper::new(Arc::clone(&map), Arc::clone(&lat));
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(21);
    let (w, u) = random_weights(&mut rng, lat.cells(), lat.primitives().len());
    let task = task_of(&lat, 4);
    // A long stroke to and fro over the map: many thousand states to search.
    let centre = |p: [i64; 2]| (p[0] as f64 + 0.5, p[1] as f64 + 0.5);
    let corners: Vec<(f64, f64)> = interior_cells(&map, &mut rng, 12)
        .into_iter()
        .map(centre)
        .collect();
    let mut points = Vec::new();
    for s in corners.windows(2) {
        for i in 0..40 {
            let f = i as f64 / 40.0;
            points.push([
                s[0].0 + f * (s[1].0 - s[0].0),
                s[0].1 + f * (s[1].1 - s[0].1),
            ]);
        }
    }
    let zigzag = Edit::Stroke(points);
    let full = snapper
        .snap(&zigzag, task, &w, &u)
        .expect("the stroke snaps");
    assert!(full.expanded > 4 * CANCEL_POLL, "{} states", full.expanded);
    // never cancelled: the same as snap
    let same = snapper.snap_until(&zigzag, task, &w, &u, &|| false);
    assert_eq!(same.as_ref(), Ok(&full));
    // cancelled at the first question, or the third
    for stop_at in [1, 3] {
        let asked = std::cell::Cell::new(0);
        let cancelled = || {
            asked.set(asked.get() + 1);
            asked.get() >= stop_at
        };
        let e = snapper
            .snap_until(&zigzag, task, &w, &u, &cancelled)
            .unwrap_err();
        assert_eq!(e, SnapError::Cancelled);
        // asked every CANCEL_POLL expansions: stopped after stop_at · CANCEL_POLL of them
        assert_eq!(asked.get(), stop_at);
    }
}

#[test]
fn a_stroke_across_buildings_on_a_real_map_snaps_with_bounded_work() {
    let Some(file) = needs::shared_map("Berlin_1_256.map") else {
        return;
    };
    let map = Arc::new(CostMap::load(&file, 1).expect("the Berlin map"));
    let lat = Arc::new(Lattice::build(&map, &PrimitiveSet::paper()));
    let snapper = Snapper::new(Arc::clone(&map), Arc::clone(&lat));
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(5);
    let uniform = (vec![1.0; lat.cells()], vec![1.0; lat.primitives().len()]);
    let random = random_weights(&mut rng, lat.cells(), lat.primitives().len());
    // straight from cell (234, 25) to cell (165, 185), over several blocks, every half cell
    let (a, b) = ((234.5, 25.5), (165.5, 185.5));
    let stroke: Vec<[f64; 2]> = (0..=400)
        .map(|i| {
            let f = i as f64 / 400.0;
            [a.0 + f * (b.0 - a.0), a.1 + f * (b.1 - a.1)]
        })
        .collect();
    for (h0, h1) in [(0, 0), (3, 3), (1, 2)] {
        let task = (vertex(&lat, 234, 25, h0), vertex(&lat, 165, 185, h1));
        for (w, u) in [&uniform, &random] {
            let s = snapper
                .snap(&Edit::Stroke(stroke.clone()), task, w, u)
                .expect("the stroke snaps");
            lat.path_features(&s.vertices).expect("a lattice path");
            assert_eq!((s.vertices[0], *s.vertices.last().unwrap()), task);
            // about 60,000 states (all searches); an exhaustive layered search has 40 million
            assert!(s.expanded <= 120_000, "{} states expanded", s.expanded);
        }
    }
}

/// A stroke's stops as the module documents them: the kept points (each at least a quarter
/// cell from the one before), its first and last cell, and checkpoints every
/// `CHECKPOINT_SPACING` along it (wider on a long stroke), a vertex passing one when its cell
/// centre lies within `CHECKPOINT_RADIUS`.
struct StrokeStops {
    kept: Vec<(f64, f64)>,
    /// `(point, radius)`: a cell `(col, row)` passes when `|(col, row) − point| ≤ radius`.
    stops: Vec<((f64, f64), f64)>,
}

fn stroke_stops(points: &[[f64; 2]]) -> StrokeStops {
    let mut kept: Vec<(f64, f64)> = Vec::new();
    for &[x, y] in points {
        match kept.last() {
            Some(&(px, py)) if (x - px).hypot(y - py) < 0.25 => {}
            _ => kept.push((x, y)),
        }
    }
    let total: f64 = kept
        .windows(2)
        .map(|s| (s[1].0 - s[0].0).hypot(s[1].1 - s[0].1))
        .sum();
    let spacing = web_user::CHECKPOINT_SPACING.max(total / (web_user::MAX_CHECKPOINTS + 1) as f64);
    let cell = |p: (f64, f64)| (p.0.floor(), p.1.floor());
    let mut stops = vec![(cell(kept[0]), 0.0)];
    let (mut next, mut walked) = (spacing, 0.0);
    for s in kept.windows(2) {
        let len = (s[1].0 - s[0].0).hypot(s[1].1 - s[0].1);
        while next <= walked + len && next < total - spacing / 2.0 {
            let t = if len > 0.0 {
                (next - walked) / len
            } else {
                0.0
            };
            let p = (
                s[0].0 + t * (s[1].0 - s[0].0),
                s[0].1 + t * (s[1].1 - s[0].1),
            );
            stops.push(((p.0 - 0.5, p.1 - 0.5), web_user::CHECKPOINT_RADIUS));
            next += spacing;
        }
        walked += len;
    }
    stops.push((cell(kept[kept.len() - 1]), 0.0));
    StrokeStops { kept, stops }
}

fn passes(lat: &Lattice, stop: &((f64, f64), f64), v: VertexId) -> bool {
    let p = lat.pose(v).expect("a vertex");
    (p.col as f64 - stop.0 .0).hypot(p.row as f64 - stop.0 .1) <= stop.1
}

/// `w` plus the corridor penalty on every cell whose centre lies farther than
/// `CORRIDOR_RADIUS` from the stroke.
fn corridor(lat: &Lattice, kept: &[(f64, f64)], w: &[f64]) -> Vec<f64> {
    let penalty = web_user::CORRIDOR_PENALTY * w.iter().copied().fold(1.0, f64::max);
    let near = |c: (f64, f64), a: (f64, f64), b: (f64, f64)| {
        let d = (b.0 - a.0, b.1 - a.1);
        let len2 = d.0 * d.0 + d.1 * d.1;
        let t = if len2 > 0.0 {
            (((c.0 - a.0) * d.0 + (c.1 - a.1) * d.1) / len2).clamp(0.0, 1.0)
        } else {
            0.0
        };
        (c.0 - a.0 - t * d.0).hypot(c.1 - a.1 - t * d.1) <= web_user::CORRIDOR_RADIUS
    };
    let segments: Vec<((f64, f64), (f64, f64))> = if kept.len() == 1 {
        vec![(kept[0], kept[0])]
    } else {
        kept.windows(2).map(|s| (s[0], s[1])).collect()
    };
    (0..lat.cells())
        .map(|j| {
            let c = (
                (j % lat.width()) as f64 + 0.5,
                (j / lat.width()) as f64 + 0.5,
            );
            if segments.iter().any(|&(a, b)| near(c, a, b)) {
                w[j]
            } else {
                w[j] + penalty
            }
        })
        .collect()
}

/// The least cost from `(0, start)` to `(n, goal)` over the layered lattice of `stops` (plain
/// Dijkstra; leg 0 and leg n under `w`, the others under `inner`).
fn layered_least(
    lat: &Lattice,
    task: (VertexId, VertexId),
    stops: &[((f64, f64), f64)],
    (w, inner, u): (&[f64], &[f64], &[f64]),
) -> Option<f64> {
    use std::cmp::Reverse;
    let n = stops.len();
    let vs = lat.num_vertices();
    let mut dist = vec![f64::INFINITY; (n + 1) * vs];
    let mut open = std::collections::BinaryHeap::new();
    let key = |s: usize, v: VertexId| s * vs + v as usize;
    dist[key(0, task.0)] = 0.0;
    open.push((Reverse(OrderedCost(0.0)), 0usize, task.0));
    while let Some((Reverse(OrderedCost(g)), s, v)) = open.pop() {
        if g > dist[key(s, v)] {
            continue;
        }
        if s == n && v == task.1 {
            return Some(g);
        }
        if s < n && passes(lat, &stops[s], v) && g < dist[key(s + 1, v)] {
            dist[key(s + 1, v)] = g;
            open.push((Reverse(OrderedCost(g)), s + 1, v));
        }
        let leg_w = if s == 0 || s == n { w } else { inner };
        for (_, t, k) in lat.out_edges(v) {
            let c = g + lat.edge_cost(v, k, leg_w, u);
            if c < dist[key(s, t)] {
                dist[key(s, t)] = c;
                open.push((Reverse(OrderedCost(c)), s, t));
            }
        }
    }
    None
}

/// The cost of `path` under the same legs, at the best choice of where it passes each stop.
fn layered_cost(
    lat: &Lattice,
    path: &[VertexId],
    stops: &[((f64, f64), f64)],
    (w, inner, u): (&[f64], &[f64], &[f64]),
) -> f64 {
    let n = stops.len();
    let mut best = vec![f64::INFINITY; n + 1];
    best[0] = 0.0;
    for (i, &v) in path.iter().enumerate() {
        for s in 0..n {
            if passes(lat, &stops[s], v) {
                best[s + 1] = best[s + 1].min(best[s]);
            }
        }
        if let Some(&t) = path.get(i + 1) {
            let k = lat.edge_between(v, t).expect("a lattice edge");
            best = (0..=n)
                .map(|s| {
                    let leg_w = if s == 0 || s == n { w } else { inner };
                    best[s] + lat.edge_cost(v, k, leg_w, u)
                })
                .collect();
        }
    }
    best[n]
}

/// A cost ordered for the open list of [`layered_least`].
#[derive(Debug, Clone, Copy, PartialEq)]
struct OrderedCost(f64);
impl Eq for OrderedCost {}
impl Ord for OrderedCost {
    fn cmp(&self, other: &Self) -> std::cmp::Ordering {
        self.0.total_cmp(&other.0)
    }
}
impl PartialOrd for OrderedCost {
    fn partial_cmp(&self, other: &Self) -> Option<std::cmp::Ordering> {
        Some(self.cmp(other))
    }
}

/// Whether each vertex can be reached from `from` (forward) or reaches it (backward).
fn reachable_all(lat: &Lattice, from: VertexId, forward: bool) -> Vec<bool> {
    let vs = lat.num_vertices();
    let mut into: Vec<Vec<VertexId>> = vec![Vec::new(); if forward { 0 } else { vs }];
    if !forward {
        for v in 0..vs as VertexId {
            for (_, t, _) in lat.out_edges(v) {
                into[t as usize].push(v);
            }
        }
    }
    let mut seen = vec![false; vs];
    let mut queue = vec![from];
    seen[from as usize] = true;
    while let Some(v) = queue.pop() {
        let next: Vec<VertexId> = if forward {
            lat.out_edges(v).map(|(_, t, _)| t).collect()
        } else {
            into[v as usize].clone()
        };
        for t in next {
            if !seen[t as usize] {
                seen[t as usize] = true;
                queue.push(t);
            }
        }
    }
    seen
}

#[test]
fn a_stroke_snaps_to_the_cheapest_path_through_its_checkpoints_in_order() {
    let (map, lat) = campus();
    let snapper = Snapper::new(Arc::clone(&map), Arc::clone(&lat));
    let mut planner = Planner::shared(Arc::clone(&lat));
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(12);
    let (mut checked, mut dropped, mut refused) = (0, 0, 0);
    for trial in 0..24 {
        let (w, u) = if trial % 2 == 0 {
            (vec![1.0; lat.cells()], vec![1.0; lat.primitives().len()])
        } else {
            random_weights(&mut rng, lat.cells(), lat.primitives().len())
        };
        let task = task_of(&lat, 100 + trial);
        if !planner.reachable(task.1, task.0) {
            continue; // the checkpoints kept below are those of one component
        }
        // From a free cell through random cells (across obstacles too) to a free cell, sampled
        // every half cell.
        let centre = |p: [i64; 2]| (p[0] as f64 + 0.5, p[1] as f64 + 0.5);
        let ends = interior_cells(&map, &mut rng, 2);
        let mut corners = vec![centre(ends[0])];
        for _ in 0..trial % 3 {
            corners.push(centre([
                rng.random_range(0..map.width() as i64),
                rng.random_range(0..map.height() as i64),
            ]));
        }
        corners.push(centre(ends[1]));
        let mut points = Vec::new();
        for s in corners.windows(2) {
            let steps = ((s[1].0 - s[0].0).hypot(s[1].1 - s[0].1) * 2.0)
                .ceil()
                .max(1.0) as usize;
            for i in 0..steps {
                let f = i as f64 / steps as f64;
                points.push([
                    s[0].0 + f * (s[1].0 - s[0].0),
                    s[0].1 + f * (s[1].1 - s[0].1),
                ]);
            }
        }
        let last = corners[corners.len() - 1];
        points.push([last.0, last.1]);
        // The checkpoints some path from the start to the goal passes; the ends must be.
        let from_start = reachable_all(&lat, task.0, true);
        let to_goal = reachable_all(&lat, task.1, false);
        let all = stroke_stops(&points);
        let passable = |stop: &((f64, f64), f64)| {
            (0..lat.num_vertices() as VertexId)
                .any(|v| from_start[v as usize] && to_goal[v as usize] && passes(&lat, stop, v))
        };
        let keep: Vec<bool> = all.stops.iter().map(passable).collect();
        let result = snapper.snap(&Edit::Stroke(points), task, &w, &u);
        if !(keep[0] && keep[keep.len() - 1]) {
            assert!(
                result.is_err(),
                "trial {trial}: an end no path passes, snapped"
            );
            refused += 1;
            continue;
        }
        let stops: Vec<((f64, f64), f64)> = all
            .stops
            .iter()
            .zip(&keep)
            .filter(|(_, k)| **k)
            .map(|(s, _)| *s)
            .collect();
        dropped += all.stops.len() - stops.len();
        let inner = corridor(&lat, &all.kept, &w);
        let legs = (w.as_slice(), inner.as_slice(), u.as_slice());
        let least = layered_least(&lat, task, &stops, legs).expect("the kept stops in order");
        let s = result.unwrap_or_else(|e| panic!("trial {trial}: {e}"));
        lat.path_features(&s.vertices).expect("a lattice path");
        assert_eq!((s.vertices[0], *s.vertices.last().unwrap()), task);
        let cost = layered_cost(&lat, &s.vertices, &stops, legs);
        assert!(
            (cost - least).abs() <= 1e-9 * least.max(1.0),
            "trial {trial}: snapped at {cost}, the least is {least}"
        );
        checked += 1;
    }
    println!("{checked} strokes checked, {dropped} checkpoints left out, {refused} refused");
    assert!(
        checked >= 12 && dropped > 0,
        "{checked} checked, {dropped} dropped"
    );
}

#[test]
fn via_points_on_a_real_map_are_passed_at_the_least_cost_over_all_headings() {
    let Some(file) = needs::shared_map("Berlin_1_256.map") else {
        return;
    };
    let map = Arc::new(CostMap::load(&file, 1).expect("the Berlin map"));
    let lat = Arc::new(Lattice::build(&map, &PrimitiveSet::paper()));
    let snapper = Snapper::new(Arc::clone(&map), Arc::clone(&lat));
    let mut planner = Planner::shared(Arc::clone(&lat));
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(30);
    let mut checked = 0;
    for trial in 0..6 {
        let (w, u) = if trial % 2 == 0 {
            (vec![1.0; lat.cells()], vec![1.0; lat.primitives().len()])
        } else {
            random_weights(&mut rng, lat.cells(), lat.primitives().len())
        };
        let task = task_of(&lat, 200 + trial);
        let via = interior_cells(&map, &mut rng, 1 + trial as usize % 2);
        let expected = brute_force(&mut planner, &lat, task, &via, &w, &u);
        match (
            snapper.snap(&Edit::Via(via.clone()), task, &w, &u),
            expected,
        ) {
            (Ok(s), Some(best)) => {
                assert!(
                    (s.cost - best).abs() <= 1e-9 * best.max(1.0),
                    "trial {trial}: snapped {} vs best over all headings {best}",
                    s.cost
                );
                checked += 1;
            }
            (Err(SnapError::Unpassable { .. }), None) => {}
            (got, want) => panic!("trial {trial}: snapped {got:?}, brute force {want:?}"),
        }
    }
    assert!(checked >= 4, "only {checked} of 6 trials had a path");
}
