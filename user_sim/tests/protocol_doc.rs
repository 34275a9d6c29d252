//! `docs/USER_PROTOCOL.md` against the code: every table marked `<!-- check: NAME -->` is parsed
//! and compared with the Rust types, layouts and constants it documents, so the document cannot
//! drift from the wire format.

use std::collections::{BTreeMap, BTreeSet};
use std::mem::{align_of, offset_of, size_of, size_of_val};

use lfc_shared::messages::{correct, features, plan, plan_batch, reset, sample, score, update};
use lfc_shared::RunId;
use lfc_shared::{
    ErrorCode, RequestHeader, RequestKind, ResponseHeader, Section, SectionType, MAX_SECTIONS,
    MESSAGE_CAPACITY, PROTOCOL_VERSION,
};
use lfc_shared::{EVENT_DATA, EVENT_DEAD, EVENT_DROPPED, EVENT_ID_MAX};

const DOC: &str = include_str!("../../docs/USER_PROTOCOL.md");

/// The rows of the table after `<!-- check: name -->` (header and separator rows skipped), each
/// a list of trimmed cells with backticks removed.
fn table(name: &str) -> Vec<Vec<String>> {
    let marker = format!("<!-- check: {name} -->");
    let mut lines = DOC.lines().skip_while(|l| l.trim() != marker).skip(1);
    let mut rows = Vec::new();
    let mut started = false;
    for line in lines.by_ref() {
        let t = line.trim();
        if !t.starts_with('|') {
            if started {
                break;
            }
            if t.is_empty() {
                continue;
            }
            panic!("table `{name}`: expected a table after its marker, found {t:?}");
        }
        started = true;
        let cells: Vec<String> = t
            .trim_matches('|')
            .split('|')
            .map(|c| c.trim().replace('`', ""))
            .collect();
        rows.push(cells);
    }
    assert!(
        rows.len() > 2,
        "table `{name}` not found or empty in docs/USER_PROTOCOL.md"
    );
    // Header and separator.
    assert!(
        rows[1].iter().all(|c| c.chars().all(|ch| ch == '-')),
        "table `{name}`: second row is not a separator"
    );
    rows.drain(..2);
    rows
}

fn num(cell: &str, what: &str) -> usize {
    cell.parse()
        .unwrap_or_else(|_| panic!("{what}: {cell:?} is not a number"))
}

#[test]
fn type_sizes_alignments_and_names() {
    use iceoryx2::prelude::ZeroCopySend;
    // SAFETY: type_name only returns a static string; the unsafety is about the promise that
    // equally named types have equal layouts, which is what this test checks.
    let expected: BTreeMap<&str, (&str, usize, usize)> = unsafe {
        BTreeMap::from([
            (
                "RequestHeader",
                (
                    RequestHeader::type_name(),
                    size_of::<RequestHeader>(),
                    align_of::<RequestHeader>(),
                ),
            ),
            (
                "ResponseHeader",
                (
                    ResponseHeader::type_name(),
                    size_of::<ResponseHeader>(),
                    align_of::<ResponseHeader>(),
                ),
            ),
            (
                "Section",
                (
                    Section::type_name(),
                    size_of::<Section>(),
                    align_of::<Section>(),
                ),
            ),
            (
                "payload element",
                (
                    <u64 as ZeroCopySend>::type_name(),
                    size_of::<u64>(),
                    align_of::<u64>(),
                ),
            ),
        ])
    };
    let rows = table("types");
    let mut seen = BTreeSet::new();
    for r in &rows {
        let name = r[0].as_str();
        let Some(&(type_name, size, align)) = expected.get(name) else {
            panic!("types table: unknown type {name:?}");
        };
        assert_eq!(r[1], type_name, "iceoryx2 type name of {name}");
        assert_eq!(num(&r[2], name), size, "size of {name}");
        assert_eq!(num(&r[3], name), align, "alignment of {name}");
        seen.insert(name);
    }
    assert_eq!(
        seen,
        expected.keys().copied().collect(),
        "types table: every type documented once"
    );
    // The header sizes docs/USER_PROTOCOL.md names.
    assert_eq!(size_of::<RequestHeader>(), 112);
    assert_eq!(size_of::<ResponseHeader>(), 376);
}

