//! A malformed request never changes what a server answers afterwards: random sequences of
//! malformed requests of every kind, interleaved with HELLO and valid requests, against each
//! server process (planner, learner, user_sim, the Python user). Every valid request in a
//! sequence is answered exactly as when it is sent alone to a fresh server, and the server
//! answers every request (a panic shows up as "the server dropped the request").
//!
//! The active selection's requests are in it too: the planner's PLAN_BATCH is a valid request
//! like PLAN; the learner's SAMPLE, whose answer depends on the corrections held, is sent
//! damaged inside the sequences and, after every sequence, valid behind a RESET: the samples
//! must be those a fresh learner draws after the same RESET.
//!
//! Found as: a PLAN with the wrong number of cell weights, then HELLO, made the planner panic.

use std::cell::RefCell;
use std::process::Command;
use std::time::Duration;

use lfc_shared::messages;
use lfc_shared::{
    cleanup_run, prepare_service, ChildProcess, Client, Layout, RequestKind, RpcError, RunId,
};
use orchestrator::find_binary;
use planner::{Lattice, PathFeatures, Planner, VertexId};
use proptest::prelude::*;
use proptest::test_runner::{Config, TestRunner};

/// One section of a request payload.
#[derive(Debug, Clone, PartialEq)]
enum Data {
    U32(Vec<u32>),
    F64(Vec<f64>),
}

impl Data {
    fn len(&self) -> usize {
        match self {
            Data::U32(v) => v.len(),
            Data::F64(v) => v.len(),
        }
    }
}

/// A request as data: kind, scalars and its sections by slot.
#[derive(Debug, Clone, PartialEq)]
struct Request {
    kind: u32,
    scalars: [f64; 4],
    sections: Vec<(usize, Data)>,
}

impl Request {
    fn layout(&self) -> Layout {
        self.sections
            .iter()
            .fold(Layout::new(), |l, (slot, d)| match d {
                Data::U32(v) => l.u32(*slot, v.len()),
                Data::F64(v) => l.f64(*slot, v.len()),
            })
    }
}

/// What came back: an answer (flags, scalars but the timing in slot 0, payload words) or an
/// error status with its text.
#[derive(Debug, Clone, PartialEq)]
enum Answer {
    Ok {
        flags: u32,
        scalars: [u64; 3],
        payload: Vec<u64>,
    },
    Err {
        code: u32,
        message: String,
    },
}

/// A server process of one run and the client connected to it.
struct Served {
    run: RunId,
    child: ChildProcess,
    client: Option<Client>,
    prepared: Option<lfc_shared::PreparedService>,
}

impl Served {
    fn start(name: &str, service: &str, cmd: impl Fn(&RunId) -> Command, prepare: bool) -> Self {
        let run = RunId::fresh();
        let prepared = prepare.then(|| prepare_service(&run, service).expect("prepare"));
        let mut child = ChildProcess::spawn_command(name, cmd(&run), true).expect("spawn");
        let client = {
            let mut alive = child.liveness();
            Client::connect_with(&run, service, Duration::from_secs(30), &mut alive)
                .expect("connect")
        };
        Self {
            run,
            child,
            client: Some(client),
            prepared,
        }
    }

    fn send(&mut self, r: &Request) -> Answer {
        let client = self.client.as_mut().expect("connected");
        let layout = r.layout();
        let result = client.call(
            r.kind,
            r.scalars,
            &layout,
            |out| {
                for (slot, d) in &r.sections {
                    match d {
                        Data::U32(v) => out.u32_mut(*slot).copy_from_slice(v),
                        Data::F64(v) => out.f64_mut(*slot).copy_from_slice(v),
                    }
                }
            },
            Duration::from_secs(20),
            &mut || Ok(()),
        );
        match result {
            Ok(resp) => {
                let s = resp.scalars();
                Answer::Ok {
                    flags: resp.flags(),
                    scalars: [s[1].to_bits(), s[2].to_bits(), s[3].to_bits()],
                    payload: resp.payload().words().to_vec(),
                }
            }
            Err(RpcError::Remote { code, message, .. }) => Answer::Err { code, message },
            Err(e) => panic!(
                "{}: request kind {} was not answered: {e}",
                self.run, r.kind
            ),
        }
    }

