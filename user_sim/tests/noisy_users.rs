//! The users who are not perfect, in process on campus: the partial user corrects
//! one window of at most a third of the path with the best gain (checked against every window
//! by brute force); the Boltzmann user is the optimal user for a huge β, breaks Assumption 1
//! sometimes for a small one, and answers the same for the same seed and iteration; the
//! mistaken user is the optimal user at p = 0, the second person at p = 1, and a mixture in
//! between; bad β and p are refused naming the flag.

mod common;

use planner::{Lattice, Planner, Task, VertexId};
use user_sim::{hidden_preferences, setup, Session, Source, UserArgs, UserKind};
use user_sim::{Answer, HiddenPreferences, NoiseParams, OTHER_PERSON_SEED, TRIAL_AREAS};

const SOURCE: Source<'static> = Source::Library { count: 25 };

use common::{campus, presented_paths, Presented};

fn cost(lattice: &Lattice, hidden: &HiddenPreferences, path: &[VertexId]) -> f64 {
    hidden.cost(&lattice.path_features(path).expect("a lattice path"))
}

fn optimal_cost(planner: &mut Planner, hidden: &HiddenPreferences, task: Task) -> f64 {
    let plan = planner
        .plan(hidden.w(), hidden.u(), task.start, task.goal)
        .expect("plan");
    hidden.cost(&plan.features)
}

fn session(kind: UserKind, seed: u64, noise: NoiseParams) -> Session {
    let (map, lattice) = campus();
    Session::with_noise(&map, &lattice, kind, SOURCE, seed, noise).expect("session")
}

#[test]
fn partial_user_fixes_the_best_window() {
    let (map, lattice) = campus();
    let seed = 7;
    let hidden = hidden_preferences(&map, lattice.primitives(), SOURCE, seed).expect("hidden");
    let mut user = session(UserKind::Partial, seed, NoiseParams::default());
    let mut planner = Planner::new(lattice.clone());
    let mut corrected = 0;
    for (k, p) in presented_paths(&lattice, 12, 71).iter().enumerate() {
        let c_p = cost(&lattice, &hidden, &p.path);
        let c_star = optimal_cost(&mut planner, &hidden, p.task);
        let answer = user
            .correct(k as u64 + 1, p.task, &p.path, &p.w, &p.u)
            .expect("answer");
        let Answer::Correction(q) = answer else {
            assert!(
                c_p <= c_star * (1.0 + 1e-9),
                "task {k}: accepted a path that is not optimal"
            );
            continue;
        };
        corrected += 1;
        let c_q = cost(&lattice, &hidden, &q);
        assert!(
            c_q < c_p,
            "task {k}: the correction is not better ({c_q} vs {c_p})"
        );
        assert_eq!((q[0], q[q.len() - 1]), (p.task.start, p.task.goal));
        // the same as P outside one window of at most a third of its vertices
        let n = p.path.len();
        let longest = (n / 3).clamp(2, n);
        let head = p.path.iter().zip(&q).take_while(|(a, b)| a == b).count();
        let tail = p
            .path
            .iter()
            .rev()
            .zip(q.iter().rev())
            .take_while(|(a, b)| a == b)
            .count();
        let changed = n.saturating_sub(head + tail) + 2;
        assert!(
            changed <= longest || q.len() == user_optimal_len(&mut planner, &hidden, p.task),
            "task {k}: {changed} vertices of {n} changed, more than a third"
        );
        // no window of at most a third gains more (brute force over every window)
        let mut best_gain = 0.0f64;
        for i in 0..n - 1 {
            for j in i + 1..n.min(i + longest) {
                let sub = &p.path[i..=j];
                let c_sub = cost(&lattice, &hidden, sub);
                let opt = optimal_cost(
                    &mut planner,
                    &hidden,
                    Task {
                        start: sub[0],
                        goal: sub[sub.len() - 1],
                    },
                );
                best_gain = best_gain.max(c_sub - opt);
            }
        }
        if best_gain > 1e-9 * c_p {
            let gain = c_p - c_q;
            assert!(
                gain >= best_gain * (1.0 - 1e-9),
                "task {k}: the correction gains {gain}, a window gains {best_gain}"
            );
        }
    }
    assert!(
        corrected >= 6,
        "only {corrected} of 12 paths were corrected"
    );
}

fn user_optimal_len(planner: &mut Planner, hidden: &HiddenPreferences, task: Task) -> usize {
    planner
        .plan(hidden.w(), hidden.u(), task.start, task.goal)
        .expect("plan")
        .vertices
        .len()
}

/// Per presented path: the cost of each kind's answer under the hidden weights (the presented
/// path's cost for an accept).
fn answer_costs(kind: UserKind, noise: NoiseParams, seed: u64, paths: &[Presented]) -> Vec<f64> {
    let (map, lattice) = campus();
    let hidden = hidden_preferences(&map, lattice.primitives(), SOURCE, seed).expect("hidden");
    let mut user = session(kind, seed, noise);
    paths
        .iter()
        .enumerate()
        .map(|(k, p)| {
            match user
                .correct(k as u64 + 1, p.task, &p.path, &p.w, &p.u)
                .expect("answer")
            {
                Answer::Accept => cost(&lattice, &hidden, &p.path),
                Answer::Correction(q) => cost(&lattice, &hidden, &q),
            }
        })
        .collect()
}

