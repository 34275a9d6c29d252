//! Primitive sets from Nav2 and SBPL files: the shipped files load with the headings, classes
//! and turns they describe; A* equals Dijkstra on each; damaged files give errors naming the
//! file, the line or primitive and what was expected.

mod common;

use std::path::{Path, PathBuf};

use planner::{draw_tasks, CostMap, Lattice, Planner, PrimitiveSet, Turn};
use planner::{load_primitive_file as load, PrimitiveChoice};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

const FILES: [&str; 4] = [
    "nav2_diff_r0.5_res0.05.json",
    "nav2_ackermann_r0.5_res0.05.json",
    "sbpl_pr2_10cm.mprim",
    "sbpl_non_uniform_res01_rad3_err005.mprim",
];

fn tmp(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("lfc-prim-tests-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir.join(name)
}

fn set_of(name: &str) -> Option<PrimitiveSet> {
    let p = common::shared_primitives(name)?;
    Some(load(&p, 1.0).unwrap_or_else(|e| panic!("{e}")))
}

fn turns(set: &PrimitiveSet) -> Vec<Turn> {
    set.iter().map(|c| c.turn()).collect()
}

#[test]
fn nav2_files_give_sixteen_headings_and_a_handful_of_classes() {
    let Some(diff) = set_of("nav2_diff_r0.5_res0.05.json") else {
        return;
    };
    assert_eq!(diff.headings(), 16);
    assert!(
        (diff.angles()[1] - 0.5f64.atan()).abs() < 1e-12,
        "non-uniform"
    );
    let motions: usize = (0..16).map(|h| diff.motions(h).len()).sum();
    assert_eq!(motions, 104);
    let names: Vec<&str> = diff.iter().map(|c| c.name.as_str()).collect();
    assert_eq!(
        names,
        [
            "straight",
            "left 1",
            "left 2",
            "left 3",
            "right 1",
            "right 2",
            "right 3",
            "in place left 1",
            "in place right 1"
        ]
    );
    let in_place: usize = (0..16)
        .flat_map(|h| diff.motions(h))
        .filter(|m| diff.get(m.class).turn() == Turn::InPlace)
        .count();
    assert_eq!(in_place, 32);
    // a turn in place has no length and takes |Δθ| / ω
    let spin = diff
        .motions(0)
        .iter()
        .find(|m| m.end == (0, 0) && m.end_heading == 1)
        .expect("in-place turn 0 → 1");
    assert!((spin.time - 0.5f64.atan()).abs() < 1e-12);
    assert_eq!(spin.length(), 0.0);
    let half = load(
        &common::shared_primitives("nav2_diff_r0.5_res0.05.json").unwrap(),
        2.0,
    )
    .unwrap();
    let spin2 = half
        .motions(0)
        .iter()
        .find(|m| m.end == (0, 0) && m.end_heading == 1);
    assert!((spin2.unwrap().time - 0.5 * 0.5f64.atan()).abs() < 1e-12);
    // the heading-0 straight motion: 0.15 m = 3 cells east; heading 4 (north) goes toward row 0
    assert!(diff
        .motions(0)
        .iter()
        .any(|m| m.end == (3, 0) && m.end_heading == 0));
    assert!(diff
        .motions(4)
        .iter()
        .any(|m| m.end == (0, -3) && m.end_heading == 4));
    let Some(ack) = set_of("nav2_ackermann_r0.5_res0.05.json") else {
        return;
    };
    assert_eq!(ack.len(), 7);
    assert!(!turns(&ack).contains(&Turn::InPlace));
}

#[test]
fn sbpl_files_give_one_class_per_prim_id() {
    let Some(pr2) = set_of("sbpl_pr2_10cm.mprim") else {
        return;
    };
    assert_eq!((pr2.headings(), pr2.len()), (16, 16));
    let t = turns(&pr2);
    assert_eq!(t[7], Turn::Reverse, "{:?}", pr2.get(7));
    assert_eq!(t[12], Turn::InPlace);
    assert_eq!(t[8], Turn::Left);
    assert_eq!(t[9], Turn::Right);
    assert_eq!(pr2.get(7).name, "7:reverse");
    // additionalactioncostmult multiplies the time: 5 × 5 cells backwards
    let back = &pr2.motions(0)[7];
    assert_eq!(back.end, (-5, 0));
    assert!((back.time - 25.0).abs() < 1e-9, "{}", back.time);
    let Some(nu) = set_of("sbpl_non_uniform_res01_rad3_err005.mprim") else {
        return;
    };
    assert_eq!((nu.headings(), nu.len()), (16, 10));
    assert!((nu.angles()[1] - 0.46364761).abs() < 1e-9);
}

/// A* finds paths exactly as cheap as Dijkstra's on 200 random pairs under random weights
/// (some cell weights 0), for every shipped file: the heuristic stays admissible with the
/// file's speeds and turns in place.
#[test]
fn a_star_equals_dijkstra_for_every_shipped_file() {
    for name in FILES {
        let Some(set) = set_of(name) else {
            return;
        };
        let map = CostMap::campus();
        let lat = Lattice::build(&map, &set);
        let (n, m) = (lat.cells(), lat.primitives().len());
        let mut planner = Planner::new(lat);
        let mut rng = ChaCha8Rng::seed_from_u64(16);
        let tasks = draw_tasks(&mut planner, &mut rng, 200, &[]).expect("tasks");
        for (i, t) in tasks.iter().enumerate() {
            let w: Vec<f64> = (0..n)
                .map(|_| {
                    if rng.random_bool(0.2) {
                        0.0
                    } else {
                        rng.random_range(0.0..3.0)
                    }
                })
                .collect();
            let u: Vec<f64> = (0..m).map(|_| rng.random_range(1.0..4.0)).collect();
            let a = planner.plan(&w, &u, t.start, t.goal).expect("A*");
            let d = planner.dijkstra(&w, &u, t.start, t.goal).expect("Dijkstra");
            assert!(
                (a.cost - d.cost).abs() <= 1e-9 * d.cost.max(1.0),
                "{name} task {i}: A* {} vs Dijkstra {}",
                a.cost,
                d.cost
            );
            let f = planner
                .lattice()
                .path_features(&a.vertices)
                .expect("a path");
            let c: f64 = f.env.iter().map(|&(j, x)| w[j as usize] * x).sum::<f64>()
                + f.motion.iter().zip(&u).map(|(x, u)| x * u).sum::<f64>();
            assert!(
                (c - a.cost).abs() <= 1e-9 * a.cost.max(1.0),
                "{name} features"
            );
        }
    }
}

fn err_of(name: &str, text: &str) -> String {
    let p = tmp(name);
    std::fs::write(&p, text).unwrap();
    match load(&p, 1.0) {
        Ok(_) => panic!("{name} loaded"),
        Err(e) => e.to_string(),
    }
}

fn shipped_text(name: &str) -> Option<String> {
    Some(std::fs::read_to_string(common::shared_primitives(name)?).unwrap())
}

#[test]
fn damaged_nav2_files_are_named_with_what_was_expected() {
    let Some(good) = shipped_text("nav2_ackermann_r0.5_res0.05.json") else {
        return;
    };
    let v: serde_json::Value = serde_json::from_str(&good).unwrap();
    let edit = |f: &dyn Fn(&mut serde_json::Value)| {
        let mut v = v.clone();
        f(&mut v);
        v.to_string()
    };
    let cases: Vec<(String, &str)> = vec![
        (good[..good.len() / 2].to_string(), ".json:"),
        (
            edit(&|v| v["lattice_metadata"]["motion_model"] = "tank".into()),
            "motion_model \"tank\": expected one of",
        ),
        (
            edit(&|v| v["lattice_metadata"]["num_of_headings"] = 15.into()),
            "num_of_headings 15 with 16 heading_angles",
        ),
        (
            edit(&|v| v["primitives"].as_array_mut().unwrap().swap(0, 10)),
            "expected the primitives sorted by start heading",
        ),
        (
            edit(&|v| {
                let poses = v["primitives"][3]["poses"].as_array_mut().unwrap();
                let last = poses.last_mut().unwrap();
                last[0] = (last[0].as_f64().unwrap() + 0.01).into();
            }),
            "primitive trajectory_id 3 (primitives[3]): ends at",
        ),
        (
            edit(&|v| v["primitives"][2]["end_angle_index"] = 1.into()),
            "trajectory_id 2 (primitives[2]): ends at yaw",
        ),
        (
            edit(&|v| v["primitives"][0]["end_angle_index"] = 16.into()),
            "expected 0 to 15",
        ),
        (
            edit(&|v| v["lattice_metadata"]["number_of_trajectories"] = 71.into()),
            "number_of_trajectories 71",
        ),
    ];
    for (text, needle) in cases {
        let e = err_of("bad.json", &text);
        assert!(e.contains("bad.json"), "{e}");
        assert!(e.contains(needle), "{needle}: {e}");
    }
}

#[test]
fn damaged_sbpl_files_are_named_with_line_and_expectation() {
    let Some(good) = shipped_text("sbpl_non_uniform_res01_rad3_err005.mprim") else {
        return;
    };
    let lines: Vec<&str> = good.lines().collect();
    let cut = lines[..100].join("\n");
    let e = err_of("cut.mprim", &cut);
    assert!(e.contains("cut.mprim:101: the file ends here"), "{e}");
    assert!(e.contains("truncated"), "{e}");
    let e = err_of(
        "angles.mprim",
        &good.replacen("numberofangles: 16", "numberofangles: 15", 1),
    );
    assert!(e.contains("angles.mprim:19"), "{e}");
    assert!(e.contains("numberofangles is 15"), "{e}");
    let e = err_of(
        "end.mprim",
        &good.replacen("endpose_c: 17 0 0", "endpose_c: 16 0 0", 1),
    );
    assert!(e.contains("primID 1 at startangle_c 0"), "{e}");
    assert!(
        e.contains("lies in cell (17, 0) at heading 0") && e.contains("not endpose_c (16, 0, 0)"),
        "{e}"
    );
    let e = err_of(
        "count.mprim",
        &good.replacen(
            "totalnumberofprimitives: 160",
            "totalnumberofprimitives: 159",
            1,
        ),
    );
    assert!(e.contains("expected the end of the file"), "{e}");
    let e = err_of(
        "theta.mprim",
        &good.replacen("endpose_c: 17 4 1", "endpose_c: 17 4 2", 1),
    );
    assert!(
        e.contains("not endpose_c (17, 4, 2): SBPL refuses it too"),
        "{e}"
    );
    let e = err_of("word.mprim", &good.replacen("primID: 3", "primid: 3", 1));
    assert!(e.contains("expected `primID:`"), "{e}");
}

#[test]
fn primitive_choice_reads_paper_and_file_names() {
    assert_eq!(
        PrimitiveChoice::parse("paper").unwrap(),
        PrimitiveChoice::Paper
    );
    let f = PrimitiveChoice::parse("x/nav2.json").unwrap();
    assert_eq!(f, PrimitiveChoice::File(Path::new("x/nav2.json").into()));
    assert_eq!(f.to_string(), "x/nav2.json");
    let e = PrimitiveChoice::parse("set.txt").unwrap_err().to_string();
    assert!(e.contains("expected `paper`"), "{e}");
    let e = load(Path::new("/nonexistent/p.mprim"), 1.0)
        .unwrap_err()
        .to_string();
    assert!(e.starts_with("/nonexistent/p.mprim: cannot read"), "{e}");
    assert_eq!(
        PrimitiveChoice::Paper.load(1.0).unwrap(),
        PrimitiveSet::paper()
    );
}

/// A 16-heading file of one straight and one turning primitive per heading, the turn's last
/// intermediate pose `end` (x, y, yaw) for `endpose_c: 2 1 1`.
fn one_turn_file(end: (f64, f64, f64)) -> String {
    let mut text =
        String::from("resolution_m: 0.100000\nnumberofangles: 16\ntotalnumberofprimitives: 32\n");
    for h in 0..16 {
        let a = std::f64::consts::TAU * h as f64 / 16.0;
        // a turn in place to the next heading
        text += &format!(
            "primID: 0\nstartangle_c: {h}\nendpose_c: 0 0 {}\nadditionalactioncostmult: 1\nintermediateposes: 2\n0.0000 0.0000 {a:.4}\n0.0000 0.0000 {:.4}\n",
            h + 1,
            a + std::f64::consts::TAU / 16.0
        );
        // at heading 0 the turn under test; elsewhere a turn in place to the heading before
        let (ex, ey, eyaw) = if h == 0 {
            end
        } else {
            (0.0, 0.0, a - std::f64::consts::TAU / 16.0)
        };
        let ep = if h == 0 {
            "2 1 1".to_string()
        } else {
            format!("0 0 {}", h - 1)
        };
        text += &format!(
            "primID: 1\nstartangle_c: {h}\nendpose_c: {ep}\nadditionalactioncostmult: 1\nintermediateposes: 3\n0.0000 0.0000 {a:.4}\n{:.4} {:.4} {a:.4}\n{ex:.4} {ey:.4} {eyaw:.4}\n",
            ex / 2.0,
            ey / 2.0
        );
    }
    text
}

/// SBPL loads a primitive whose last intermediate pose lies in the end cell with its yaw
/// nearest the end heading (its sample files have yaws up to a third of a heading step off),
/// and refuses one whose pose is in another cell or whose yaw is nearer another heading.
#[test]
fn sbpl_files_are_read_by_sbpls_own_rule_for_the_end_pose() {
    let step = std::f64::consts::TAU / 16.0;
    // 0.2 m east, 0.1 m north: cell (2, 1); yaw 0.6654 rad is nearest heading 2 (0.785), not 1
    let accepted = |end| {
        let path = tmp("sbpl_rule.mprim");
        std::fs::write(&path, one_turn_file(end)).expect("write");
        load(&path, 1.0)
    };
    // yaw a third of a step off heading 1, the position 0.3 cells off the cell centre
    let set = accepted((0.23, 0.07, step * (1.0 + 1.0 / 3.0)))
        .unwrap_or_else(|e| panic!("SBPL loads it: {e}"));
    assert_eq!(set.headings(), 16);
    let e = accepted((0.23, 0.07, step * 1.6)).expect_err("yaw nearer heading 2");
    assert!(
        e.to_string()
            .contains("at heading 2 (the nearest to its yaw), not endpose_c (2, 1, 1)"),
        "{e}"
    );
    let e = accepted((0.26, 0.1, step)).expect_err("in cell (3, 1)");
    assert!(e.to_string().contains("lies in cell (3, 1)"), "{e}");
}