/// `(type text, offset, size)` of every header field.
fn fields() -> BTreeMap<&'static str, (&'static str, usize, usize)> {
    let rq = RequestHeader::default();
    let rs = ResponseHeader::default();
    let s = Section::default();
    BTreeMap::from([
        (
            "Section.offset",
            ("u32", offset_of!(Section, offset), size_of_val(&s.offset)),
        ),
        (
            "Section.len",
            ("u32", offset_of!(Section, len), size_of_val(&s.len)),
        ),
        (
            "RequestHeader.version",
            (
                "u32",
                offset_of!(RequestHeader, version),
                size_of_val(&rq.version),
            ),
        ),
        (
            "RequestHeader.kind",
            (
                "u32",
                offset_of!(RequestHeader, kind),
                size_of_val(&rq.kind),
            ),
        ),
        (
            "RequestHeader.sequence",
            (
                "u64",
                offset_of!(RequestHeader, sequence),
                size_of_val(&rq.sequence),
            ),
        ),
        (
            "RequestHeader.scalars",
            (
                "[f64; 4]",
                offset_of!(RequestHeader, scalars),
                size_of_val(&rq.scalars),
            ),
        ),
        (
            "RequestHeader.sections",
            (
                "[Section; 8]",
                offset_of!(RequestHeader, sections),
                size_of_val(&rq.sections),
            ),
        ),
        (
            "ResponseHeader.version",
            (
                "u32",
                offset_of!(ResponseHeader, version),
                size_of_val(&rs.version),
            ),
        ),
        (
            "ResponseHeader.kind",
            (
                "u32",
                offset_of!(ResponseHeader, kind),
                size_of_val(&rs.kind),
            ),
        ),
        (
            "ResponseHeader.sequence",
            (
                "u64",
                offset_of!(ResponseHeader, sequence),
                size_of_val(&rs.sequence),
            ),
        ),
        (
            "ResponseHeader.status",
            (
                "u32",
                offset_of!(ResponseHeader, status),
                size_of_val(&rs.status),
            ),
        ),
        (
            "ResponseHeader.flags",
            (
                "u32",
                offset_of!(ResponseHeader, flags),
                size_of_val(&rs.flags),
            ),
        ),
        (
            "ResponseHeader.scalars",
            (
                "[f64; 4]",
                offset_of!(ResponseHeader, scalars),
                size_of_val(&rs.scalars),
            ),
        ),
        (
            "ResponseHeader.sections",
            (
                "[Section; 8]",
                offset_of!(ResponseHeader, sections),
                size_of_val(&rs.sections),
            ),
        ),
        (
            "ResponseHeader.message_len",
            (
                "u32",
                offset_of!(ResponseHeader, message_len),
                size_of_val(&rs.message_len),
            ),
        ),
        (
            "ResponseHeader.message",
            (
                "[u8; 252]",
                offset_of!(ResponseHeader, message),
                size_of_val(&rs.message),
            ),
        ),
    ])
}

#[test]
fn header_fields_offsets_and_sizes() {
    let expected = fields();
    let rows = table("fields");
    let mut documented: BTreeMap<String, (usize, usize)> = BTreeMap::new();
    for r in &rows {
        assert_eq!(r.len(), 4, "fields table row {r:?}: expected 4 columns");
        let name = r[0].as_str();
        let Some(&(ty, offset, size)) = expected.get(name) else {
            panic!("fields table: {name:?} is not a field of the wire types");
        };
        assert_eq!(r[1], ty, "type of {name}");
        assert_eq!(num(&r[2], name), offset, "offset of {name}");
        assert_eq!(num(&r[3], name), size, "size of {name}");
        assert!(
            documented
                .insert(name.to_string(), (offset, size))
                .is_none(),
            "{name} documented twice"
        );
    }
    let missing: Vec<_> = expected
        .keys()
        .filter(|k| !documented.contains_key(**k))
        .collect();
    assert!(missing.is_empty(), "fields not documented: {missing:?}");
    // The documented fields tile each type without gaps (no hidden padding).
    for (ty, size) in [
        ("Section", size_of::<Section>()),
        ("RequestHeader", size_of::<RequestHeader>()),
        ("ResponseHeader", size_of::<ResponseHeader>()),
    ] {
        let mut spans: Vec<(usize, usize)> = documented
            .iter()
            .filter(|(k, _)| k.split('.').next() == Some(ty))
            .map(|(_, &v)| v)
            .collect();
        spans.sort();
        let mut at = 0;
        for (offset, len) in spans {
            assert_eq!(offset, at, "{ty}: gap or overlap at byte {at}");
            at += len;
        }
        assert_eq!(
            at, size,
            "{ty}: fields end at {at}, the type has {size} bytes"
        );
    }
}

