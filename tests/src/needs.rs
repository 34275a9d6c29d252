//! What a test needs from outside the repository, and what it does when that is absent: the
//! test skips with a message, except under `CI=true`, where an absent need fails the test (so CI
//! cannot pass by skipping).
//!
//! This file depends on the standard library only. The tests crate serves it as
//! `lfc_tests::needs`; the other crates' tests, which cannot depend on the tests crate, include
//! this same file with `#[path = "../../tests/src/needs.rs"] mod needs;`.
//!
//! The skip message is written straight to the process's standard error, not with `eprintln!`:
//! the test harness captures `eprintln!` and shows it only for failing tests, so a skipped test
//! that passes would say nothing. The line starts with `SKIPPED`, shows in `cargo test`'s output
//! next to the test's `ok` line, and names the test and what is missing (absolute paths).
#![allow(dead_code)]

use std::io::Write;
use std::path::{Component, Path, PathBuf};

/// True when the environment says `CI=true`: there an absent need fails instead of skipping.
pub fn under_ci() -> bool {
    std::env::var("CI").as_deref() == Ok("true")
}

/// Reports that the running test cannot run because `missing` (what is absent and how to get
/// it): under `CI=true` this panics; elsewhere it writes a `SKIPPED` line to standard error
/// (uncaptured, see the module's documentation) and returns, and the caller returns early.
pub fn skip(missing: &str) {
    let thread = std::thread::current();
    let test = thread.name().unwrap_or("a test");
    assert!(
        !under_ci(),
        "{test}: {missing} (under CI=true a missing need fails the test)"
    );
    let line = format!(
        "SKIPPED {test} (reported as ok, but it did not run): {missing}; under CI=true this fails\n"
    );
    // Straight to the file descriptor: neither captured by the harness nor interleaved.
    let _ = std::io::stderr().lock().write_all(line.as_bytes());
}

/// `path` when it exists; else [`skip`] with `what` it is and `how` to make it, and `None`.
pub fn existing(path: &Path, what: &str, how: &str) -> Option<PathBuf> {
    if path.exists() {
        return Some(path.to_path_buf());
    }
    skip(&format!(
        "{what} {} is missing ({how})",
        absolute(path).display()
    ));
    None
}

/// The workspace's root folder (the checkout), absolute and without `..`.
pub fn checkout() -> PathBuf {
    let manifest = Path::new(env!("CARGO_MANIFEST_DIR"));
    // Every crate of the workspace is one folder below the root.
    absolute(manifest.parent().unwrap_or(manifest))
}

/// The folder `../shared` beside the checkout (the real maps, primitive files and the Python
/// peer, data of other projects never copied into the repository), as an absolute path. Not
/// the `shared/` crate inside the checkout.
pub fn shared_folder() -> PathBuf {
    let root = checkout();
    root.parent().unwrap_or(&root).join("shared")
}

/// `../shared/<folder>/<name>` beside the checkout, or `None` after [`skip`] (a failure under
/// `CI=true`).
pub fn shared_file(folder: &str, name: &str) -> Option<PathBuf> {
    let path = shared_folder().join(folder).join(name);
    if path.exists() {
        return Some(path);
    }
    let beside = shared_folder();
    let how = if beside.is_dir() {
        format!("{} exists but lacks it", beside.display())
    } else {
        format!(
            "no folder {} beside the checkout {}",
            beside.display(),
            checkout().display()
        )
    };
    skip(&format!(
        "{} is missing: ../shared is the folder beside the clone with the real maps, \
         primitive files and the Python peer, not the shared/ crate inside it ({how})",
        path.display()
    ));
    None
}

/// A real map in `../shared/maps/`, as [`shared_file`].
pub fn shared_map(name: &str) -> Option<PathBuf> {
    shared_file("maps", name)
}

/// A real primitive file in `../shared/primitives/` (Nav2 and SBPL files), as [`shared_file`].
pub fn shared_primitives(name: &str) -> Option<PathBuf> {
    shared_file("primitives", name)
}

/// The example program `name` of the profile this test was built in
/// (`target/<profile>/examples/<name>`, beside `deps/` that holds the test), or `None` after
/// [`skip`] naming the `build` command that makes it.
pub fn example(name: &str, build: &str) -> Option<PathBuf> {
    let exe = std::env::current_exe().unwrap_or_else(|e| panic!("this test's executable: {e}"));
    // …/target/release/deps/<test>-<hash> → …/target/release/examples/<name>
    let profile = exe
        .parent()
        .and_then(Path::parent)
        .unwrap_or_else(|| panic!("{} is not in a target folder", exe.display()));
    existing(
        &profile.join("examples").join(name),
        "the example",
        &format!("build it with `{build}`"),
    )
}

/// `path` made absolute (against the current folder) with `.` and `..` resolved: the real path
/// where it exists, else resolved by its components (the file may be missing).
pub fn absolute(path: &Path) -> PathBuf {
    if let Ok(real) = path.canonicalize() {
        return real;
    }
    let joined = if path.is_absolute() {
        path.to_path_buf()
    } else {
        std::env::current_dir()
            .map(|d| d.join(path))
            .unwrap_or_else(|_| path.to_path_buf())
    };
    let mut out = PathBuf::new();
    for c in joined.components() {
        match c {
            Component::CurDir => {}
            Component::ParentDir => {
                out.pop();
            }
            other => out.push(other),
        }
    }
    out
}