    fn hello(&mut self) {
        let info = self
            .client
            .as_mut()
            .expect("connected")
            .hello(Duration::from_secs(20));
        if let Err(e) = info {
            panic!("{}: HELLO was not answered: {e}", self.run);
        }
    }
}

impl Drop for Served {
    fn drop(&mut self) {
        if let Some(mut c) = self.client.take() {
            let _ = c.shutdown(Duration::from_secs(3), &mut || Ok(()));
        }
        let ok = self.child.wait_exit(Duration::from_secs(5));
        self.prepared = None;
        let _ = cleanup_run(&self.run);
        if !std::thread::panicking() {
            ok.expect("the server exits 0 after the sequence and SHUTDOWN");
        }
    }
}

/// Ways to damage a valid request.
#[derive(Debug, Clone, Copy)]
enum Damage {
    DropSection(usize),
    Truncate(usize),
    Extend(usize),
    SwapType(usize),
    OtherKind(u32),
    NanScalar,
    HugeVertex(usize),
    NegativeValue(usize),
}

fn damage(r: &Request, d: Damage) -> Request {
    let mut r = r.clone();
    let n = r.sections.len().max(1);
    match d {
        Damage::DropSection(i) => {
            if !r.sections.is_empty() {
                r.sections.remove(i % n);
            }
        }
        Damage::Truncate(i) => {
            if let Some((_, s)) = r.sections.get_mut(i % n) {
                match s {
                    Data::U32(v) => v.truncate(v.len().saturating_sub(1 + i % 3)),
                    Data::F64(v) => v.truncate(v.len().saturating_sub(1 + i % 3)),
                }
            }
        }
        Damage::Extend(i) => {
            if let Some((_, s)) = r.sections.get_mut(i % n) {
                match s {
                    Data::U32(v) => v.push(v.first().copied().unwrap_or(0)),
                    Data::F64(v) => v.push(1.0),
                }
            }
        }
        Damage::SwapType(i) => {
            if let Some((_, s)) = r.sections.get_mut(i % n) {
                *s = match s {
                    Data::U32(v) => Data::F64(v.iter().map(|&x| x as f64).collect()),
                    Data::F64(v) => Data::U32(v.iter().map(|&x| x as u32).collect()),
                };
            }
        }
        Damage::OtherKind(k) => r.kind = k,
        Damage::NanScalar => r.scalars = [f64::NAN, -1.0, f64::INFINITY, 0.0],
        Damage::HugeVertex(i) => {
            if let Some((_, Data::U32(v))) = r
                .sections
                .iter_mut()
                .find(|(_, d)| d.len() > 0 && matches!(d, Data::U32(_)))
            {
                let at = i % v.len();
                v[at] = u32::MAX - (i as u32 % 7);
            }
        }
        Damage::NegativeValue(i) => {
            if let Some((_, Data::F64(v))) = r
                .sections
                .iter_mut()
                .find(|(_, d)| d.len() > 0 && matches!(d, Data::F64(_)))
            {
                let at = i % v.len();
                v[at] = if i % 2 == 0 { -3.5 } else { f64::NAN };
            }
        }
    }
    r
}

/// One step of a sequence.
#[derive(Debug, Clone)]
enum Step {
    Hello,
    Valid(usize),
    Damaged(usize, Damage),
}

fn kinds() -> impl Strategy<Value = u32> {
    prop_oneof![
        Just(RequestKind::Plan.code()),
        Just(RequestKind::Features.code()),
        Just(RequestKind::Update.code()),
        Just(RequestKind::Reset.code()),
        Just(RequestKind::Correct.code()),
        Just(RequestKind::Score.code()),
        Just(RequestKind::PlanBatch.code()),
        Just(RequestKind::Sample.code()),
        Just(999u32),
        any::<u32>(),
    ]
}

fn damages() -> impl Strategy<Value = Damage> {
    prop_oneof![
        any::<usize>().prop_map(Damage::DropSection),
        any::<usize>().prop_map(Damage::Truncate),
        any::<usize>().prop_map(Damage::Extend),
        any::<usize>().prop_map(Damage::SwapType),
        kinds().prop_map(Damage::OtherKind),
        Just(Damage::NanScalar),
        any::<usize>().prop_map(Damage::HugeVertex),
        any::<usize>().prop_map(Damage::NegativeValue),
    ]
}