#[test]
fn constants_and_flags() {
    let expected: BTreeMap<&str, usize> = BTreeMap::from([
        ("PROTOCOL_VERSION", PROTOCOL_VERSION as usize),
        ("MAX_SECTIONS", MAX_SECTIONS),
        ("MESSAGE_CAPACITY", MESSAGE_CAPACITY),
        ("EVENT_DATA", EVENT_DATA),
        ("EVENT_DROPPED", EVENT_DROPPED),
        ("EVENT_DEAD", EVENT_DEAD),
        ("EVENT_ID_MAX", EVENT_ID_MAX),
        ("correct::ACCEPT", correct::ACCEPT as usize),
        ("correct::CORRECTED", correct::CORRECTED as usize),
    ]);
    let rows = table("constants");
    let mut seen = BTreeSet::new();
    for r in &rows {
        let name = r[0].as_str();
        let Some(&value) = expected.get(name) else {
            panic!("constants table: unknown constant {name:?}");
        };
        assert_eq!(num(&r[1], name), value, "value of {name}");
        seen.insert(name);
    }
    assert_eq!(seen, expected.keys().copied().collect::<BTreeSet<_>>());
}

#[test]
fn every_request_kind_is_documented() {
    let rows = table("kinds");
    let mut documented = BTreeSet::new();
    for r in &rows {
        let value = num(&r[1], &r[0]) as u32;
        assert_eq!(RequestKind::name_of(value), r[0], "kind {value}");
        documented.insert(value);
    }
    let known: BTreeSet<u32> = (0..10_000)
        .filter(|&k| RequestKind::name_of(k) != "UNKNOWN")
        .collect();
    assert_eq!(documented, known, "the kinds table lists every kind");
    for k in [
        RequestKind::Hello,
        RequestKind::Correct,
        RequestKind::Score,
        RequestKind::Shutdown,
    ] {
        assert!(documented.contains(&k.code()));
    }
}

#[test]
fn every_error_code_is_documented() {
    let rows = table("codes");
    let mut documented = BTreeSet::new();
    for r in &rows {
        let value = num(&r[1], &r[0]) as u32;
        assert_eq!(ErrorCode::name_of(value), r[0], "code {value}");
        documented.insert(value);
    }
    let known: BTreeSet<u32> = (0..10_000)
        .filter(|&c| ErrorCode::name_of(c) != "UNKNOWN_CODE")
        .collect();
    assert_eq!(documented, known, "the codes table lists every ErrorCode");
    assert!(documented.contains(&ErrorCode::Unsupported.code()));
}

