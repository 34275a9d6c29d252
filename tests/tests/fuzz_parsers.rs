//! Property tests (fuzzing) of every parser that reads input from outside: Moving AI maps, PGM
//! images, ROS map_server YAML, the resume file, and incoming protocol messages. Each must return
//! a value or an error for any input, never panic. Run more cases with
//! `PROPTEST_CASES=100000 cargo test --release -p lfc-tests --test fuzz_parsers`.

use std::path::Path;

use lfc_shared::messages;
use lfc_shared::{PayloadReader, Section, MAX_SECTIONS};
use proptest::prelude::*;

fn key() -> orchestrator::TrialKey {
    orchestrator::TrialKey {
        experiment: "fuzz".into(),
        arm: "a".into(),
        trial: 0,
    }
}

/// The bytes of a real saved state: a fresh trial on campus with its first record.
fn real_state_bytes() -> &'static [u8] {
    static BYTES: std::sync::OnceLock<Vec<u8>> = std::sync::OnceLock::new();
    BYTES.get_or_init(|| {
        let config = orchestrator::TrialConfig {
            train: 2,
            test: 2,
            ..Default::default()
        };
        let world = orchestrator::World::load(&config).unwrap();
        let mut state = orchestrator::start_state(&world, &config, &key(), None, false).unwrap();
        orchestrator::run_in_process(&world, &mut state, &key(), None).unwrap();
        let d = dir().join(format!("real{}", rand_name()));
        let out = orchestrator::OutDir::create(&d).unwrap();
        out.save_state(&key(), &state).unwrap();
        std::fs::read(out.state_path(&key())).unwrap()
    })
}

fn config() -> ProptestConfig {
    // 2,000 cases per target by default (PROPTEST_CASES overrides)
    let cases = std::env::var("PROPTEST_CASES")
        .ok()
        .and_then(|c| c.parse().ok())
        .unwrap_or(2000);
    ProptestConfig {
        cases,
        ..ProptestConfig::default()
    }
}

/// Map text: a mostly well-formed header and rows with random damage.
fn map_text() -> impl Strategy<Value = String> {
    (
        0usize..12,
        0usize..12,
        proptest::collection::vec("[.@TGSOW x\\n#-]{0,14}", 0..14),
        any::<bool>(),
    )
        .prop_map(|(h, w, rows, typed)| {
            let mut s = String::new();
            if typed {
                s.push_str("type octile\n");
            }
            s.push_str(&format!("height {h}\nwidth {w}\nmap\n"));
            for r in rows {
                s.push_str(&r);
                s.push('\n');
            }
            s
        })
}

