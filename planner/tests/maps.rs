//! Map loaders: every real map loads; malformed files give errors naming the file and the fault.

mod common;

use std::path::{Path, PathBuf};

use planner::{load_grid, CostMap};

fn tmp(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("lfc-map-tests-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir.join(name)
}

fn write(name: &str, bytes: &[u8]) -> PathBuf {
    let p = tmp(name);
    std::fs::write(&p, bytes).unwrap();
    p
}

fn load_err(p: &Path) -> String {
    match CostMap::load(p.to_str().unwrap(), 1) {
        Ok(m) => panic!("{} loaded as {}×{}", p.display(), m.width(), m.height()),
        Err(e) => e.to_string(),
    }
}

#[test]
fn campus_is_well_formed() {
    let m = CostMap::campus();
    assert_eq!((m.width(), m.height()), (64, 43));
    assert_eq!(m.cells(), 2752);
    let free = m.free_cells();
    assert!(free > 1200 && free < 2200, "free cells {free}");
}

#[test]
fn every_shared_map_loads() {
    let cases = [
        ("random-64-64-20.map", 1, (64, 64)),
        ("Berlin_1_256.map", 1, (256, 256)),
        ("Paris_1_256.map", 1, (256, 256)),
        ("depot.yaml", 10, (61, 31)),
        ("depot_keepout.yaml", 10, (61, 31)),
        ("depot_speed.yaml", 10, (61, 31)),
        ("tb3_sandbox.yaml", 8, (48, 48)),
    ];
    for (name, factor, size) in cases {
        let Some(p) = common::shared_map(name) else {
            return;
        };
        let m = CostMap::load(p.to_str().unwrap(), factor).unwrap_or_else(|e| panic!("{e}"));
        assert_eq!((m.width(), m.height()), size, "{name}");
        if !name.contains("speed") {
            // the speed mask (mode scale, thresholds 0 and 1) classifies no pixel as free
            assert!(m.free_cells() > 0, "{name} has no free cell");
        }
    }
}

#[test]
fn depot_downsampled_is_mostly_navigable() {
    let Some(p) = common::shared_map("depot.yaml") else {
        return;
    };
    let m = CostMap::load(p.to_str().unwrap(), 10).unwrap();
    // map_server semantics: grey 205 is p = 0.196 < free_thresh 0.25, so free; the thin black
    // walls cover less than half of most 10 × 10 blocks
    let share = m.free_cells() as f64 / m.cells() as f64;
    assert!(share > 0.9, "free share {share}");
    let fine = CostMap::load(p.to_str().unwrap(), 1).unwrap();
    assert!(
        fine.cells() - fine.free_cells() == 5947,
        "the depot image has 5947 black pixels"
    );
}

#[test]
fn downsampling_counts_more_than_half_blocked() {
    // 4×2 pixels, factor 2: left block 2 of 4 blocked (not more than half: free),
    // right block 3 of 4 blocked (obstacle).
    let text = "type octile\nheight 2\nwidth 4\nmap\n@.@@\n.@@.\n";
    let p = write("half.map", text.as_bytes());
    let g = load_grid(&p.as_path().into()).unwrap();
    let m = g.downsample(2).unwrap();
    assert_eq!((m.width(), m.height()), (2, 1));
    assert!(!m.is_obstacle(0));
    assert!(m.is_obstacle(1));
    assert!(g
        .downsample(0)
        .unwrap_err()
        .to_string()
        .contains("--downsample"));
}

#[test]
fn movingai_without_type_line_loads() {
    let p = write("notype.map", b"height 2\nwidth 3\nmap\n.@.\nGTS\n");
    let m = CostMap::load(p.to_str().unwrap(), 1).unwrap();
    assert_eq!(m.obstacles(), &[false, true, false, false, true, false]);
}

#[test]
fn malformed_movingai_files_name_file_and_fault() {
    let cases: [(&str, &[u8], &str); 6] = [
        ("empty.map", b"", "no `map` line"),
        (
            "trunc.map",
            b"type octile\nheight 3\nwidth 3\nmap\n...\n...\n",
            "truncated",
        ),
        (
            "wide.map",
            b"type octile\nheight 2\nwidth 3\nmap\n...\n....\n",
            "expected width 3",
        ),
        (
            "char.map",
            b"type octile\nheight 1\nwidth 3\nmap\n.x.\n",
            "unknown terrain",
        ),
        (
            "dim.map",
            b"type octile\nheight -2\nwidth 3\nmap\n",
            "height -2",
        ),
        (
            "extra.map",
            b"height 1\nwidth 2\nmap\n..\n..\n",
            "more rows",
        ),
    ];
    for (name, bytes, needle) in cases {
        let p = write(name, bytes);
        let e = load_err(&p);
        assert!(e.contains(name), "{e}");
        assert!(e.contains(needle), "{name}: {e}");
    }
}

fn yaml(name: &str, image: &str, extra: &str) -> PathBuf {
    let text = format!(
        "image: {image}\nresolution: 0.05\norigin: [0.0, 0.0, 0]\nnegate: 0\noccupied_thresh: 0.65\nfree_thresh: 0.196\n{extra}"
    );
    write(name, text.as_bytes())
}

#[test]
fn pgm_ascii_binary_comments_negate_and_modes() {
    // 3×1: black (occupied), white (free), mid grey (unknown in trinary).
    write(
        "a.pgm",
        b"P2\n# a comment\n3 1\n# another\n255\n0 255 128\n",
    );
    let p = yaml("a.yaml", "a.pgm", "");
    let m = CostMap::load(p.to_str().unwrap(), 1).unwrap();
    assert_eq!(m.obstacles(), &[true, false, true]);
    write("b.pgm", b"P5\n#c\n3 1\n255\n\x00\xff\x80");
    let p = yaml("b.yaml", "b.pgm", "mode: trinary\n");
    assert_eq!(
        CostMap::load(p.to_str().unwrap(), 1).unwrap().obstacles(),
        &[true, false, true]
    );
    let p = yaml("n.yaml", "b.pgm", "")
        .to_str()
        .unwrap()
        .replace("n.yaml", "n2.yaml");
    let text = std::fs::read_to_string(tmp("n.yaml"))
        .unwrap()
        .replace("negate: 0", "negate: 1");
    std::fs::write(&p, text).unwrap();
    assert_eq!(
        CostMap::load(&p, 1).unwrap().obstacles(),
        &[false, true, true]
    );
    // raw: value is occupancy in percent; 0 free, 100 occupied, 255 unknown
    write("r.pgm", b"P5\n3 1\n255\n\x00\x64\xff");
    let p = yaml("r.yaml", "r.pgm", "mode: raw\n");
    assert_eq!(
        CostMap::load(p.to_str().unwrap(), 1).unwrap().obstacles(),
        &[false, true, true]
    );
    let p = yaml("s.yaml", "b.pgm", "mode: scale\n");
    assert_eq!(
        CostMap::load(p.to_str().unwrap(), 1).unwrap().obstacles(),
        &[true, false, true]
    );
}

#[test]
fn malformed_ros_files_name_file_and_fault() {
    write("ok.pgm", b"P5\n2 1\n255\n\x00\xff");
    let cases: Vec<(PathBuf, &str, &str)> = vec![
        (
            write("magic.pgm", b"P6\n2 1\n255\n\x00\xff"),
            "magic.pgm",
            "bad PGM magic",
        ),
        (
            write("short.pgm", b"P5\n4 4\n255\n\x00\xff"),
            "short.pgm",
            "truncated PGM",
        ),
        (write("hdr.pgm", b"P5\n4\n"), "hdr.pgm", "PGM header"),
        (
            write("big.pgm", b"P2\n2 1\n15\n3 16\n"),
            "big.pgm",
            "above the header's maximum",
        ),
    ];
    for (img, name, needle) in cases {
        let y = yaml(
            &format!("{name}.yaml"),
            img.file_name().unwrap().to_str().unwrap(),
            "",
        );
        let e = load_err(&y);
        assert!(e.contains(name), "{e}");
        assert!(e.contains(needle), "{name}: {e}");
    }
    let missing = yaml("missing.yaml", "nowhere.pgm", "");
    let e = load_err(&missing);
    assert!(
        e.contains("nowhere.pgm") && e.contains("cannot read"),
        "{e}"
    );
    let nores = write(
        "nores.yaml",
        b"image: ok.pgm\norigin: [0.0, 0.0, 0]\nnegate: 0\noccupied_thresh: 0.65\nfree_thresh: 0.196\n",
    );
    let e = load_err(&nores);
    assert!(e.contains("nores.yaml") && e.contains("resolution"), "{e}");
    let mode = yaml("mode.yaml", "ok.pgm", "mode: fancy\n");
    assert!(load_err(&mode).contains("mode `fancy`"));
    let empty = write("empty.yaml", b"");
    assert!(load_err(&empty).contains("empty.yaml"));
    let e = CostMap::load("thing.txt", 1).unwrap_err().to_string();
    assert!(e.contains("thing.txt") && e.contains("campus"), "{e}");
}