#[test]
fn message_slots_match_the_messages_module() {
    // (message, direction, name) → (slot constant, element type on the wire).
    let expected: BTreeMap<(&str, &str, &str), (usize, SectionType)> = BTreeMap::from([
        (
            ("CORRECT", "request", "TASK"),
            (correct::TASK, SectionType::U32),
        ),
        (
            ("CORRECT", "request", "PATH"),
            (correct::PATH, SectionType::U32),
        ),
        (("CORRECT", "request", "W"), (correct::W, SectionType::F64)),
        (("CORRECT", "request", "U"), (correct::U, SectionType::F64)),
        (
            ("CORRECT", "response", "CORRECTION"),
            (correct::CORRECTION, SectionType::U32),
        ),
        (
            ("SCORE", "request", "TASKS"),
            (score::TASKS, SectionType::U32),
        ),
        (
            ("SCORE", "request", "PATH_OFFSETS"),
            (score::PATH_OFFSETS, SectionType::U32),
        ),
        (
            ("SCORE", "request", "VERTICES"),
            (score::VERTICES, SectionType::U32),
        ),
        (
            ("SCORE", "response", "ERRORS"),
            (score::ERRORS, SectionType::F64),
        ),
    ]);
    // The request layouts the Rust clients build agree on the types.
    let cr = correct::request_layout(5, 7, 3);
    let sr = score::request_layout(&[vec![1, 2], vec![3]]);
    let rows = table("slots");
    let mut seen = BTreeSet::new();
    for r in &rows {
        let key = (r[0].as_str(), r[1].as_str(), r[3].as_str());
        let Some(&(slot, ty)) = expected.get(&key) else {
            panic!("slots table: unknown slot {key:?}");
        };
        assert_eq!(num(&r[2], &r[3]), slot, "slot number of {key:?}");
        assert_eq!(r[4], ty.to_string(), "element type of {key:?}");
        match key {
            ("CORRECT", "request", _) => assert_eq!(cr.slot_type(slot), Some(ty), "{key:?}"),
            ("SCORE", "request", _) => assert_eq!(sr.slot_type(slot), Some(ty), "{key:?}"),
            _ => {}
        }
        assert!(seen.insert(key), "{key:?} documented twice");
    }
    assert_eq!(seen, expected.keys().copied().collect::<BTreeSet<_>>());
    // Lengths the table states.
    assert_eq!(cr.len(correct::TASK), 2);
    assert_eq!(cr.len(correct::W), 7);
    assert_eq!(sr.len(score::TASKS), 4);
    assert_eq!(sr.len(score::PATH_OFFSETS), 3);
}

