//! Run ids, service names and the per-run iceoryx2 configuration.

use std::collections::HashSet;

use lfc_shared::*;

#[test]
fn run_id_validation() {
    for ok in ["a", "run-1", "A_b-9", &"x".repeat(24)] {
        assert_eq!(RunId::new(ok).unwrap().as_str(), ok);
    }
    for bad in ["", "a.b", "a/b", "run 1", "é", &"x".repeat(25)] {
        assert!(
            matches!(RunId::new(bad), Err(NamingError::InvalidRunId(_))),
            "{bad:?}"
        );
    }
    assert!("abc".parse::<RunId>().is_ok());
}

#[test]
fn fresh_run_ids_are_unique_and_valid() {
    let ids: Vec<RunId> = (0..1000).map(|_| RunId::fresh()).collect();
    let set: HashSet<_> = ids.iter().collect();
    assert_eq!(set.len(), ids.len());
    for id in &ids {
        assert!(RunId::new(id.as_str()).is_ok(), "{id}");
    }
}

#[test]
fn names_and_prefix() {
    let run = RunId::new("r1").unwrap();
    assert_eq!(service_name(&run, PLANNER).unwrap(), "lfc/r1/planner");
    assert_eq!(
        request_event_name(&run, LEARNER).unwrap(),
        "lfc/r1/learner/req"
    );
    assert_eq!(response_event_name(&run, USER).unwrap(), "lfc/r1/user/resp");
    assert!(service_name(&run, "a/b").is_err());
    assert!(service_name(&run, "").is_err());
    assert_eq!(run.prefix(), "lfc.r1.");
    // One run's prefix is never a prefix of another run's prefix.
    let other = RunId::new("r1a").unwrap();
    assert!(!other.prefix().starts_with(&run.prefix()));
    let cfg = run.config();
    assert_eq!(cfg.global.prefix.as_str(), "lfc.r1.");
    assert_eq!(
        cfg.defaults.request_response.max_active_requests_per_client,
        1
    );
    assert!(run_files(&RunId::new("never-used-run").unwrap()).is_empty());
}
