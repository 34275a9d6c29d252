//! The simulated user's handler in process, without any transport: the same decoding and
//! validation (`lfc_shared::UserHandler`) and the same model ([`SimulatedUser`]) the
//! `user_sim` process serves. Good requests are answered as the in-process [`Session`] answers
//! them; bad ones get the documented status codes; random and damaged CORRECT and SCORE payloads
//! (a property test, 2,000 cases per target, `PROPTEST_CASES` overrides) never make it panic.

mod common;

use common::{campus, presented_paths, Presented};
use lfc_shared::messages::{correct, score};
use lfc_shared::{answer_in_process, Answer, UserHandler, UserModel};
use lfc_shared::{ErrorCode, RequestKind, ServiceError};
use lfc_shared::{Layout, PayloadWriter, RequestHeader, Section, MAX_SECTIONS};
use planner::Task;
use proptest::prelude::*;
use proptest::test_runner::{Config, TestRunner};
use user_sim::{setup, SimulatedUser, UserArgs};
use user_sim::{Session, Source, UserKind};

fn args(kind: UserKind, seed: u64) -> UserArgs {
    UserArgs {
        world: user_sim::WorldArgs {
            run_id: "in-process".into(),
            seed,
            lattice: None,
            world: planner::WorldArgs::default(),
        },
        kind,
        hidden: user_sim::HiddenArgs {
            constraints: 25,
            preferences: None,
        },
        beta: user_sim::DEFAULT_BETA,
        p: user_sim::DEFAULT_MISTAKE_P,
    }
}

fn user(kind: UserKind, seed: u64) -> SimulatedUser {
    setup(&args(kind, seed)).expect("setup").1
}