fn steps(valid: usize) -> impl Strategy<Value = Vec<Step>> {
    prop::collection::vec(
        prop_oneof![
            1 => Just(Step::Hello),
            2 => (0..valid).prop_map(Step::Valid),
            4 => ((0..valid), damages()).prop_map(|(i, d)| Step::Damaged(i, d)),
        ],
        1..40,
    )
}

/// Runs random sequences against one server: each valid request must get the answer it gets
/// alone from a fresh server; nothing may go unanswered. `only_damaged` are requests whose
/// valid answer depends on the server's state (the learner's UPDATE changes it, its SAMPLE
/// reads it): they are only ever sent damaged, up to five times before each sequence, and must
/// leave nothing behind. `after` is sent in order after every sequence and must be answered as
/// a fresh server answers it.
fn check_sequences(
    start: &dyn Fn() -> Served,
    valid: &[Request],
    only_damaged: &[Request],
    after: &[Request],
    cases: u32,
) {
    let alone: Vec<Answer> = valid.iter().map(|r| start().send(r)).collect();
    let after_alone: Vec<Answer> = {
        let mut fresh = start();
        after.iter().map(|r| fresh.send(r)).collect()
    };
    assert!(
        alone
            .iter()
            .chain(&after_alone)
            .all(|a| matches!(a, Answer::Ok { .. })),
        "every valid request is answered: {alone:?} {after_alone:?}"
    );
    let served = RefCell::new(start());
    let mut runner = TestRunner::new(Config {
        cases,
        failure_persistence: None,
        ..Config::default()
    });
    let strategy = (
        steps(valid.len()),
        prop::collection::vec((any::<usize>(), damages()), 0..6),
    );
    let result = runner.run(&strategy, |(seq, before)| {
        let mut s = served.borrow_mut();
        let send_damaged = |s: &mut Served, r: &Request, d: Damage| {
            let bad = damage(r, d);
            if bad != *r {
                let _ = s.send(&bad);
            }
        };
        if !only_damaged.is_empty() {
            for (i, d) in before {
                send_damaged(&mut s, &only_damaged[i % only_damaged.len()], d);
            }
        }
        for step in seq {
            match step {
                Step::Hello => s.hello(),
                Step::Valid(i) => {
                    let got = s.send(&valid[i]);
                    prop_assert_eq!(&got, &alone[i], "valid request {} in a sequence", i);
                }
                Step::Damaged(i, d) => send_damaged(&mut s, &valid[i], d),
            }
        }
        for (i, r) in after.iter().enumerate() {
            let got = s.send(r);
            prop_assert_eq!(&got, &after_alone[i], "request {} after the sequence", i);
        }
        // and HELLO after whatever came last
        s.hello();
        Ok(())
    });
    if let Err(e) = result {
        panic!("{e}");
    }
}

fn cases() -> u32 {
    std::env::var("PROPTEST_CASES")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(24)
}

/// The campus lattice and a planner on it.
fn campus() -> (Lattice, Planner) {
    let (_, lattice) = lfc_tests::campus();
    (lattice.clone(), Planner::new(lattice))
}

const START: VertexId = ((30 * 64 + 10) * 4) as VertexId;
const GOAL: VertexId = ((30 * 64 + 30) * 4) as VertexId;
const GOAL2: VertexId = ((10 * 64 + 50) * 4 + 1) as VertexId;

fn command(bin: &str, run: &RunId, extra: &[&str]) -> Command {
    let mut cmd = Command::new(find_binary(bin).expect("binary"));
    cmd.args([
        "--run-id",
        run.as_str(),
        "--map",
        "campus",
        "--downsample",
        "1",
    ])
    .args(extra);
    cmd
}

fn ramp(n: usize) -> Vec<f64> {
    (0..n).map(|i| 0.5 + (i % 7) as f64 * 0.25).collect()
}