#[test]
fn internal_message_slots_match_the_messages_module() {
    use SectionType::{F64, U32};
    // Every slot constant of `lfc_shared::messages::{plan, features, update, reset, plan_batch,
    // sample}`.
    let expected: BTreeMap<(&str, &str, &str), (usize, SectionType)> = BTreeMap::from([
        (("PLAN", "request", "W"), (plan::W, F64)),
        (("PLAN", "request", "U"), (plan::U, F64)),
        (("PLAN", "request", "TASKS"), (plan::TASKS, U32)),
        (
            ("PLAN", "response", "PATH_OFFSETS"),
            (plan::PATH_OFFSETS, U32),
        ),
        (("PLAN", "response", "VERTICES"), (plan::VERTICES, U32)),
        (
            ("PLAN", "response", "ENV_OFFSETS"),
            (plan::ENV_OFFSETS, U32),
        ),
        (("PLAN", "response", "ENV_CELLS"), (plan::ENV_CELLS, U32)),
        (
            ("PLAN", "response", "ENV_LENGTHS"),
            (plan::ENV_LENGTHS, F64),
        ),
        (("PLAN", "response", "MOTION"), (plan::MOTION, F64)),
        (("PLAN", "response", "COSTS"), (plan::COSTS, F64)),
        (("FEATURES", "request", "W"), (features::W, F64)),
        (("FEATURES", "request", "U"), (features::U, F64)),
        (("FEATURES", "request", "PATH"), (features::PATH, U32)),
        (
            ("FEATURES", "response", "ENV_CELLS"),
            (features::ENV_CELLS, U32),
        ),
        (
            ("FEATURES", "response", "ENV_LENGTHS"),
            (features::ENV_LENGTHS, F64),
        ),
        (("FEATURES", "response", "MOTION"), (features::MOTION, F64)),
        (("UPDATE", "request", "P_CELLS"), (update::P_CELLS, U32)),
        (("UPDATE", "request", "P_LENGTHS"), (update::P_LENGTHS, F64)),
        (("UPDATE", "request", "P_MOTION"), (update::P_MOTION, F64)),
        (("UPDATE", "request", "Q_CELLS"), (update::Q_CELLS, U32)),
        (("UPDATE", "request", "Q_LENGTHS"), (update::Q_LENGTHS, F64)),
        (("UPDATE", "request", "Q_MOTION"), (update::Q_MOTION, F64)),
        (("UPDATE", "response", "W"), (update::W, F64)),
        (("UPDATE", "response", "U"), (update::U, F64)),
        (("RESET", "request", "OFFSETS"), (reset::OFFSETS, U32)),
        (("RESET", "request", "CELLS"), (reset::CELLS, U32)),
        (("RESET", "request", "LENGTHS"), (reset::LENGTHS, F64)),
        (("RESET", "request", "MOTION"), (reset::MOTION, F64)),
        (("RESET", "request", "COSTS"), (reset::COSTS, F64)),
        (("PLAN_BATCH", "request", "W"), (plan_batch::W, F64)),
        (("PLAN_BATCH", "request", "U"), (plan_batch::U, F64)),
        (("PLAN_BATCH", "request", "TASKS"), (plan_batch::TASKS, U32)),
        (
            ("PLAN_BATCH", "request", "REF_OFFSETS"),
            (plan_batch::REF_OFFSETS, U32),
        ),
        (
            ("PLAN_BATCH", "request", "REF_VERTICES"),
            (plan_batch::REF_VERTICES, U32),
        ),
        (
            ("PLAN_BATCH", "response", "PATH_OFFSETS"),
            (plan_batch::PATH_OFFSETS, U32),
        ),
        (
            ("PLAN_BATCH", "response", "VERTICES"),
            (plan_batch::VERTICES, U32),
        ),
        (
            ("PLAN_BATCH", "response", "COSTS"),
            (plan_batch::COSTS, F64),
        ),
        (("SAMPLE", "request", "SEED"), (sample::SEED, U32)),
        (("SAMPLE", "response", "W"), (sample::W, F64)),
        (("SAMPLE", "response", "U"), (sample::U, F64)),
    ]);
    let plan_request = plan::request_layout(5, 7, 3);
    let batch_request = plan_batch::reference_request_layout(5, 7, 2, 3, 9);
    let sample_request = sample::request_layout();
    let rows = table("internal-slots");
    let mut seen = BTreeSet::new();
    for r in &rows {
        let key = (r[0].as_str(), r[1].as_str(), r[3].as_str());
        let Some(&(slot, ty)) = expected.get(&key) else {
            panic!("internal-slots table: unknown slot {key:?}");
        };
        assert_eq!(num(&r[2], &r[3]), slot, "slot number of {key:?}");
        assert_eq!(r[4], ty.to_string(), "element type of {key:?}");
        match key {
            ("PLAN", "request", _) => {
                assert_eq!(plan_request.slot_type(slot), Some(ty), "{key:?}")
            }
            ("PLAN_BATCH", "request", _) => {
                assert_eq!(batch_request.slot_type(slot), Some(ty), "{key:?}")
            }
            ("SAMPLE", "request", _) => {
                assert_eq!(sample_request.slot_type(slot), Some(ty), "{key:?}")
            }
            _ => {}
        }
        assert!(seen.insert(key), "{key:?} documented twice");
    }
    assert_eq!(seen, expected.keys().copied().collect::<BTreeSet<_>>());
    // Every message kind's name appears in the document, as does every status code.
    for k in (0..10_000).filter(|&k| RequestKind::name_of(k) != "UNKNOWN") {
        assert!(
            DOC.contains(&format!("{} ({k})", RequestKind::name_of(k)))
                || DOC.contains(&format!("| {} | {k} |", RequestKind::name_of(k))),
            "kind {k}"
        );
    }
}

#[test]
fn the_lattice_file_and_its_rules_are_documented() {
    for needle in [
        "--run-id ID --map MAP --downsample N --seed S --lattice PATH",
        "## 10. The lattice file",
        "`format` | string | always `\"lfc-lattice\"`",
        "lowest `f`, then the highest `g`, then the lowest vertex id",
        "s = max(min_j w_j, 0) + max(min_l u_l, 0) · r",
        "--export-lattice FILE",
    ] {
        assert!(DOC.contains(needle), "the doc lacks {needle:?}");
    }
    assert!(
        DOC.contains(&format!("`{}`", planner::LATTICE_FORMAT))
            || DOC.contains(planner::LATTICE_FORMAT)
    );
    assert!(DOC.contains(&format!(
        "`{}` for the paper's set (this table), `{}` for a set read from a primitive file",
        planner::LATTICE_VERSION,
        planner::LATTICE_VERSION_CLASSES
    )));
    // Every field the Rust writer writes is in the field table.
    let map = planner::CostMap::open(2, 2).expect("a map");
    let lattice = planner::Lattice::build(&map, &planner::PrimitiveSet::paper());
    let file = planner::LatticeFile::new(&map, &lattice, "x", 1);
    let value = serde_json::to_value(&file).expect("json");
    let mut fields = Vec::new();
    for (k, v) in value.as_object().expect("object") {
        match v {
            serde_json::Value::Object(o) => fields.extend(o.keys().map(|f| format!("{k}.{f}"))),
            serde_json::Value::Array(a) => match a.first() {
                Some(serde_json::Value::Object(o)) => {
                    let idx = if k == "primitives" { "[l]" } else { "[k]" };
                    fields.extend(o.keys().map(|f| format!("{k}{idx}.{f}")))
                }
                _ => fields.push(k.clone()),
            },
            _ => fields.push(k.clone()),
        }
    }
    let section = DOC
        .split("## 10. The lattice file")
        .nth(1)
        .expect("section 10");
    for f in fields {
        let last = f.rsplit('.').next().unwrap_or(&f);
        assert!(
            section.contains(&format!("`{f}`")) || section.contains(&format!("`.{last}`")),
            "field {f} is not in the lattice file's table"
        );
    }
}

