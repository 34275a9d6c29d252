//! The planner and learner processes over the real iceoryx2 transport answer exactly what the
//! libraries answer in-process, refuse malformed requests and keep serving.

use std::process::Command;
use std::time::Duration;

use learner::{Correction, Margin, QpShape};
use lfc_shared::messages;
use lfc_shared::{
    cleanup_run, run_files, ChildProcess, Client, ErrorCode, RequestKind, RpcError, RunId,
};
use orchestrator::TrialConfig;
use orchestrator::{find_binary, Children};
use orchestrator::{LearnerPort, PlannerPort};
use planner::{draw_tasks, Planner};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

#[test]
fn plan_and_update_over_ipc_equal_in_process() {
    let config = TrialConfig::default();
    let (map, lattice) = lfc_tests::campus();
    let (n, m) = (lattice.cells(), lattice.primitives().len());
    let mut local = Planner::new(lattice);
    let mut children = Children::start(&config, n, m).expect("children start");
    let run = children.run.clone();
    let mut rng = ChaCha8Rng::seed_from_u64(99);
    let tasks = draw_tasks(&mut local, &mut rng, 100, &[]).unwrap();
    let (w, u) = lfc_tests::random_weights(&mut rng, n, m);
    let remote = children.planner.plan(&w, &u, &tasks).unwrap();
    assert_eq!(remote.len(), 100);
    for (t, r) in tasks.iter().zip(&remote) {
        let p = local.plan(&w, &u, t.start, t.goal).unwrap();
        assert_eq!(r.vertices, p.vertices);
        assert_eq!(r.features, p.features);
        assert_eq!(r.cost.to_bits(), p.cost.to_bits());
    }
    // features of a path, and the error for a broken one naming the vertices
    let (f, c) = children
        .planner
        .features(&remote[0].vertices, &w, &u)
        .unwrap()
        .unwrap();
    assert_eq!(f, remote[0].features);
    assert!((c - remote[0].cost).abs() < 1e-9 * c);
    // start and goal are a third of the diagonal apart: no primitive joins them
    let broken = vec![remote[0].vertices[0], *remote[0].vertices.last().unwrap()];
    let e = children
        .planner
        .features(&broken, &w, &u)
        .unwrap()
        .unwrap_err();
    assert!(e.message.contains("no lattice edge joins"), "{e}");
    assert_eq!(e.code, lfc_shared::ErrorCode::OutOfRange, "{e:?}");

    // the learner process equals the library, step by step
    let shape = QpShape {
        width: map.width(),
        height: map.height(),
        primitives: m,
    };
    let mut lib = learner::new_update(learner::Method::Dual, shape, config.lambda).unwrap();
    let prior = (vec![1.0; n], vec![1.0; m]);
    let mut pairs = Vec::new();
    for t in tasks.iter().take(8) {
        let p = local.plan(&prior.0, &prior.1, t.start, t.goal).unwrap();
        let q = local.plan(&w, &u, t.start, t.goal).unwrap();
        if p.vertices == q.vertices {
            continue;
        }
        // orient the pair so that the hidden (w, u) prefers Q: a feasible sequence
        let (p, q) = if q.features.cost(&w, &u) < p.features.cost(&w, &u) {
            (p, q)
        } else {
            (q, p)
        };
        let remote = children
            .learner
            .update(&p.features, &q.features, p.cost)
            .unwrap()
            .unwrap();
        let eps: Margin = config.margin;
        let ours = lib
            .push(&Correction::new(
                p.features.clone(),
                q.features.clone(),
                eps.resolve(&p.features, &q.features, &prior.0, &prior.1),
            ))
            .unwrap();
        let diff = remote
            .w
            .iter()
            .zip(&ours.w)
            .chain(remote.u.iter().zip(&ours.u))
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max);
        assert!(diff < 1e-9, "learner process and library differ by {diff}");
        pairs.push((p.features, q.features, p.cost));
    }
    assert!(
        pairs.len() >= 3,
        "too few distinct pairs: the test is too weak"
    );
    // a reset with all rows gives the same weights again
    let again = children.learner.reset(&pairs).unwrap().unwrap();
    let (lw, lu) = lib.weights();
    assert!(again.w.iter().zip(lw).all(|(a, b)| (a - b).abs() < 1e-9));
    assert!(again.u.iter().zip(lu).all(|(a, b)| (a - b).abs() < 1e-9));
    children.shutdown().unwrap();
    drop(children);
    assert!(
        run_files(&run).is_empty(),
        "left behind: {:?}",
        run_files(&run)
    );
}

#[test]
fn malformed_planner_requests_get_error_responses() {
    let run = RunId::fresh();
    let mut cmd = Command::new(find_binary("planner").unwrap());
    cmd.args(["--run-id", run.as_str(), "--map", "campus"]);
    let mut child = ChildProcess::spawn_command("planner", cmd, true).unwrap();
    let mut client = {
        let mut alive = child.liveness();
        Client::connect_with(
            &run,
            lfc_shared::PLANNER,
            Duration::from_secs(20),
            &mut alive,
        )
        .unwrap()
    };
    let t = Duration::from_secs(10);
    let (n, m) = (2752usize, 7usize);
    let mut call = |w: Vec<f64>, u: Vec<f64>, tasks: Vec<(u32, u32)>| {
        let layout = messages::plan::request_layout(w.len(), u.len(), tasks.len());
        let r = client.call(
            RequestKind::Plan,
            [0.0; 4],
            &layout,
            |out| messages::plan::write_request(out, &w, &u, &tasks),
            t,
            &mut || Ok(()),
        );
        match r {
            Ok(resp) => Ok(messages::plan::read_response(&resp.payload(), m)
                .unwrap()
                .len()),
            Err(RpcError::Remote { code, message, .. }) => Err((code, message)),
            Err(e) => panic!("transport error: {e}"),
        }
    };
    let good = ((30 * 64 + 10) * 4, (30 * 64 + 30) * 4);
    let e = call(vec![1.0; n - 1], vec![1.0; m], vec![good]).unwrap_err();
    assert_eq!(e.0, ErrorCode::Malformed, "{e:?}");
    assert!(e.1.contains("cell weights"), "{e:?}");
    let mut neg = vec![1.0; n];
    neg[7] = -0.5;
    let e = call(neg, vec![1.0; m], vec![good]).unwrap_err();
    assert_eq!(e.0, ErrorCode::InvalidValue, "{e:?}");
    assert!(e.1.contains("w[7]"), "{e:?}");
    let e = call(vec![1.0; n], vec![1.0; m], vec![(good.0, 999_999)]).unwrap_err();
    assert_eq!(e.0, ErrorCode::OutOfRange, "{e:?}");
    assert!(e.1.contains("999999"), "{e:?}");
    // and it still serves
    assert_eq!(call(vec![1.0; n], vec![1.0; m], vec![good]).unwrap(), 1);
    // HELLO right after a malformed PLAN: the failed request leaves nothing for the server's
    // own reply to write (it made the planner panic: "section slot 0 is absent, not u32").
    let e = call(vec![1.0; n - 1], vec![1.0; m], vec![good]).unwrap_err();
    assert_eq!(e.0, ErrorCode::Malformed, "{e:?}");
    let hello = client.hello(t).expect("HELLO after a malformed PLAN");
    assert!(hello.contains("planner"), "{hello}");
    let _ = client.shutdown(Duration::from_secs(2), &mut || Ok(()));
    child.wait_exit(Duration::from_secs(3)).unwrap();
    drop(client);
    cleanup_run(&run).unwrap();
    assert!(run_files(&run).is_empty());
}