#[test]
fn planner_answers_valid_requests_alike_whatever_came_before() {
    let (lattice, mut planner) = campus();
    let (n, m) = (lattice.cells(), lattice.primitives().len());
    let path = planner
        .plan(&vec![1.0; n], &vec![1.0; m], START, GOAL)
        .expect("path")
        .vertices;
    let path2 = planner
        .plan(&vec![1.0; n], &vec![1.0; m], START, GOAL2)
        .expect("path")
        .vertices;
    let plan = |w: Vec<f64>, u: Vec<f64>, tasks: Vec<u32>| Request {
        kind: RequestKind::Plan.code(),
        scalars: [0.0; 4],
        sections: vec![
            (messages::plan::W, Data::F64(w)),
            (messages::plan::U, Data::F64(u)),
            (messages::plan::TASKS, Data::U32(tasks)),
        ],
    };
    let mut valid = vec![
        plan(vec![1.0; n], vec![1.0; m], vec![START, GOAL]),
        plan(
            ramp(n),
            vec![1.0, 4.0, 4.0, 4.0, 1.5, 1.5, 1.5],
            vec![START, GOAL, START, GOAL2],
        ),
        Request {
            kind: RequestKind::Features.code(),
            scalars: [0.0; 4],
            sections: vec![
                (messages::features::W, Data::F64(ramp(n))),
                (messages::features::U, Data::F64(vec![2.0; m])),
                (messages::features::PATH, Data::U32(path.clone())),
            ],
        },
        // two weight vectors, two tasks
        Request {
            kind: RequestKind::PlanBatch.code(),
            scalars: [0.0; 4],
            sections: vec![
                (
                    messages::plan_batch::W,
                    Data::F64([vec![1.0; n], ramp(n)].concat()),
                ),
                (
                    messages::plan_batch::U,
                    Data::F64([vec![1.0; m], vec![1.0, 4.0, 4.0, 4.0, 1.5, 1.5, 1.5]].concat()),
                ),
                (
                    messages::plan_batch::TASKS,
                    Data::U32(vec![START, GOAL, START, GOAL2]),
                ),
            ],
        },
        // the max-regret rule, against each task's path under uniform weights
        Request {
            kind: RequestKind::PlanBatch.code(),
            scalars: [1.0, 0.0, 0.0, 0.0],
            sections: vec![
                (
                    messages::plan_batch::W,
                    Data::F64([vec![1.0; n], ramp(n), vec![2.0; n]].concat()),
                ),
                (
                    messages::plan_batch::U,
                    Data::F64(
                        [
                            vec![1.0; m],
                            vec![1.0, 4.0, 4.0, 4.0, 1.5, 1.5, 1.5],
                            vec![1.0; m],
                        ]
                        .concat(),
                    ),
                ),
                (
                    messages::plan_batch::TASKS,
                    Data::U32(vec![START, GOAL, START, GOAL2]),
                ),
                (
                    messages::plan_batch::REF_OFFSETS,
                    Data::U32(vec![
                        0,
                        path.len() as u32,
                        (path.len() + path2.len()) as u32,
                    ]),
                ),
                (
                    messages::plan_batch::REF_VERTICES,
                    Data::U32([path.clone(), path2.clone()].concat()),
                ),
            ],
        },
    ];
    let start = || {
        Served::start(
            "planner",
            lfc_shared::PLANNER,
            |run| command("planner", run, &[]),
            false,
        )
    };
    // the disagreement rule, against the same paths
    let regret = valid.last().expect("the max-regret request").clone();
    let mut disagreement = regret.clone();
    disagreement.scalars[0] = 2.0;
    valid.push(disagreement.clone());
    check_sequences(&start, &valid, &[], &[], cases());
    // The rules with references refuse a rule they do not know and a reference that is no
    // path of its task, naming them.
    let mut bad_rule = regret.clone();
    bad_rule.scalars[0] = 3.0;
    let no_path = |mut request: Request| {
        for (slot, data) in &mut request.sections {
            if let (messages::plan_batch::REF_VERTICES, Data::U32(v)) = (*slot, data) {
                let last = v.len() - 1;
                v.swap(last - 1, last - 2);
            }
        }
        request
    };
    let mut served = start();
    for (request, needle) in [
        (bad_rule, "scalars[0]"),
        (no_path(regret), "task 1"),
        (no_path(disagreement), "task 1"),
    ] {
        match served.send(&request) {
            Answer::Err { code, message } => {
                assert_eq!(code, lfc_shared::ErrorCode::InvalidValue, "{message}");
                assert!(message.contains(needle), "{message}");
            }
            other => panic!("answered {other:?}"),
        }
    }
}