#[test]
fn service_names_prefix_and_arguments() {
    let id = "RUNX";
    let run = RunId::new(id).expect("valid run id");
    let generic = |s: String| s.replace(id, "<run-id>");
    for name in [
        lfc_shared::service_name(&run, lfc_shared::USER),
        lfc_shared::request_event_name(&run, lfc_shared::USER),
        lfc_shared::response_event_name(&run, lfc_shared::USER),
    ] {
        let name = generic(name.expect("service name"));
        assert!(
            DOC.contains(&format!("`{name}`")),
            "the doc does not name the service `{name}`"
        );
    }
    let prefix = generic(run.prefix());
    assert_eq!(prefix, "lfc.<run-id>.");
    assert!(DOC.contains(&format!("`{prefix}`")), "prefix {prefix}");
    assert_eq!(
        run.config().global.prefix.to_string(),
        run.prefix(),
        "the config of a run carries its prefix"
    );
    assert!(DOC.contains("--run-id ID --map MAP --downsample N --seed S"));
    assert!(DOC.contains("orchestrator run --user-cmd"));
    assert!(DOC.contains(&format!("`{}`", lfc_shared::PARENT_PID_ENV)));
    // The Rust example the doc points to exists.
    assert!(std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("examples/via_point_user.rs")
        .exists());
}

/// The Rust user of section 8, compiled with the package's examples and run in a trial by
/// `tests/tests/rust_user.rs`.
const RUST_EXAMPLE: &str = include_str!("../examples/minimal_user.rs");

#[test]
fn the_documented_rust_user_is_the_example_file() {
    let marker = "<!-- check: rust-example -->\n```rust\n";
    let (_, rest) = DOC
        .split_once(marker)
        .unwrap_or_else(|| panic!("docs/USER_PROTOCOL.md lacks {marker:?}"));
    let (block, _) = rest
        .split_once("```\n")
        .expect("the Rust example's code block is closed");
    assert_eq!(
        block, RUST_EXAMPLE,
        "the Rust example of docs/USER_PROTOCOL.md differs from user_sim/examples/minimal_user.rs"
    );
    // It is the page's only Rust code: none is left that nothing compiles.
    assert_eq!(DOC.matches("```rust").count(), 1, "other Rust code blocks");
}

#[test]
fn the_rust_example_takes_exactly_the_appended_arguments() {
    // The flags of the example's `Args` (`#[arg(long)]` fields, kebab-cased by clap) …
    let lines: Vec<&str> = RUST_EXAMPLE.lines().map(str::trim).collect();
    let flags: Vec<String> = lines
        .windows(2)
        .filter(|w| w[0] == "#[arg(long)]")
        .map(|w| {
            let field = w[1].split(':').next().expect("a field");
            format!("--{}", field.replace('_', "-"))
        })
        .collect();
    // … are those section 1 says the orchestrator appends to a `--user-cmd` command.
    let appended = "<cmd> --run-id ID --map MAP --downsample N --seed S --lattice PATH";
    assert!(DOC.contains(appended), "section 1 lists {appended:?}");
    let documented: Vec<&str> = appended
        .split_whitespace()
        .filter(|w| w.starts_with("--"))
        .collect();
    assert_eq!(flags, documented);
}
