//! Lattice geometry: φ sums to the primitive length, mirroring, end poses, edge existence.

use planner::CostMap;
use planner::{Lattice, HEADINGS, HEADING_STEP};
use planner::{PrimitiveSet, Turn};

#[test]
fn footprints_sum_to_primitive_length_at_every_heading() {
    let set = PrimitiveSet::paper();
    let lat = Lattice::build(&CostMap::open(9, 9).unwrap(), &set);
    for h in 0..HEADINGS {
        for (l, p) in set.local().iter().enumerate() {
            let f = lat.footprint(h, l);
            let sum: f64 = f.cells.iter().map(|c| c.2).sum();
            assert!(
                (sum - p.length()).abs() < 1e-9,
                "{} at {h}: {sum} vs {}",
                p.name,
                p.length()
            );
            assert!(f.cells.iter().all(|c| c.2 > 0.0));
            // end pose lands on the lattice point the primitive names
            let fwd = HEADING_STEP[h];
            let left = HEADING_STEP[(h + 1) % 4];
            let expect = (
                p.forward as i64 * fwd.0 + p.left as i64 * left.0,
                p.forward as i64 * fwd.1 + p.left as i64 * left.1,
            );
            assert_eq!(f.end, expect);
            let last = f.polyline.last().unwrap();
            assert!((last.0 - 0.5 - expect.0 as f64).abs() < 1e-12);
            assert!((last.1 - 0.5 - expect.1 as f64).abs() < 1e-12);
            assert_eq!(
                f.end_heading,
                (h as i64 + p.quarter_turns as i64).rem_euclid(4) as usize
            );
            // the swept path starts and ends in its start and end cells
            assert!(f.cells.iter().any(|c| (c.0, c.1) == (0, 0)));
            assert!(f.cells.iter().any(|c| (c.0, c.1) == f.end));
        }
    }
}

#[test]
fn primitive_set_matches_the_paper() {
    let set = PrimitiveSet::paper();
    let poses: Vec<_> = set
        .local()
        .iter()
        .map(|p| (p.left, p.forward, p.quarter_turns))
        .collect();
    assert_eq!(
        poses,
        vec![
            (0, 1, 0),
            (1, 1, 1),
            (2, 1, 1),
            (1, 2, 1),
            (-1, 1, -1),
            (-2, 1, -1),
            (-1, 2, -1)
        ]
    );
    assert!((set.local()[0].length() - 1.0).abs() < 1e-12);
    // a quarter circle of radius 1 sampled with 64 chords
    let arc = 2.0 * 64.0 * (std::f64::consts::FRAC_PI_4 / 64.0).sin();
    assert!((set.local()[1].length() - arc).abs() < 1e-12);
    assert!(set.local()[2].length() > 5f64.sqrt() && set.local()[2].length() < 3.0);
    assert_eq!(set.get(1).turn(), Turn::Left);
    assert_eq!(set.get(4).turn(), Turn::Right);
    assert_eq!(set.get(0).turn(), Turn::Straight);
}

#[test]
fn left_and_right_primitives_mirror_each_other() {
    let set = PrimitiveSet::paper();
    let lat = Lattice::build(&CostMap::open(9, 9).unwrap(), &set);
    for (l, r) in [(1, 4), (2, 5), (3, 6)] {
        let (pl, pr) = (&set.local()[l], &set.local()[r]);
        assert!((pl.length() - pr.length()).abs() < 1e-15);
        for (a, b) in pl.polyline.iter().zip(&pr.polyline) {
            assert_eq!(a.0, b.0);
            assert_eq!(a.1, -b.1);
        }
        // heading east (x → col, left → −row): mirror across the row axis
        let fl = lat.footprint(0, l);
        let fr = lat.footprint(0, r);
        let mut mirrored: Vec<_> = fl.cells.iter().map(|&(c, rr, len)| (c, -rr, len)).collect();
        mirrored.sort_by_key(|&(c, rr, _)| (rr, c));
        assert_eq!(mirrored.len(), fr.cells.len());
        for (a, b) in mirrored.iter().zip(&fr.cells) {
            assert_eq!((a.0, a.1), (b.0, b.1));
            assert!((a.2 - b.2).abs() < 1e-12);
        }
    }
}

#[test]
fn north_is_toward_row_zero_and_left_is_counter_clockwise() {
    let set = PrimitiveSet::paper();
    let lat = Lattice::build(&CostMap::open(9, 9).unwrap(), &set);
    // facing east, L(1,1) ends one column right and one row up, facing north
    let f = lat.footprint(0, 1);
    assert_eq!(f.end, (1, -1));
    assert_eq!(f.end_heading, 1);
    // facing north, straight moves to row − 1
    assert_eq!(lat.footprint(1, 0).end, (0, -1));
}

#[test]
fn edges_avoid_obstacles_and_the_border() {
    let set = PrimitiveSet::paper();
    let text = "type octile\nheight 5\nwidth 5\nmap\n.....\n.....\n..@..\n.....\n.....\n";
    let dir = std::env::temp_dir().join(format!("lfc-lat-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let p = dir.join("o.map");
    std::fs::write(&p, text).unwrap();
    let map = CostMap::load(p.to_str().unwrap(), 1).unwrap();
    let lat = Lattice::build(&map, &set);
    assert_eq!(lat.num_vertices(), 100);
    for v in 0..lat.num_vertices() as u32 {
        for (_, t, l) in lat.out_edges(v) {
            for (j, _) in lat.edge_cells(v, l) {
                assert!(!map.is_obstacle(j), "edge {v}->{t} crosses the obstacle");
            }
            assert!((t as usize) < lat.num_vertices());
        }
    }
    // the obstacle cell's vertices have no edges
    let blocked = (2 * 5 + 2) * 4;
    assert_eq!(lat.out_degree(blocked), 0);
    // on an open map an interior vertex has all seven primitives
    let open = Lattice::build(&CostMap::open(9, 9).unwrap(), &set);
    assert_eq!(open.out_degree(((4 * 9 + 4) * 4) as u32), 7);
    // at the east border, heading east, nothing leaves the map
    assert_eq!(open.out_degree(((4 * 9 + 8) * 4) as u32), 0);
}

#[test]
fn default_map_has_the_papers_size() {
    let lat = Lattice::build(&CostMap::campus(), &PrimitiveSet::paper());
    assert_eq!(lat.num_vertices(), 11_008);
    assert!(lat.num_edges() > 20_000);
}
