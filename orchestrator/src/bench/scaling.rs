//! Scaling rows: build, A* and QP on the Berlin map from 64² to 1024², each size in its own process.
use std::path::Path;
use std::time::{Duration, Instant};

use anyhow::{Context, Result};
use planner::{draw_tasks, CostMap, Lattice, Planner, PrimitiveSet};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

use super::primitive_rows::BenchSet;
use super::{proc_status_bytes, random_weights, Row};

/// The real map the scaling rows are measured on (Moving AI, 256², in `--maps`).
const BERLIN: &str = "Berlin_1_256.map";
use lfc_shared::stats::fit_exponent;

/// Scaling rows: lattice build, one long A* query and a 20-step `dual` sequence on square maps
/// of growing size, with resident memory; the fitted growth exponent of each; and the log-log
/// plot `bench_scaling.png`; then, with `set` (`bench --primitives`), the same rows with that
/// primitive set, named by it (the plot keeps the paper's set).
pub fn scaling_rows(
    quick: bool,
    out: &Path,
    maps: &Path,
    set: Option<&BenchSet>,
) -> Result<Vec<Row>> {
    let berlin = maps.join(BERLIN);
    if !berlin.is_file() {
        crate::outln!(
            "scaling rows skipped: {} is missing (give the folder of the real maps with --maps)",
            berlin.display()
        )?;
        return Ok(Vec::new());
    }
    let (mut rows, series) = scaling_series(&sides_of(quick), maps, None)?;
    std::fs::create_dir_all(out).with_context(|| format!("creating {}", out.display()))?;
    if let Err(e) = crate::figures::scaling_plot(&out.join("bench_scaling.png"), &series) {
        tracing::warn!("bench_scaling.png not drawn: {e:#}");
    }
    if let Some(set) = set {
        rows.extend(scaling_series(&sides_of(quick), maps, Some(set))?.0);
    }
    Ok(rows)
}

/// The scaling rows with `set` alone (`bench --set-rows-only`).
pub fn set_scaling_rows(quick: bool, maps: &Path, set: &BenchSet) -> Result<Vec<Row>> {
    if !maps.join(BERLIN).is_file() {
        crate::outln!(
            "scaling rows skipped: {} is missing",
            maps.join(BERLIN).display()
        )?;
        return Ok(Vec::new());
    }
    Ok(scaling_series(&sides_of(quick), maps, Some(set))?.0)
}

/// The map sides of the scaling rows (1000 is measured as 1024², four times 256).
fn sides_of(quick: bool) -> Vec<usize> {
    if quick {
        vec![64, 128, 256]
    } else {
        vec![64, 128, 256, 512, 1000]
    }
}