#[test]
fn boltzmann_user_from_rational_to_noisy() {
    let (_, lattice) = campus();
    let paths = presented_paths(&lattice, 16, 72);
    let seed = 9;
    let optimal = answer_costs(UserKind::Optimal, NoiseParams::default(), seed, &paths);
    let rational = answer_costs(
        UserKind::Boltzmann,
        NoiseParams { beta: 1e6, p: 0.2 },
        seed,
        &paths,
    );
    for (k, (a, b)) in optimal.iter().zip(&rational).enumerate() {
        assert!(
            (a - b).abs() <= 1e-9 * a,
            "task {k}: β = 1e6 answered {b}, the optimal user {a}"
        );
    }
    let (map, _) = campus();
    let hidden = hidden_preferences(&map, lattice.primitives(), SOURCE, seed).expect("hidden");
    let noisy = answer_costs(
        UserKind::Boltzmann,
        NoiseParams { beta: 0.5, p: 0.2 },
        seed,
        &paths,
    );
    let presented: Vec<f64> = paths
        .iter()
        .map(|p| cost(&lattice, &hidden, &p.path))
        .collect();
    let worse_or_equal = noisy.iter().zip(&presented).filter(|(q, p)| q >= p).count();
    let better_than_optimal = noisy
        .iter()
        .zip(&optimal)
        .filter(|(q, o)| **q < **o * (1.0 - 1e-9))
        .count();
    assert_eq!(better_than_optimal, 0, "no answer beats the optimum");
    assert!(
        worse_or_equal >= 1,
        "β = 0.5 never broke Assumption 1 in 16 answers"
    );
    assert!(
        noisy.iter().zip(&optimal).any(|(q, o)| q > o),
        "β = 0.5 always answered optimally"
    );
    // the same seed and iteration give the same answers (a resumed trial answers alike)
    let again = answer_costs(
        UserKind::Boltzmann,
        NoiseParams { beta: 0.5, p: 0.2 },
        seed,
        &paths,
    );
    assert_eq!(noisy, again);
}

#[test]
fn mistaken_user_mixes_two_people() {
    let (map, lattice) = campus();
    let paths = presented_paths(&lattice, 24, 73);
    let seed = 11;
    let optimal = answer_costs(UserKind::Optimal, NoiseParams::default(), seed, &paths);
    let never = answer_costs(
        UserKind::Mistaken,
        NoiseParams { beta: 5.0, p: 0.0 },
        seed,
        &paths,
    );
    assert_eq!(optimal, never, "p = 0 is the optimal user");
    // p = 1: always the second person's optimal answer (areas drawn with the derived seed)
    let hidden = hidden_preferences(&map, lattice.primitives(), SOURCE, seed).expect("hidden");
    let other = hidden_preferences(
        &map,
        lattice.primitives(),
        Source::Library { count: TRIAL_AREAS },
        seed ^ OTHER_PERSON_SEED,
    )
    .expect("other");
    assert_ne!(hidden.w(), other.w());
    let mut user = session(UserKind::Mistaken, seed, NoiseParams { beta: 5.0, p: 1.0 });
    let mut planner = Planner::new(lattice.clone());
    for (k, p) in paths.iter().enumerate() {
        let answer = user
            .correct(k as u64 + 1, p.task, &p.path, &p.w, &p.u)
            .expect("answer");
        let their_best = optimal_cost(&mut planner, &other, p.task);
        let answered = match &answer {
            Answer::Accept => &p.path,
            Answer::Correction(q) => q,
        };
        let c = cost(&lattice, &other, answered);
        assert!(
            c <= their_best * (1.0 + 1e-9),
            "task {k}: p = 1 did not answer as the other person"
        );
    }
    assert_eq!(
        user.fallbacks(),
        paths.len() as u64,
        "every answer was a mistake"
    );
    // p = 0.5: some answers of each person
    let mut half = session(UserKind::Mistaken, seed, NoiseParams { beta: 5.0, p: 0.5 });
    for (k, p) in paths.iter().enumerate() {
        half.correct(k as u64 + 1, p.task, &p.path, &p.w, &p.u)
            .expect("answer");
    }
    let mistakes = half.fallbacks();
    assert!(
        (4..=20).contains(&mistakes),
        "p = 0.5 made {mistakes} mistakes in 24 answers"
    );
}

fn args(kind: UserKind, beta: f64, p: f64) -> UserArgs {
    UserArgs {
        world: user_sim::WorldArgs {
            run_id: "in-process".into(),
            seed: 1,
            lattice: None,
            world: planner::WorldArgs::default(),
        },
        kind,
        hidden: user_sim::HiddenArgs {
            constraints: 25,
            preferences: None,
        },
        beta,
        p,
    }
}

#[test]
fn bad_noise_parameters_are_refused() {
    for (beta, p, flag) in [
        (0.0, 0.2, "--beta"),
        (-1.0, 0.2, "--beta"),
        (f64::NAN, 0.2, "--beta"),
        (5.0, 1.5, "--p"),
        (5.0, -0.1, "--p"),
        (5.0, f64::NAN, "--p"),
    ] {
        let Err(e) = setup(&args(UserKind::Boltzmann, beta, p)) else {
            panic!("--beta {beta} --p {p} was accepted");
        };
        let text = format!("{e}: {}", e.source);
        assert!(text.contains(flag), "{text}");
    }
    for kind in UserKind::ALL {
        assert!(setup(&args(kind, 5.0, 0.2)).is_ok(), "{kind}");
        assert_eq!(kind.name().parse::<UserKind>().expect("parse"), kind);
    }
}