fn dir() -> std::path::PathBuf {
    let d = std::env::temp_dir().join(format!("lfc-fuzz-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// A shipped primitive file's text (`None` without `../shared`), read once.
fn primitive_text(name: &'static str) -> Option<&'static str> {
    static TEXTS: std::sync::OnceLock<std::sync::Mutex<Vec<(&str, &'static str)>>> =
        std::sync::OnceLock::new();
    let texts = TEXTS.get_or_init(Default::default);
    let mut t = texts.lock().unwrap();
    if let Some(&(_, text)) = t.iter().find(|(n, _)| *n == name) {
        return Some(text);
    }
    let p = lfc_tests::needs::shared_primitives(name)?;
    let text: &'static str = Box::leak(std::fs::read_to_string(p).unwrap().into_boxed_str());
    t.push((name, text));
    Some(text)
}

/// A real file damaged: cut at `cut` (a share of its length), `flips` bytes replaced, and a
/// line dropped or doubled.
fn damage(text: &str, cut: f64, flips: &[(usize, u8)], line: usize, double: bool) -> String {
    let mut lines: Vec<&str> = text.lines().collect();
    let i = line % lines.len().max(1);
    if double {
        lines.insert(i, lines[i]);
    } else if !lines.is_empty() {
        lines.remove(i);
    }
    let mut bytes = lines.join("\n").into_bytes();
    for &(at, v) in flips {
        if !bytes.is_empty() {
            let k = at % bytes.len();
            bytes[k] = v;
        }
    }
    bytes.truncate(((bytes.len() as f64) * cut) as usize);
    String::from_utf8_lossy(&bytes).into_owned()
}

/// Damaged primitive files: an error naming the file, or a set, never a panic.
fn check_primitive_parse(
    result: Result<planner::PrimitiveSet, planner::PrimitiveFileError>,
    name: &str,
) -> Result<(), TestCaseError> {
    match result {
        Err(e) => prop_assert!(e.to_string().starts_with(name), "{e}"),
        Ok(set) => {
            // whatever still parses is a set the lattice builds from
            let lat = planner::Lattice::build(&planner::CostMap::open(8, 8).unwrap(), &set);
            prop_assert!(lat.num_vertices() == 64 * set.headings());
        }
    }
    Ok(())
}

proptest! {
    #![proptest_config(ProptestConfig { cases: config().cases / 4, ..config() })]

    #[test]
    fn nav2_files_damaged_give_errors_naming_the_file(
        cut in prop_oneof![Just(1.0), 0.0f64..1.0],
        flips in proptest::collection::vec((any::<usize>(), prop_oneof![Just(b'9'), Just(b','), Just(b'-'), Just(b']'), any::<u8>()]), 0..3),
        line in any::<usize>(),
        double in any::<bool>(),
    ) {
        let Some(text) = primitive_text("nav2_ackermann_r0.5_res0.05.json") else { return Ok(()) };
        let bad = damage(text, cut, &flips, line, double);
        let r = planner::parse_nav2(&bad, Path::new("fuzz.json"), 1.0);
        check_primitive_parse(r, "fuzz.json")?;
    }

    #[test]
    fn sbpl_files_damaged_give_errors_naming_the_file(
        cut in prop_oneof![Just(1.0), 0.0f64..1.0],
        flips in proptest::collection::vec((any::<usize>(), prop_oneof![Just(b'9'), Just(b' '), Just(b'-'), Just(b'\n'), any::<u8>()]), 0..3),
        line in any::<usize>(),
        double in any::<bool>(),
    ) {
        let Some(text) = primitive_text("sbpl_non_uniform_res01_rad3_err005.mprim") else { return Ok(()) };
        let bad = damage(text, cut, &flips, line, double);
        let r = planner::parse_sbpl(&bad, Path::new("fuzz.mprim"), 1.0);
        check_primitive_parse(r, "fuzz.mprim")?;
    }

    #[test]
    fn primitive_parsers_random_text_never_panic(text in "\\PC{0,300}") {
        check_primitive_parse(planner::parse_nav2(&text, Path::new("r.json"), 1.0), "r.json")?;
        check_primitive_parse(planner::parse_sbpl(&text, Path::new("r.mprim"), 1.0), "r.mprim")?;
    }
}

proptest! {
    #![proptest_config(config())]

    #[test]
    fn movingai_never_panics(text in map_text()) {
        let _ = planner::parse_movingai(&text, Path::new("fuzz.map"));
    }

    #[test]
    fn movingai_random_text_never_panics(text in "\\PC{0,200}") {
        let _ = planner::parse_movingai(&text, Path::new("fuzz.map"));
    }

    #[test]
    fn pgm_never_panics(
        magic in prop_oneof![Just(b"P5".to_vec()), Just(b"P2".to_vec()), proptest::collection::vec(any::<u8>(), 0..3)],
        header in "[ #0-9a\\n]{0,30}",
        body in proptest::collection::vec(any::<u8>(), 0..200),
    ) {
        let mut bytes = magic;
        bytes.extend_from_slice(header.as_bytes());
        bytes.extend_from_slice(&body);
        let _ = planner::parse_pgm(&bytes, Path::new("fuzz.pgm"));
    }

    #[test]
    fn ros_yaml_never_panics(
        yaml in "(image: [a-z.]{0,8}\\n|resolution: -?[0-9.]{0,5}\\n|origin: \\[[0-9, .-]{0,12}\\]\\n|negate: [0-9a-z]{0,5}\\n|occupied_thresh: [0-9.-]{0,5}\\n|free_thresh: [0-9.-]{0,5}\\n|mode: [a-z]{0,8}\\n|[a-z:\\[\\] {}-]{0,10}\\n){0,9}",
        pgm in proptest::collection::vec(any::<u8>(), 0..64),
    ) {
        let d = dir();
        let path = d.join(format!("f{}.yaml", rand_name()));
        std::fs::write(&path, yaml).unwrap();
        std::fs::write(d.join("a.pgm"), pgm).unwrap();
        let _ = planner::load_ros_map(&path);
        let _ = std::fs::remove_file(&path);
    }

    #[test]
    fn resume_file_is_refused_naming_it_or_read_exactly(
        random in proptest::collection::vec(any::<u8>(), 0..400),
        flips in proptest::collection::vec((any::<usize>(), any::<u8>()), 0..4),
        damaged_real in any::<bool>(),
    ) {
        // Random bytes, or a real state file with a few bytes changed (which often still
        // decodes: then it must be a state that saves and reads back as itself).
        let bytes = if damaged_real {
            let mut b = real_state_bytes().to_vec();
            for (at, v) in flips {
                let i = at % b.len();
                b[i] = v;
            }
            b
        } else {
            random
        };
        let path = dir().join(format!("state{}.bin", rand_name()));
        std::fs::write(&path, &bytes).unwrap();
        match orchestrator::load_state_file(&path) {
            Err(e) => {
                let text = format!("{e:#}");
                prop_assert!(text.contains(&path.display().to_string()), "{text}");
            }
            Ok(state) => {
                // Saved again and read back, it saves to the same bytes (compared as bytes,
                // so a damaged weight that became NaN still compares).
                let again = dir().join(format!("again{}", rand_name()));
                let out = orchestrator::OutDir::create(&again).unwrap();
                out.save_state(&key(), &state).unwrap();
                let first = std::fs::read(out.state_path(&key())).unwrap();
                let read = orchestrator::load_state_file(&out.state_path(&key())).unwrap();
                out.save_state(&key(), &read).unwrap();
                let second = std::fs::read(out.state_path(&key())).unwrap();
                prop_assert_eq!(first, second);
                drop(out);
                let _ = std::fs::remove_dir_all(&again);
            }
        }
        let _ = std::fs::remove_file(&path);
    }

    #[test]
    fn incoming_messages_never_panic(
        words in proptest::collection::vec(any::<u64>(), 0..64),
        raw in proptest::collection::vec((0u32..80, 0u32..200), MAX_SECTIONS),
    ) {
        let mut sections = [Section { offset: 0, len: 0 }; MAX_SECTIONS];
        for (s, (o, l)) in sections.iter_mut().zip(raw) {
            *s = Section { offset: o, len: l };
        }
        if let Ok(reader) = PayloadReader::new(&words, &sections) {
            let _ = messages::plan::read_response(&reader, 7);
            let _ = messages::reset::read_request(&reader, 7);
            let _ = messages::score::read_request(&reader);
            let _ = messages::score::read_response(&reader, 3);
            let _ = messages::correct::read_request(&reader, None, None);
            let _ = messages::correct::read_request(&reader, Some(7), Some(7));
            let _ = messages::correct::read_response(words.first().map_or(1, |&w| w as u32 % 3), &reader);
            let _ = messages::features::read_features(&reader, 0, 1, 2, 7);
            for slot in 0..MAX_SECTIONS {
                let _ = reader.u32(slot);
                let _ = reader.f64(slot);
            }
        }
    }
}

fn rand_name() -> u64 {
    use std::sync::atomic::{AtomicU64, Ordering};
    static N: AtomicU64 = AtomicU64::new(0);
    N.fetch_add(1, Ordering::Relaxed)
}
