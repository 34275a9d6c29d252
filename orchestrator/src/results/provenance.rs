//! Where results came from, written into `config.json` and `summary.json` beside them: the
//! command line, the host, the versions of the orchestrator and of the crates that compute,
//! and the commit of the checkout the orchestrator's binary was built in (with whether its
//! tracked files differ from that commit now), when it lives in one.

use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::OnceLock;

use serde_json::{json, Value};

/// The workspace's `Cargo.lock`, for the versions of the crates that compute.
const CARGO_LOCK: &str = include_str!("../../../Cargo.lock");

/// The crates whose versions are recorded: the transport, the QP solvers, the linear algebra,
/// the web server.
const RECORDED_CRATES: &[&str] = &["iceoryx2", "clarabel", "faer", "axum", "plotters"];

/// The provenance of what this process writes, as JSON: taken once, when it is first asked
/// for (the start of the run), so that every file of the run says the same.
pub fn provenance() -> Value {
    static TAKEN: OnceLock<Value> = OnceLock::new();
    TAKEN.get_or_init(take).clone()
}

fn take() -> Value {
    let (commit, dirty) = match checkout() {
        Some(dir) => (
            git(&dir, &["rev-parse", "HEAD"]),
            git(&dir, &["status", "--porcelain", "--untracked-files=no"]).map(|s| !s.is_empty()),
        ),
        None => (None, None),
    };
    json!({
        "command_line": std::env::args().collect::<Vec<_>>(),
        "host": host(),
        "orchestrator_version": env!("CARGO_PKG_VERSION"),
        "commit": commit,
        "tree_dirty": dirty,
        "crates": crate_versions(CARGO_LOCK),
    })
}

/// The host's name (`/proc/sys/kernel/hostname`), if it can be read.
fn host() -> Option<String> {
    std::fs::read_to_string("/proc/sys/kernel/hostname")
        .ok()
        .map(|h| h.trim().to_string())
        .filter(|h| !h.is_empty())
}

/// The git checkout the orchestrator's binary lies in (`target/<profile>/` of it), if any.
fn checkout() -> Option<PathBuf> {
    let exe = std::env::current_exe().ok()?;
    exe.ancestors()
        .skip(1)
        .find(|d| d.join(".git").exists() && d.join("Cargo.toml").is_file())
        .map(Path::to_path_buf)
}

/// `git -C dir ARGS`, trimmed, when it succeeds.
fn git(dir: &Path, args: &[&str]) -> Option<String> {
    let out = Command::new("git")
        .arg("-C")
        .arg(dir)
        .args(args)
        .output()
        .ok()?;
    out.status
        .success()
        .then(|| String::from_utf8_lossy(&out.stdout).trim().to_string())
}

/// `{name: version}` of [`RECORDED_CRATES`] in a `Cargo.lock` text.
fn crate_versions(lock: &str) -> Value {
    let mut out = serde_json::Map::new();
    let mut name: Option<&str> = None;
    for line in lock.lines() {
        if let Some(n) = line.strip_prefix("name = ") {
            name = Some(n.trim_matches('"'));
        } else if let (Some(n), Some(v)) = (name, line.strip_prefix("version = ")) {
            if RECORDED_CRATES.contains(&n) {
                out.insert(n.to_string(), json!(v.trim_matches('"')));
            }
            name = None;
        }
    }
    Value::Object(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_lock_names_the_versions_of_the_crates_that_compute() {
        let v = crate_versions(CARGO_LOCK);
        assert!(
            v["iceoryx2"]
                .as_str()
                .is_some_and(|s| s.starts_with("0.10")),
            "{v}"
        );
        assert!(
            v["clarabel"]
                .as_str()
                .is_some_and(|s| s.starts_with("0.11")),
            "{v}"
        );
        let text = "[[package]]\nname = \"faer\"\nversion = \"0.24.1\"\n\n[[package]]\nname = \"other\"\nversion = \"1.0.0\"\n";
        assert_eq!(crate_versions(text), json!({"faer": "0.24.1"}));
    }
}