/// Pairs of features with a correction the hidden `(w, u)` prefers (a feasible set of rows).
fn pairs(planner: &mut Planner, n: usize, m: usize) -> Vec<(PathFeatures, PathFeatures, f64)> {
    let (w, u) = (ramp(n), vec![1.0, 4.0, 4.0, 4.0, 1.5, 1.5, 1.5]);
    let mut out = Vec::new();
    for goal in [GOAL, GOAL2] {
        let p = planner
            .plan(&vec![1.0; n], &vec![1.0; m], START, goal)
            .expect("p");
        let q = planner.plan(&w, &u, START, goal).expect("q");
        if p.vertices != q.vertices {
            out.push((p.features, q.features, p.cost));
        }
    }
    assert!(!out.is_empty(), "the hidden weights change some path");
    out
}

fn reset_request(pairs: &[(PathFeatures, PathFeatures, f64)], m: usize) -> Request {
    use messages::reset::*;
    let layout = request_layout(pairs, m);
    let mut words = vec![0u64; layout.total_words()];
    {
        let mut w = lfc_shared::PayloadWriter::new(&mut words, &layout).expect("layout");
        write_request(&mut w, pairs);
    }
    let r = lfc_shared::PayloadReader::new(&words, &layout.sections()).expect("read back");
    let sections = (0..lfc_shared::MAX_SECTIONS)
        .filter_map(|slot| match layout.slot_type(slot)? {
            lfc_shared::SectionType::U32 => Some((slot, Data::U32(r.u32(slot).ok()?.to_vec()))),
            lfc_shared::SectionType::F64 => Some((slot, Data::F64(r.f64(slot).ok()?.to_vec()))),
        })
        .collect();
    Request {
        kind: RequestKind::Reset.code(),
        scalars: [0.0; 4],
        sections,
    }
}

fn update_request(p: &PathFeatures, q: &PathFeatures, cost: f64) -> Request {
    use messages::update::*;
    let cells = |f: &PathFeatures| Data::U32(f.env.iter().map(|&(j, _)| j).collect());
    let lens = |f: &PathFeatures| Data::F64(f.env.iter().map(|&(_, l)| l).collect());
    Request {
        kind: RequestKind::Update.code(),
        scalars: [cost, 0.0, 0.0, 0.0],
        sections: vec![
            (P_CELLS, cells(p)),
            (P_LENGTHS, lens(p)),
            (P_MOTION, Data::F64(p.motion.clone())),
            (Q_CELLS, cells(q)),
            (Q_LENGTHS, lens(q)),
            (Q_MOTION, Data::F64(q.motion.clone())),
        ],
    }
}

#[test]
fn learner_answers_valid_requests_alike_whatever_came_before() {
    let (lattice, mut planner) = campus();
    let (n, m) = (lattice.cells(), lattice.primitives().len());
    let all = pairs(&mut planner, n, m);
    // RESET answers depend on its rows only: the valid requests of a sequence. The damaged
    // ones include damaged UPDATEs, which must leave no row behind.
    let valid = vec![
        reset_request(&all, m),
        reset_request(&all[..1], m),
        reset_request(&[], m),
    ];
    let start = || {
        Served::start(
            "learner",
            lfc_shared::LEARNER,
            |run| {
                command(
                    "learner",
                    run,
                    &["--method", "dual", "--lambda", "0.5", "--epsilon", "3"],
                )
            },
            false,
        )
    };
    let update = update_request(&all[0].0, &all[0].1, all[0].2);
    let sample = |seed: u64| Request {
        kind: RequestKind::Sample.code(),
        scalars: [4.0, 1.0, 0.0, 0.0],
        sections: vec![(
            messages::sample::SEED,
            Data::U32(vec![seed as u32, (seed >> 32) as u32]),
        )],
    };
    // after a sequence: the samples of every row, then those of the first row only
    let after = [
        reset_request(&all, m),
        sample(9),
        reset_request(&all[..1], m),
        sample(1 << 40),
    ];
    check_sequences(&start, &valid, &[update, sample(9)], &after, cases());
}

