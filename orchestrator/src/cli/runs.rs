//! `orchestrator runs DIR`: the results folders under DIR (runs and experiments, at any depth
//! below it), each with its kind, when it was started, its arms and its final medians.

use std::path::{Path, PathBuf};

use anyhow::Result;
use serde_json::Value;

use crate::exit::InputError;

/// Options of `orchestrator runs`.
#[derive(Debug, clap::Args)]
pub struct RunsArgs {
    /// The folder to look in (`out/` by default, where runs and experiments write).
    #[arg(default_value = "out")]
    pub dir: PathBuf,
}

/// Every folder at or below `dir` that holds a `config.json` and a `summary.json`, sorted; the
/// folders of an experiment's shards (`shards/`) and the `latest` link are not descended into.
fn result_folders(dir: &Path, out: &mut Vec<PathBuf>) {
    if dir.join("config.json").is_file() && dir.join("summary.json").is_file() {
        out.push(dir.to_path_buf());
    }
    let Ok(entries) = std::fs::read_dir(dir) else {
        return;
    };
    let mut subs: Vec<PathBuf> = entries
        .flatten()
        .filter(|e| e.file_type().is_ok_and(|t| t.is_dir()))
        .map(|e| e.path())
        .filter(|p| {
            !p.file_name()
                .is_some_and(|n| n == "shards" || n == "state" || n == "weights")
        })
        .collect();
    subs.sort();
    for s in subs {
        result_folders(&s, out);
    }
}

fn read_json(path: &Path) -> Option<Value> {
    serde_json::from_str(&std::fs::read_to_string(path).ok()?).ok()
}

fn number(v: &Value) -> String {
    v.as_f64().map_or("-".into(), |x| format!("{x:.3}"))
}

/// List the results folders under `dir`.
pub fn run(args: &RunsArgs) -> Result<()> {
    if !args.dir.is_dir() {
        return Err(InputError(format!(
            "{}: no such folder (give the folder of your results: runs and experiments write under out/)",
            args.dir.display()
        ))
        .into());
    }
    let mut folders = Vec::new();
    result_folders(&args.dir, &mut folders);
    crate::outln!(
        "{:<40} {:<10} {:<20} {:<28} {:>11} {:>10}",
        "folder",
        "kind",
        "started (UTC)",
        "arm",
        "final train",
        "final test"
    )?;
    for dir in &folders {
        let summary = read_json(&dir.join("summary.json")).unwrap_or_default();
        let config = read_json(&dir.join("config.json")).unwrap_or_default();
        let started = std::fs::metadata(dir.join("config.json"))
            .and_then(|m| m.modified())
            .ok()
            .map(crate::results::utc_stamp)
            .unwrap_or_default();
        let shown = dir.display().to_string();
        match summary.get("arms").and_then(Value::as_array) {
            Some(arms) => {
                let kind = if config.get("shard").is_some_and(|s| !s.is_null()) {
                    "shard"
                } else {
                    "experiment"
                };
                for (i, a) in arms.iter().enumerate() {
                    let name = format!(
                        "{}/{}",
                        a["experiment"].as_str().unwrap_or("?"),
                        a["arm"].as_str().unwrap_or("?")
                    );
                    crate::outln!(
                        "{:<40} {:<10} {:<20} {:<28} {:>11} {:>10}",
                        if i == 0 { shown.as_str() } else { "" },
                        if i == 0 { kind } else { "" },
                        if i == 0 { started.as_str() } else { "" },
                        name,
                        number(&a["final_train_median"]),
                        number(&a["final_test_median"])
                    )?;
                }
            }
            None => crate::outln!(
                "{:<40} {:<10} {:<20} {:<28} {:>11} {:>10}",
                shown,
                "run",
                started,
                "-",
                number(&summary["final_train_error"]),
                number(&summary["final_test_error"])
            )?,
        }
    }
    crate::outln!(
        "{} results folders under {}",
        folders.len(),
        args.dir.display()
    )?;
    Ok(())
}