/// A measured series of the scaling rows.
type Series = Vec<(&'static str, Vec<(f64, f64)>)>;

/// The scaling rows of one primitive set (`None`: the paper's, with the rows' old names), each
/// side in its own process, and the fitted exponents; with the points for the plot.
fn scaling_series(
    sides: &[usize],
    maps: &Path,
    set: Option<&BenchSet>,
) -> Result<(Vec<Row>, Series)> {
    let prefix = match set {
        None => "scaling".to_string(),
        Some(s) => format!("scaling with {}", s.label),
    };
    let mut rows = Vec::new();
    let mut series: Vec<(&str, Vec<(f64, f64)>)> = vec![
        ("lattice build", vec![]),
        ("one A* query", vec![]),
        ("20-step dual QP", vec![]),
    ];
    let exe = std::env::current_exe().context("locating this executable")?;
    for &side in sides {
        let output = std::process::Command::new(&exe)
            .args([
                "--quiet",
                "bench",
                "--scaling-case",
                &side.to_string(),
                "--maps",
            ])
            .arg(maps)
            .args(set.map(BenchSet::args).unwrap_or_default())
            .output()
            .context("running a scaling case")?;
        if !output.status.success() {
            anyhow::bail!(
                "scaling case {side} failed ({}): {}",
                output.status,
                String::from_utf8_lossy(&output.stderr)
            );
        }
        let v: serde_json::Value = serde_json::from_slice(&output.stdout)
            .with_context(|| format!("scaling case {side}: not JSON"))?;
        let num = |k: &str| v.get(k).and_then(|x| x.as_f64()).unwrap_or(f64::NAN);
        let tag = format!(
            "{}×{} ({}, {} cells)",
            num("width"),
            num("height"),
            v.get("source").and_then(|x| x.as_str()).unwrap_or("?"),
            num("cells")
        );
        let ms = |k: &str| Duration::from_secs_f64(num(k) / 1e3);
        rows.push(Row::timing(
            format!("{prefix}: lattice build, {tag}"),
            &[ms("build_ms")],
        ));
        rows.push(Row::timing(
            format!("{prefix}: one A* query, {tag}"),
            &[ms("query_ms")],
        ));
        rows.push(Row::timing(
            format!("{prefix}: 20-step dual QP, synthetic rows, {tag}"),
            &[ms("qp_ms")],
        ));
        rows.push(Row::quantity(
            format!("{prefix}: peak resident memory of the case, {tag}"),
            num("peak_mib"),
            "MiB",
        ));
        for (k, key) in ["build_ms", "query_ms", "qp_ms"].into_iter().enumerate() {
            series[k].1.push((num("cells"), num(key)));
        }
    }
    for (name, pts) in &series {
        rows.push(Row::quantity(
            format!("{prefix}: fitted growth exponent of {name} (time ∝ cells^k)"),
            fit_exponent(pts),
            "",
        ));
    }
    Ok((rows, series))
}

/// One size of the scaling benchmark, measured in this process: build, one A* query, a 20-step
/// `dual` sequence, and the process's peak resident memory, as JSON on stdout.
pub fn scaling_case(side: usize, maps: &Path, set: &PrimitiveSet) -> Result<()> {
    let mut rng = ChaCha8Rng::seed_from_u64(9 + side as u64);
    // The real Berlin street map, downsampled or upsampled to the side.
    let path = maps.join(BERLIN).display().to_string();
    let map = match side {
        64 => CostMap::load(&path, 4)?,
        128 => CostMap::load(&path, 2)?,
        256 => CostMap::load(&path, 1)?,
        s => CostMap::load(&path, 1)?.upsample(s.div_ceil(256))?,
    };
    let source = "Berlin_1_256";
    let cells = map.cells();
    let t = Instant::now();
    let lattice = Lattice::build(&map, set);
    let build = t.elapsed();
    let mut planner = Planner::new(lattice);
    let tasks = draw_tasks(&mut planner, &mut rng, 1, &[]).context("drawing a task")?;
    let (w, u) = random_weights(&mut rng, cells, set.len());
    let t = Instant::now();
    planner.plan(&w, &u, tasks[0].start, tasks[0].goal)?;
    let query = t.elapsed();
    let shape = learner::QpShape {
        width: map.width(),
        height: map.height(),
        primitives: set.len(),
    };
    let qp_rows =
        super::workload::synthetic_rows(map.width(), map.height(), 20, set.len(), &mut rng);
    let t = Instant::now();
    let mut up = learner::new_update(learner::Method::Dual, shape, 0.5)?;
    for r in &qp_rows {
        up.push(r)?;
    }
    let qp = t.elapsed();
    let peak = proc_status_bytes("VmHWM").map_or(f64::NAN, |b| b as f64 / (1u64 << 20) as f64);
    crate::outln!(
        "{}",
        serde_json::json!({
            "width": map.width(), "height": map.height(), "cells": cells, "source": source,
            "build_ms": build.as_secs_f64() * 1e3, "query_ms": query.as_secs_f64() * 1e3,
            "qp_ms": qp.as_secs_f64() * 1e3, "peak_mib": peak,
        })
    )?;
    Ok(())
}