/// A request: its header and payload words, laid out as the Rust writer lays them out.
fn request(
    kind: impl lfc_shared::WireKind,
    scalars: [f64; 4],
    layout: &Layout,
    fill: impl FnOnce(&mut PayloadWriter<'_>),
) -> (RequestHeader, Vec<u64>) {
    let mut words = vec![0u64; layout.total_words()];
    let mut w = PayloadWriter::new(&mut words, layout).expect("writer");
    fill(&mut w);
    (
        RequestHeader::new(kind, 1, scalars, layout.sections()),
        words,
    )
}

fn correct_request(it: f64, p: &Presented) -> (RequestHeader, Vec<u64>) {
    let req = correct::Request {
        task: (p.task.start, p.task.goal),
        presented: &p.path,
        w: &p.w,
        u: &p.u,
    };
    request(
        RequestKind::Correct,
        [it, 0.0, 0.0, 0.0],
        &req.layout(),
        |o| correct::write_request(o, &req),
    )
}

fn score_request(tasks: &[(u32, u32)], paths: &[Vec<u32>]) -> (RequestHeader, Vec<u64>) {
    request(
        RequestKind::Score,
        [0.0; 4],
        &score::request_layout(paths),
        |o| score::write_request(o, tasks, paths),
    )
}

fn expect_error(r: Result<impl std::fmt::Debug, ServiceError>, code: ErrorCode, needle: &str) {
    match r {
        Err(e) => {
            assert_eq!(e.code, code, "expected {code}, got {e}");
            assert!(e.message.contains(needle), "{e} should name {needle:?}");
        }
        Ok(v) => panic!("expected {code} ({needle}), got {v:?}"),
    }
}

#[test]
fn good_requests_are_answered_as_the_session_answers_them() {
    let (map, lattice) = campus();
    for kind in [UserKind::Optimal, UserKind::Uniform] {
        let mut model = user(kind, 7);
        assert_eq!(
            model.hello(),
            format!("user_sim {kind} {}", env!("CARGO_PKG_VERSION"))
        );
        let mut session =
            Session::new(&map, &lattice, kind, Source::Library { count: 25 }, 7).expect("session");
        let mut handler = UserHandler::new(&mut model);
        let ps = presented_paths(&lattice, 4, 3);
        for (k, p) in ps.iter().enumerate() {
            let (h, words) = correct_request((k + 1) as f64, p);
            let got = answer_in_process(&mut handler, &h, &words).expect("answer");
            let want = session
                .correct((k + 1) as u64, p.task, &p.path, &p.w, &p.u)
                .expect("session answer");
            let reader =
                lfc_shared::PayloadReader::new(&got.words, &got.reply.layout.sections()).unwrap();
            let answer = correct::read_response(got.reply.flags, &reader).expect("decodes");
            match want {
                user_sim::Answer::Accept => assert_eq!(answer, Answer::Accept),
                user_sim::Answer::Correction(q) => assert_eq!(answer, Answer::Correct(q)),
            }
            assert!(got.reply.scalars[0] >= 0.0, "ms spent");
        }
        let tasks: Vec<(u32, u32)> = ps.iter().map(|p| (p.task.start, p.task.goal)).collect();
        let paths: Vec<Vec<u32>> = ps.iter().map(|p| p.path.clone()).collect();
        let (h, words) = score_request(&tasks, &paths);
        let got = answer_in_process(&mut handler, &h, &words).expect("score");
        let reader =
            lfc_shared::PayloadReader::new(&got.words, &got.reply.layout.sections()).unwrap();
        let errors = score::read_response(&reader, tasks.len()).expect("errors");
        let ts: Vec<Task> = ps.iter().map(|p| p.task).collect();
        assert_eq!(errors, session.score(&ts, &paths).expect("session score"));
    }
}

#[test]
fn bad_requests_get_the_documented_codes() {
    let (_, lattice) = campus();
    let n = lattice.num_vertices() as u32;
    let mut model = user(UserKind::Optimal, 3);
    let mut h = UserHandler::new(&mut model);
    let ps = presented_paths(&lattice, 2, 99);
    let (a, b) = (&ps[0], &ps[1]);
    let with = |f: &dyn Fn(&mut Presented)| {
        let mut p = Presented {
            task: a.task,
            path: a.path.clone(),
            w: a.w.clone(),
            u: a.u.clone(),
        };
        f(&mut p);
        correct_request(1.0, &p)
    };
    let mut ask = |(hd, words): (RequestHeader, Vec<u64>)| answer_in_process(&mut h, &hd, &words);

    expect_error(
        ask(with(&|p| {
            p.w.pop();
        })),
        ErrorCode::Malformed,
        "CORRECT: w (slot 2",
    );
    expect_error(
        ask(with(&|p| p.u.truncate(3))),
        ErrorCode::Malformed,
        "u (slot 3",
    );
    expect_error(
        ask(with(&|p| p.path[1] = n + 7)),
        ErrorCode::OutOfRange,
        &format!("vertex {}", n + 7),
    );
    expect_error(
        ask(with(&|p| p.task.start = n)),
        ErrorCode::OutOfRange,
        "task start",
    );
    expect_error(
        ask(with(&|p| p.path = b.path.clone())),
        ErrorCode::InvalidValue,
        "expected it to start at",
    );
    expect_error(
        ask(with(&|p| p.path = vec![p.task.start, p.task.goal])),
        ErrorCode::InvalidValue,
        "not a lattice path",
    );
    expect_error(
        ask(with(&|p| p.w[0] = f64::NAN)),
        ErrorCode::InvalidValue,
        "planned with",
    );
    expect_error(
        ask(correct_request(-1.5, a)),
        ErrorCode::InvalidValue,
        "iteration",
    );
    expect_error(
        ask(correct_request(f64::NAN, a)),
        ErrorCode::InvalidValue,
        "iteration",
    );
    // A task of 3 elements.
    expect_error(
        ask(request(
            RequestKind::Correct,
            [1.0; 4],
            &Layout::new().u32(correct::TASK, 3),
            |_| {},
        )),
        ErrorCode::Malformed,
        "task (slot 0",
    );
    // A section outside the payload.
    let (mut hd, words) = correct_request(1.0, a);
    hd.sections[correct::W].offset = words.len() as u32;
    expect_error(
        ask((hd, words)),
        ErrorCode::Malformed,
        "exceeds the payload",
    );
    // Another protocol version.
    let (mut hd, words) = correct_request(1.0, a);
    hd.version = 99;
    expect_error(ask((hd, words)), ErrorCode::BadVersion, "version 99");
    // An unknown kind.
    expect_error(
        ask(request(4242u32, [0.0; 4], &Layout::new(), |_| {})),
        ErrorCode::UnknownKind,
        "4242",
    );
    // SCORE: offsets that do not end at the vertex count, a vertex out of range.
    let layout = Layout::new()
        .u32(score::TASKS, 2)
        .u32(score::PATH_OFFSETS, 2)
        .u32(score::VERTICES, 2);
    let t = (a.task.start, a.task.goal);
    expect_error(
        ask(request(RequestKind::Score, [0.0; 4], &layout, |o| {
            o.u32_mut(score::TASKS).copy_from_slice(&[t.0, t.1]);
            o.u32_mut(score::PATH_OFFSETS).copy_from_slice(&[0, 5]);
            o.u32_mut(score::VERTICES).copy_from_slice(&[t.0, t.1]);
        })),
        ErrorCode::Malformed,
        "offsets",
    );
    let mut bad = a.path.clone();
    bad[0] = u32::MAX;
    expect_error(
        ask(score_request(&[t], &[bad])),
        ErrorCode::OutOfRange,
        "SCORE: task 0",
    );
    expect_error(
        ask(score_request(&[t], &[vec![t.0, t.1]])),
        ErrorCode::InvalidValue,
        "SCORE: task 0",
    );
    // Still answering.
    assert!(ask(correct_request(1.0, a)).is_ok());
    assert!(ask(score_request(&[t], std::slice::from_ref(&a.path))).is_ok());
}

/// A user without a hidden truth answers SCORE with UNSUPPORTED through the trait's default.
#[test]
fn a_model_without_score_answers_unsupported() {
    struct Accepting;
    impl UserModel for Accepting {
        fn hello(&self) -> String {
            "accepting".into()
        }
        fn correct(&mut self, _: &lfc_shared::CorrectRequest<'_>) -> Result<Answer, ServiceError> {
            Ok(Answer::Accept)
        }
    }
    let mut model = Accepting;
    let mut h = UserHandler::new(&mut model);
    let (hd, words) = score_request(&[(0, 0)], &[vec![0]]);
    expect_error(
        answer_in_process(&mut h, &hd, &words),
        ErrorCode::Unsupported,
        "SCORE",
    );
    // Without limits nothing is checked but the sections: any CORRECT is passed on.
    let p = Presented {
        task: Task { start: 1, goal: 2 },
        path: vec![1, 2],
        w: vec![],
        u: vec![],
    };
    let (hd, words) = correct_request(0.0, &p);
    let got = answer_in_process(&mut h, &hd, &words).expect("accept");
    assert_eq!(got.reply.flags, correct::ACCEPT);
    assert!(got.words.is_empty());
}

fn cases() -> u32 {
    std::env::var("PROPTEST_CASES")
        .ok()
        .and_then(|c| c.parse().ok())
        .unwrap_or(2000)
}

/// Checks one answer: an error has a code a user may send; a success is a well-formed
/// CORRECT or SCORE answer for the request.
fn check(
    header: &RequestHeader,
    r: Result<lfc_shared::InProcessResponse, ServiceError>,
) -> Result<(), TestCaseError> {
    match r {
        Err(e) => prop_assert!(e.code != ErrorCode::Ok, "code {} ({e})", e.code),
        Ok(got) => {
            prop_assert_eq!(got.words.len(), got.reply.layout.total_words());
            if header.kind == RequestKind::Correct {
                prop_assert!(
                    got.reply.flags == correct::ACCEPT || got.reply.flags == correct::CORRECTED
                );
            }
        }
    }
    Ok(())
}

#[test]
fn random_and_damaged_requests_never_panic_and_get_valid_codes() {
    let (_, lattice) = campus();
    let n = lattice.num_vertices() as u32;
    let mut model = user(UserKind::Uniform, 5);
    let h = std::cell::RefCell::new(UserHandler::new(&mut model));
    let ps = presented_paths(&lattice, 3, 11);
    let mut runner = TestRunner::new(Config::with_cases(cases()));

    // Random headers and payloads of the user's kinds.
    let random = (
        prop_oneof![
            Just(RequestKind::Correct.code()),
            Just(RequestKind::Score.code()),
            any::<u32>()
        ],
        prop_oneof![Just(lfc_shared::PROTOCOL_VERSION), any::<u32>()],
        any::<[f64; 4]>(),
        proptest::collection::vec(any::<u64>(), 0..64),
        proptest::collection::vec((0u32..80, 0u32..200), MAX_SECTIONS),
    );
    runner
        .run(&random, |(kind, version, scalars, words, raw)| {
            let mut sections = [Section::default(); MAX_SECTIONS];
            for (s, (offset, len)) in sections.iter_mut().zip(raw) {
                *s = Section { offset, len };
            }
            let mut header = RequestHeader::new(kind, 1, scalars, sections);
            header.version = version;
            let r = answer_in_process(&mut h.borrow_mut(), &header, &words);
            if version != lfc_shared::PROTOCOL_VERSION {
                prop_assert_eq!(
                    r.as_ref().err().map(|e| e.code),
                    Some(ErrorCode::BadVersion)
                );
            }
            check(&header, r)
        })
        .unwrap();

    // Valid requests with damage: a word of the payload, a section, a vertex replaced.
    let damaged = (
        0usize..ps.len(),
        any::<bool>(),
        0usize..4,
        any::<u64>(),
        any::<prop::sample::Index>(),
        0usize..MAX_SECTIONS,
        (any::<u32>(), any::<u32>()),
    );
    runner
        .run(
            &damaged,
            |(i, is_correct, how, value, at, slot, (offset, len))| {
                let p = &ps[i];
                let (mut header, mut words) = if is_correct {
                    correct_request(1.0, p)
                } else {
                    score_request(
                        &[(p.task.start, p.task.goal)],
                        std::slice::from_ref(&p.path),
                    )
                };
                match how {
                    0 if !words.is_empty() => {
                        let k = at.index(words.len());
                        words[k] = value;
                    }
                    1 => header.sections[slot] = Section { offset, len },
                    2 => {
                        // a path vertex off the lattice: OUT_OF_RANGE
                        let path_slot = if is_correct {
                            correct::PATH
                        } else {
                            score::VERTICES
                        };
                        let s = header.sections[path_slot];
                        let k = at.index(s.len as usize);
                        let word = s.offset as usize + k / 2;
                        let bad = n + (value % 1000) as u32;
                        let shift = 32 * (k % 2);
                        words[word] =
                            (words[word] & !(0xFFFF_FFFFu64 << shift)) | (u64::from(bad) << shift);
                        let r = answer_in_process(&mut h.borrow_mut(), &header, &words);
                        prop_assert_eq!(
                            r.as_ref().err().map(|e| e.code),
                            Some(ErrorCode::OutOfRange),
                            "{:?}",
                            r
                        );
                        return Ok(());
                    }
                    _ => words.truncate(at.index(words.len() + 1)),
                }
                let r = answer_in_process(&mut h.borrow_mut(), &header, &words);
                let beyond = header.sections.iter().any(|s| {
                    u64::from(s.offset) + u64::from(s.len).div_ceil(2) > words.len() as u64
                });
                if beyond {
                    prop_assert_eq!(
                        r.as_ref().err().map(|e| e.code),
                        Some(ErrorCode::Malformed),
                        "a section outside the payload: {:?}",
                        r
                    );
                }
                check(&header, r)
            },
        )
        .unwrap();
}