fn user_requests(planner: &mut Planner, n: usize, m: usize) -> Vec<Request> {
    let p1 = planner
        .plan(&vec![1.0; n], &vec![1.0; m], START, GOAL)
        .expect("p")
        .vertices;
    let p2 = planner
        .plan(&vec![1.0; n], &vec![1.0; m], START, GOAL2)
        .expect("p")
        .vertices;
    let correct = |k: f64, goal: VertexId, path: Vec<u32>| Request {
        kind: RequestKind::Correct.code(),
        scalars: [k, 0.0, 0.0, 0.0],
        sections: vec![
            (messages::correct::TASK, Data::U32(vec![START, goal])),
            (messages::correct::PATH, Data::U32(path)),
            (messages::correct::W, Data::F64(vec![1.0; n])),
            (messages::correct::U, Data::F64(vec![1.0; m])),
        ],
    };
    let score = |paths: Vec<Vec<u32>>, goals: Vec<VertexId>| {
        let tasks: Vec<u32> = goals.iter().flat_map(|&g| [START, g]).collect();
        let mut offsets = vec![0u32];
        for p in &paths {
            offsets.push(offsets.last().copied().unwrap_or(0) + p.len() as u32);
        }
        Request {
            kind: RequestKind::Score.code(),
            scalars: [0.0; 4],
            sections: vec![
                (messages::score::TASKS, Data::U32(tasks)),
                (messages::score::PATH_OFFSETS, Data::U32(offsets)),
                (messages::score::VERTICES, Data::U32(paths.concat())),
            ],
        }
    };
    vec![
        correct(1.0, GOAL, p1.clone()),
        correct(2.0, GOAL2, p2.clone()),
        score(vec![p1, p2], vec![GOAL, GOAL2]),
    ]
}

#[test]
fn user_sim_answers_valid_requests_alike_whatever_came_before() {
    let (lattice, mut planner) = campus();
    let (n, m) = (lattice.cells(), lattice.primitives().len());
    let valid = user_requests(&mut planner, n, m);
    let start = || {
        Served::start(
            "user_sim",
            lfc_shared::USER,
            |run| {
                command(
                    "user_sim",
                    run,
                    &["--seed", "4", "--kind", "optimal", "--constraints", "25"],
                )
            },
            false,
        )
    };
    check_sequences(&start, &valid, &[], &[], cases());
}

#[test]
fn python_user_answers_valid_requests_alike_whatever_came_before() {
    let Some(py) = lfc_tests::python_or_skip() else {
        return;
    };
    let dir = lfc_tests::fresh_dir("sequences", "python");
    let weights = dir.join("w4.csv");
    let status = lfc_tests::orchestrator()
        .args(["--quiet", "preferences", "--seed", "4", "--out"])
        .arg(&weights)
        .status()
        .expect("orchestrator preferences");
    assert!(status.success());
    let (lattice, mut planner) = campus();
    let (n, m) = (lattice.cells(), lattice.primitives().len());
    let valid = user_requests(&mut planner, n, m);
    let lattice_file = lfc_tests::campus_lattice_file(&dir);
    let start = || {
        Served::start(
            "lazy_user",
            lfc_shared::USER,
            |run| {
                let mut cmd = Command::new(&py);
                cmd.arg(lfc_tests::workspace_root().join("python/examples/lazy_user.py"))
                    .arg("--weights")
                    .arg(&weights)
                    .args([
                        "--run-id",
                        run.as_str(),
                        "--map",
                        "campus",
                        "--downsample",
                        "1",
                        "--seed",
                        "4",
                    ])
                    .arg("--lattice")
                    .arg(&lattice_file);
                cmd
            },
            true,
        )
    };
    // Python's answers are slower: fewer sequences.
    check_sequences(&start, &valid, &[], &[], cases().div_ceil(3));
}
