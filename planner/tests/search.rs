//! A* is optimal (equals Dijkstra), paths' costs equal their features' costs, and paths are
//! validated.

mod common;

use planner::draw_tasks;
use planner::CostMap;
use planner::PrimitiveSet;
use planner::{Lattice, PathError};
use planner::{PlanError, Planner};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

fn random_weights(rng: &mut ChaCha8Rng, n: usize, m: usize) -> (Vec<f64>, Vec<f64>) {
    let w = (0..n)
        .map(|_| match rng.random_range(0..10) {
            0 => 0.0,
            1 => rng.random_range(2.0..10.0),
            _ => rng.random_range(0.1..2.0),
        })
        .collect();
    let u = (0..m).map(|_| rng.random_range(1.0..5.0)).collect();
    (w, u)
}

fn astar_equals_dijkstra(map: CostMap, pairs: usize, seed: u64) {
    let lat = Lattice::build(&map, &PrimitiveSet::paper());
    let (n, m) = (lat.cells(), lat.primitives().len());
    let mut planner = Planner::new(lat);
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let tasks = draw_tasks(&mut planner, &mut rng, pairs, &[]).unwrap();
    let mut zero_cells_on_paths = 0;
    for (k, t) in tasks.iter().enumerate() {
        let (w, u) = random_weights(&mut rng, n, m);
        let a = planner.plan(&w, &u, t.start, t.goal).unwrap();
        let d = planner.dijkstra(&w, &u, t.start, t.goal).unwrap();
        assert!(
            (a.cost - d.cost).abs() <= 1e-9 * d.cost.max(1.0),
            "task {k}: A* {} vs Dijkstra {}",
            a.cost,
            d.cost
        );
        let recomputed = a.features.cost(&w, &u);
        assert!((recomputed - a.cost).abs() <= 1e-9 * a.cost.max(1.0));
        assert_eq!(
            planner.lattice().path_features(&a.vertices).unwrap(),
            a.features
        );
        assert_eq!(a.vertices[0], t.start);
        assert_eq!(*a.vertices.last().unwrap(), t.goal);
        zero_cells_on_paths += a
            .features
            .env
            .iter()
            .filter(|&&(j, _)| w[j as usize] == 0.0)
            .count();
        assert!(a.expanded <= d.expanded);
    }
    assert!(
        zero_cells_on_paths > 0,
        "no path used a weight-0 cell: the test is too weak"
    );
}

#[test]
fn astar_equals_dijkstra_on_campus() {
    astar_equals_dijkstra(CostMap::campus(), 200, 7);
}

#[test]
fn astar_equals_dijkstra_on_random_map() {
    let Some(p) = common::shared_map("random-64-64-20.map") else {
        return;
    };
    astar_equals_dijkstra(CostMap::load(p.to_str().unwrap(), 1).unwrap(), 200, 11);
}

#[test]
fn uniform_weights_give_path_length_plus_time() {
    let lat = Lattice::build(&CostMap::campus(), &PrimitiveSet::paper());
    let (n, m) = (lat.cells(), lat.primitives().len());
    let mut planner = Planner::new(lat);
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    let t = draw_tasks(&mut planner, &mut rng, 1, &[]).unwrap()[0];
    let p = planner
        .plan(&vec![1.0; n], &vec![1.0; m], t.start, t.goal)
        .unwrap();
    // every free cell at prior weights costs 2 per cell of length (w = 1 plus t at u = 1)
    assert!((p.cost - 2.0 * p.features.length()).abs() < 1e-9);
}

#[test]
fn bad_requests_are_errors() {
    let lat = Lattice::build(&CostMap::campus(), &PrimitiveSet::paper());
    let (n, m) = (lat.cells(), lat.primitives().len());
    let mut planner = Planner::new(lat);
    let (w, u) = (vec![1.0; n], vec![1.0; m]);
    let e = planner.plan(&w[1..], &u, 0, 1).unwrap_err();
    assert!(
        matches!(e, PlanError::Weights(_)) && e.to_string().contains("2752"),
        "{e}"
    );
    let mut bad = w.clone();
    bad[5] = -1.0;
    assert!(planner
        .plan(&bad, &u, 0, 1)
        .unwrap_err()
        .to_string()
        .contains("w[5]"));
    let e = planner.plan(&w, &u, 0, 99_999).unwrap_err();
    assert!(
        matches!(e, PlanError::OutOfRange { what: "goal", .. }),
        "{e}"
    );
    // vertex 0 is the top-left corner, a wall on campus
    assert!(matches!(
        planner.plan(&w, &u, 0, 500).unwrap_err(),
        PlanError::Blocked { .. }
    ));
}

#[test]
fn unreachable_goal_is_reported() {
    // two rooms split by a wall
    let dir = std::env::temp_dir().join(format!("lfc-search-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let p = dir.join("split.map");
    std::fs::write(&p, "height 3\nwidth 7\nmap\n...@...\n...@...\n...@...\n").unwrap();
    let lat = Lattice::build(
        &CostMap::load(p.to_str().unwrap(), 1).unwrap(),
        &PrimitiveSet::paper(),
    );
    let mut planner = Planner::new(lat);
    let (s, g) = ((7 + 1) * 4, (7 + 5) * 4);
    let e = planner.plan(&[1.0; 21], &[1.0; 7], s, g).unwrap_err();
    assert!(matches!(e, PlanError::Unreachable { .. }), "{e}");
    assert!(!planner.reachable(s, g));
}

#[test]
fn vertex_sequences_are_validated() {
    let lat = Lattice::build(&CostMap::open(6, 6).unwrap(), &PrimitiveSet::paper());
    let v = |c: usize, r: usize, h: usize| ((r * 6 + c) * 4 + h) as u32;
    assert_eq!(lat.path_features(&[]).unwrap_err(), PathError::Empty);
    assert!(matches!(
        lat.path_features(&[v(1, 1, 0), 999]),
        Err(PathError::OutOfRange { index: 1, .. })
    ));
    assert_eq!(
        lat.path_features(&[v(1, 1, 0), v(2, 1, 0), v(4, 1, 0)])
            .unwrap_err(),
        PathError::NoEdge {
            index: 1,
            from: v(2, 1, 0),
            to: v(4, 1, 0)
        }
    );
    let f = lat
        .path_features(&[v(1, 1, 0), v(2, 1, 0), v(3, 0, 1)])
        .unwrap();
    assert!((f.motion[0] - 1.0).abs() < 1e-12);
    assert!(f.motion[1] > 1.5);
    assert_eq!(lat.path_features(&[v(1, 1, 0)]).unwrap().env, vec![]);
}

#[test]
fn plan_many_equals_single_plans() {
    let lat = Lattice::build(&CostMap::campus(), &PrimitiveSet::paper());
    let (n, m) = (lat.cells(), lat.primitives().len());
    let mut planner = Planner::new(lat);
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    let tasks = draw_tasks(&mut planner, &mut rng, 20, &[]).unwrap();
    let (w, u) = random_weights(&mut rng, n, m);
    let many = planner.plan_many(&w, &u, &tasks).unwrap();
    for (t, p) in tasks.iter().zip(many) {
        assert_eq!(p.unwrap(), planner.plan(&w, &u, t.start, t.goal).unwrap());
    }
}
