//! The messages of each service: which payload slot holds what, and how both sides write and
//! read them. Slots are fixed per request kind; `docs/USER_PROTOCOL.md` lists them.
//!
//! Conventions: a list of paths travels as `offsets` (u32, one more than the number of paths)
//! into a concatenated `vertices` (u32) section; sparse environment features `φ(P)` as `cells`
//! (u32) and `lengths` (f64) sections, likewise indexed by offsets.

use crate::features::PathFeatures;
use crate::protocol::{Layout, PayloadReader, PayloadWriter, ProtocolError};

/// A path as it travels: vertices, features and cost.
#[derive(Debug, Clone, PartialEq)]
pub struct WirePath {
    /// Vertex ids from start to goal.
    pub vertices: Vec<u32>,
    /// `φ(P)` and `η(P)`.
    pub features: PathFeatures,
    /// `C(P, w, u)`.
    pub cost: f64,
}

fn malformed(what: String) -> ProtocolError {
    ProtocolError::Unexpected { what }
}

/// Write `0, len_0, len_0 + len_1, …` into `out`.
fn write_offsets(out: &mut [u32], lens: impl Iterator<Item = usize>) {
    let mut acc = 0u32;
    out[0] = 0;
    for (i, l) in lens.enumerate() {
        acc += l as u32;
        out[i + 1] = acc;
    }
}

/// Check an offsets section: starts at 0, never decreases, ends at `total`.
pub fn check_offsets(offsets: &[u32], total: usize, what: &str) -> Result<(), ProtocolError> {
    if offsets.first() != Some(&0)
        || offsets.windows(2).any(|w| w[1] < w[0])
        || offsets.last().map(|&l| l as usize) != Some(total)
    {
        return Err(malformed(format!(
            "{what}: offsets must start at 0, never decrease and end at {total}"
        )));
    }
    Ok(())
}

/// `PLAN`: weights and tasks in; one path per task out.
pub mod plan {
    use super::*;

    /// Request slot: cell weights `w` (f64, one per cell).
    pub const W: usize = 0;
    /// Request slot: motion weights `u` (f64, one per primitive).
    pub const U: usize = 1;
    /// Request slot: tasks (u32 pairs `start, goal`).
    pub const TASKS: usize = 2;

    /// Response slot: path offsets into `VERTICES` (u32, tasks + 1).
    pub const PATH_OFFSETS: usize = 0;
    /// Response slot: vertices of all paths (u32).
    pub const VERTICES: usize = 1;
    /// Response slot: offsets into `ENV_CELLS` / `ENV_LENGTHS` (u32, tasks + 1).
    pub const ENV_OFFSETS: usize = 2;
    /// Response slot: cells of `φ(P)` of all paths (u32).
    pub const ENV_CELLS: usize = 3;
    /// Response slot: lengths of `φ(P)` of all paths (f64).
    pub const ENV_LENGTHS: usize = 4;
    /// Response slot: `η(P)` of all paths (f64, tasks × primitives, path-major).
    pub const MOTION: usize = 5;
    /// Response slot: `C(P, w, u)` of each path (f64, tasks).
    pub const COSTS: usize = 6;

    /// Layout of a request for `tasks` tasks.
    pub fn request_layout(cells: usize, prims: usize, tasks: usize) -> Layout {
        Layout::new()
            .f64(W, cells)
            .f64(U, prims)
            .u32(TASKS, 2 * tasks)
    }

    /// Write a request.
    pub fn write_request(out: &mut PayloadWriter<'_>, w: &[f64], u: &[f64], tasks: &[(u32, u32)]) {
        out.f64_mut(W).copy_from_slice(w);
        out.f64_mut(U).copy_from_slice(u);
        for (dst, &(s, g)) in out.u32_mut(TASKS).chunks_exact_mut(2).zip(tasks) {
            dst[0] = s;
            dst[1] = g;
        }
    }

    /// Layout of a response carrying `paths`.
    pub fn response_layout(paths: &[WirePath], prims: usize) -> Layout {
        let v: usize = paths.iter().map(|p| p.vertices.len()).sum();
        let e: usize = paths.iter().map(|p| p.features.env.len()).sum();
        Layout::new()
            .u32(PATH_OFFSETS, paths.len() + 1)
            .u32(VERTICES, v)
            .u32(ENV_OFFSETS, paths.len() + 1)
            .u32(ENV_CELLS, e)
            .f64(ENV_LENGTHS, e)
            .f64(MOTION, paths.len() * prims)
            .f64(COSTS, paths.len())
    }

    /// Write a response.
    pub fn write_response(out: &mut PayloadWriter<'_>, paths: &[WirePath]) {
        write_offsets(
            out.u32_mut(PATH_OFFSETS),
            paths.iter().map(|p| p.vertices.len()),
        );
        write_offsets(
            out.u32_mut(ENV_OFFSETS),
            paths.iter().map(|p| p.features.env.len()),
        );
        let mut at = 0;
        let verts = out.u32_mut(VERTICES);
        for p in paths {
            verts[at..at + p.vertices.len()].copy_from_slice(&p.vertices);
            at += p.vertices.len();
        }
        let mut at = 0;
        for p in paths {
            let cells = out.u32_mut(ENV_CELLS);
            for (k, &(j, _)) in p.features.env.iter().enumerate() {
                cells[at + k] = j;
            }
            let lens = out.f64_mut(ENV_LENGTHS);
            for (k, &(_, len)) in p.features.env.iter().enumerate() {
                lens[at + k] = len;
            }
            at += p.features.env.len();
        }
        let mut at = 0;
        let motion = out.f64_mut(MOTION);
        for p in paths {
            motion[at..at + p.features.motion.len()].copy_from_slice(&p.features.motion);
            at += p.features.motion.len();
        }
        for (c, p) in out.f64_mut(COSTS).iter_mut().zip(paths) {
            *c = p.cost;
        }
    }

    /// Read a response with `prims` primitives.
    pub fn read_response(
        r: &PayloadReader<'_>,
        prims: usize,
    ) -> Result<Vec<WirePath>, ProtocolError> {
        let po = r.u32(PATH_OFFSETS)?;
        let n = po.len().saturating_sub(1);
        let verts = r.u32(VERTICES)?;
        let eo = r.u32_exact(ENV_OFFSETS, n + 1)?;
        let cells = r.u32(ENV_CELLS)?;
        let lens = r.f64_exact(ENV_LENGTHS, cells.len())?;
        let motion = r.f64_exact(MOTION, n * prims)?;
        let costs = r.f64_exact(COSTS, n)?;
        check_offsets(po, verts.len(), "plan response paths")?;
        check_offsets(eo, cells.len(), "plan response features")?;
        Ok((0..n)
            .map(|i| WirePath {
                vertices: verts[po[i] as usize..po[i + 1] as usize].to_vec(),
                features: PathFeatures {
                    env: (eo[i] as usize..eo[i + 1] as usize)
                        .map(|k| (cells[k], lens[k]))
                        .collect(),
                    motion: motion[i * prims..(i + 1) * prims].to_vec(),
                },
                cost: costs[i],
            })
            .collect())
    }
}

/// `FEATURES`: a vertex sequence and weights in; its validated features and cost out
/// (scalar 1 of the response is the cost).
pub mod features {
    use super::*;

    /// Request slot: `w` (f64).
    pub const W: usize = 0;
    /// Request slot: `u` (f64).
    pub const U: usize = 1;
    /// Request slot: the path (u32 vertex ids).
    pub const PATH: usize = 2;

    /// Response slot: cells of `φ(P)` (u32).
    pub const ENV_CELLS: usize = 0;
    /// Response slot: lengths of `φ(P)` (f64).
    pub const ENV_LENGTHS: usize = 1;
    /// Response slot: `η(P)` (f64, one per primitive).
    pub const MOTION: usize = 2;

    /// Layout of a request.
    pub fn request_layout(cells: usize, prims: usize, path: usize) -> Layout {
        Layout::new().f64(W, cells).f64(U, prims).u32(PATH, path)
    }

    /// Layout of a response for `f`.
    pub fn response_layout(f: &PathFeatures) -> Layout {
        Layout::new()
            .u32(ENV_CELLS, f.env.len())
            .f64(ENV_LENGTHS, f.env.len())
            .f64(MOTION, f.motion.len())
    }

    /// Write features into a response.
    pub fn write_features(
        out: &mut PayloadWriter<'_>,
        f: &PathFeatures,
        cells: usize,
        lengths: usize,
        motion: usize,
    ) {
        for (d, &(j, _)) in out.u32_mut(cells).iter_mut().zip(&f.env) {
            *d = j;
        }
        for (d, &(_, l)) in out.f64_mut(lengths).iter_mut().zip(&f.env) {
            *d = l;
        }
        out.f64_mut(motion).copy_from_slice(&f.motion);
    }

    /// Read features from three slots.
    pub fn read_features(
        r: &PayloadReader<'_>,
        cells: usize,
        lengths: usize,
        motion: usize,
        prims: usize,
    ) -> Result<PathFeatures, ProtocolError> {
        let c = r.u32(cells)?;
        let l = r.f64_exact(lengths, c.len())?;
        let m = r.f64_exact(motion, prims)?;
        Ok(PathFeatures {
            env: c.iter().copied().zip(l.iter().copied()).collect(),
            motion: m.to_vec(),
        })
    }
}

/// `UPDATE`: one correction in (scalar 0: `C(P, w, u)`); new weights out (scalars: solve time
/// in ms, iterations, active bounds; flags: the solver status, 0 solved, 1 approximate, 2 heuristic).
pub mod update {
    use super::*;

    /// Request slot: cells of `φ(P)` (u32).
    pub const P_CELLS: usize = 0;
    /// Request slot: lengths of `φ(P)` (f64).
    pub const P_LENGTHS: usize = 1;
    /// Request slot: `η(P)` (f64).
    pub const P_MOTION: usize = 2;
    /// Request slot: cells of `φ(Q)` (u32).
    pub const Q_CELLS: usize = 3;
    /// Request slot: lengths of `φ(Q)` (f64).
    pub const Q_LENGTHS: usize = 4;
    /// Request slot: `η(Q)` (f64).
    pub const Q_MOTION: usize = 5;

    /// Response slot: `w` (f64).
    pub const W: usize = 0;
    /// Response slot: `u` (f64).
    pub const U: usize = 1;

    /// Layout of a request.
    pub fn request_layout(p: &PathFeatures, q: &PathFeatures) -> Layout {
        Layout::new()
            .u32(P_CELLS, p.env.len())
            .f64(P_LENGTHS, p.env.len())
            .f64(P_MOTION, p.motion.len())
            .u32(Q_CELLS, q.env.len())
            .f64(Q_LENGTHS, q.env.len())
            .f64(Q_MOTION, q.motion.len())
    }

    /// Write a request.
    pub fn write_request(out: &mut PayloadWriter<'_>, p: &PathFeatures, q: &PathFeatures) {
        features::write_features(out, p, P_CELLS, P_LENGTHS, P_MOTION);
        features::write_features(out, q, Q_CELLS, Q_LENGTHS, Q_MOTION);
    }

    /// Layout of a weights response.
    pub fn response_layout(cells: usize, prims: usize) -> Layout {
        Layout::new().f64(W, cells).f64(U, prims)
    }
}

/// `RESET`: all corrections in; weights out as for `UPDATE`.
pub mod reset {
    use super::*;

    /// Request slot: offsets into the feature sections, two paths (P, Q) per correction (u32,
    /// 2 × corrections + 1).
    pub const OFFSETS: usize = 0;
    /// Request slot: cells of all `φ` (u32).
    pub const CELLS: usize = 1;
    /// Request slot: lengths of all `φ` (f64).
    pub const LENGTHS: usize = 2;
    /// Request slot: all `η` (f64, 2 × corrections × primitives).
    pub const MOTION: usize = 3;
    /// Request slot: `C(P^k, w^k, u^k)` of each correction (f64).
    pub const COSTS: usize = 4;

    /// Layout of a request.
    pub fn request_layout(pairs: &[(PathFeatures, PathFeatures, f64)], prims: usize) -> Layout {
        let e: usize = pairs
            .iter()
            .map(|(p, q, _)| p.env.len() + q.env.len())
            .sum();
        Layout::new()
            .u32(OFFSETS, 2 * pairs.len() + 1)
            .u32(CELLS, e)
            .f64(LENGTHS, e)
            .f64(MOTION, 2 * pairs.len() * prims)
            .f64(COSTS, pairs.len())
    }

    /// Write a request.
    pub fn write_request(out: &mut PayloadWriter<'_>, pairs: &[(PathFeatures, PathFeatures, f64)]) {
        let all: Vec<&PathFeatures> = pairs.iter().flat_map(|(p, q, _)| [p, q]).collect();
        write_offsets(out.u32_mut(OFFSETS), all.iter().map(|f| f.env.len()));
        let (mut at, mut mat) = (0, 0);
        for f in &all {
            for (k, &(j, l)) in f.env.iter().enumerate() {
                out.u32_mut(CELLS)[at + k] = j;
                out.f64_mut(LENGTHS)[at + k] = l;
            }
            at += f.env.len();
            out.f64_mut(MOTION)[mat..mat + f.motion.len()].copy_from_slice(&f.motion);
            mat += f.motion.len();
        }
        for (c, (_, _, cost)) in out.f64_mut(COSTS).iter_mut().zip(pairs) {
            *c = *cost;
        }
    }

    /// Read a request with `prims` primitives.
    pub fn read_request(
        r: &PayloadReader<'_>,
        prims: usize,
    ) -> Result<Vec<(PathFeatures, PathFeatures, f64)>, ProtocolError> {
        let off = r.u32(OFFSETS)?;
        if off.len() % 2 != 1 {
            return Err(malformed(
                "reset: offsets must have 2 × corrections + 1 entries".into(),
            ));
        }
        let n = off.len() / 2;
        let cells = r.u32(CELLS)?;
        let lens = r.f64_exact(LENGTHS, cells.len())?;
        let motion = r.f64_exact(MOTION, 2 * n * prims)?;
        let costs = r.f64_exact(COSTS, n)?;
        check_offsets(off, cells.len(), "reset features")?;
        let feat = |i: usize| PathFeatures {
            env: (off[i] as usize..off[i + 1] as usize)
                .map(|k| (cells[k], lens[k]))
                .collect(),
            motion: motion[i * prims..(i + 1) * prims].to_vec(),
        };
        Ok((0..n)
            .map(|k| (feat(2 * k), feat(2 * k + 1), costs[k]))
            .collect())
    }
}

/// `PLAN_BATCH`: `V` weight vectors and `T` tasks in; the cheapest path of every task under
/// every vector out, vector-major (path `v × T + t` is task `t` under vector `v`). Only the
/// vertices and costs travel: the features of a path the orchestrator needs it asks with
/// `FEATURES` or reads from `PLAN`. Under [`BatchRule::MaxRegret`] and
/// [`BatchRule::Disagreement`] the request also carries each task's reference path; under the
/// first, a pair whose regret is proven below the largest comes back without vertices
/// ([`BatchPath::is_pruned`]), and under the second, a pair under whose vector the reference is
/// optimal.
pub mod plan_batch {
    use super::*;

    /// Request slot: cell weights of every vector (f64, vectors × cells, vector-major).
    pub const W: usize = 0;
    /// Request slot: motion weights of every vector (f64, vectors × primitives).
    pub const U: usize = 1;
    /// Request slot: tasks (u32 pairs `start, goal`).
    pub const TASKS: usize = 2;
    /// Request slot (the rules with references, [`BatchRule::needs_references`]): offsets of
    /// the reference paths into [`REF_VERTICES`] (u32, tasks + 1).
    pub const REF_OFFSETS: usize = 3;
    /// Request slot (the rules with references): the reference paths' vertex ids (u32).
    pub const REF_VERTICES: usize = 4;

    /// Which pairs a batch plans (request `scalars[0]`).
    #[derive(Debug, Clone, Copy, PartialEq, Eq)]
    pub enum BatchRule {
        /// Every task under every vector (0).
        EveryPair,
        /// Enough pairs to find the largest relative regret `C(R_t, w_v, u_v) / C(P*_tv) − 1`
        /// of each task's reference path `R_t` (1): a pair whose regret is proven more than a
        /// fraction `1e-9` below the largest one planned may be left unplanned.
        MaxRegret,
        /// Whether each vector prefers another path to each task's reference path `R_t` (2):
        /// a pair comes back with a path that costs less than `C(R_t, w_v, u_v) / (1 + 1e-12)`
        /// (the first found, not necessarily the cheapest) when there is one, and without
        /// vertices when `R_t` is optimal under the vector (up to that margin), its cost a
        /// lower bound on the cheapest.
        Disagreement,
    }

    impl BatchRule {
        /// The rule's value in `scalars[0]`.
        pub fn scalar(self) -> f64 {
            match self {
                Self::EveryPair => 0.0,
                Self::MaxRegret => 1.0,
                Self::Disagreement => 2.0,
            }
        }

        /// Whether the request carries each task's reference path.
        pub fn needs_references(self) -> bool {
            !matches!(self, Self::EveryPair)
        }

        /// The rule of `scalars[0]`, or what was expected.
        pub fn from_scalar(x: f64) -> Result<Self, String> {
            if x == 0.0 {
                Ok(Self::EveryPair)
            } else if x == 1.0 {
                Ok(Self::MaxRegret)
            } else if x == 2.0 {
                Ok(Self::Disagreement)
            } else {
                Err(format!(
                    "batch rule (scalars[0]) {x}: expected 0 (every pair), 1 (max regret) or 2 (disagreement)"
                ))
            }
        }
    }

    /// Response slot: path offsets into `VERTICES` (u32, vectors × tasks + 1).
    pub const PATH_OFFSETS: usize = 0;
    /// Response slot: vertices of all paths (u32).
    pub const VERTICES: usize = 1;
    /// Response slot: `C(P, w_v, u_v)` of each path (f64, vectors × tasks).
    pub const COSTS: usize = 2;

    /// A path of the batch: its vertices and its cost under the vector it was planned with.
    #[derive(Debug, Clone, PartialEq)]
    pub struct BatchPath {
        /// Vertex ids from start to goal; none for a pair left unplanned
        /// ([`BatchRule::MaxRegret`]) or whose reference is optimal
        /// ([`BatchRule::Disagreement`]).
        pub vertices: Vec<u32>,
        /// `C(P, w_v, u_v)`; for a pair without vertices, a lower bound on the cheapest cost.
        pub cost: f64,
    }

    impl BatchPath {
        /// Whether the pair came back without a path (a path has at least one vertex).
        pub fn is_pruned(&self) -> bool {
            self.vertices.is_empty()
        }
    }

    /// Layout of a request for `vectors` weight vectors and `tasks` tasks.
    pub fn request_layout(cells: usize, prims: usize, vectors: usize, tasks: usize) -> Layout {
        Layout::new()
            .f64(W, vectors * cells)
            .f64(U, vectors * prims)
            .u32(TASKS, 2 * tasks)
    }

    /// Layout of a request of a rule with references ([`BatchRule::needs_references`]):
    /// [`request_layout`] and the reference paths, one per task, `vertices` vertex ids in all.
    pub fn reference_request_layout(
        cells: usize,
        prims: usize,
        vectors: usize,
        tasks: usize,
        vertices: usize,
    ) -> Layout {
        request_layout(cells, prims, vectors, tasks)
            .u32(REF_OFFSETS, tasks + 1)
            .u32(REF_VERTICES, vertices)
    }

    /// Write the reference paths of a request laid out by [`reference_request_layout`].
    pub fn write_references(out: &mut PayloadWriter<'_>, references: &[&[u32]]) {
        write_offsets(out.u32_mut(REF_OFFSETS), references.iter().map(|p| p.len()));
        let mut at = 0;
        let verts = out.u32_mut(REF_VERTICES);
        for p in references {
            verts[at..at + p.len()].copy_from_slice(p);
            at += p.len();
        }
    }

    /// The reference paths of a request of `tasks` tasks, borrowed from the payload.
    pub fn read_references<'a>(
        r: &PayloadReader<'a>,
        tasks: usize,
    ) -> Result<Vec<&'a [u32]>, SectionError> {
        let what = "reference offsets (slot 3, u32, tasks + 1)";
        let off = r
            .u32_exact(REF_OFFSETS, tasks + 1)
            .map_err(SectionError::new(what))?;
        let verts = r
            .u32(REF_VERTICES)
            .map_err(SectionError::new("reference vertices (slot 4, u32)"))?;
        check_offsets(off, verts.len(), "reference paths").map_err(SectionError::new(what))?;
        Ok(off
            .windows(2)
            .map(|w| &verts[w[0] as usize..w[1] as usize])
            .collect())
    }

    /// Write a request: the weight vectors `(w_v, u_v)` one after the other, then the tasks.
    pub fn write_request(
        out: &mut PayloadWriter<'_>,
        weights: &[(&[f64], &[f64])],
        tasks: &[(u32, u32)],
    ) {
        let mut at = 0;
        for (w, _) in weights {
            out.f64_mut(W)[at..at + w.len()].copy_from_slice(w);
            at += w.len();
        }
        let mut at = 0;
        for (_, u) in weights {
            out.f64_mut(U)[at..at + u.len()].copy_from_slice(u);
            at += u.len();
        }
        for (dst, &(s, g)) in out.u32_mut(TASKS).chunks_exact_mut(2).zip(tasks) {
            dst[0] = s;
            dst[1] = g;
        }
    }

    /// The weight vectors and tasks of a request, borrowed from the payload.
    pub type BatchRequest<'a> = (Vec<(&'a [f64], &'a [f64])>, Vec<(u32, u32)>);

    /// Read a request on a lattice of `cells` cells and `prims` primitives.
    pub fn read_request<'a>(
        r: &PayloadReader<'a>,
        cells: usize,
        prims: usize,
    ) -> Result<BatchRequest<'a>, SectionError> {
        let w = r
            .f64(W)
            .map_err(SectionError::new("w (slot 0, f64, vectors × cells)"))?;
        if cells == 0 || w.len() % cells != 0 {
            return Err(SectionError {
                what: format!("w (slot 0, f64, vectors × cells, {cells} cells)"),
                source: malformed(format!(
                    "{} values are not a whole number of vectors",
                    w.len()
                )),
            });
        }
        let vectors = w.len() / cells;
        let u = r
            .f64_exact(U, vectors * prims)
            .map_err(SectionError::new(format!(
                "u (slot 1, f64, vectors × primitives: {vectors} × {prims})"
            )))?;
        let t = r
            .u32(TASKS)
            .map_err(SectionError::new("tasks (slot 2, u32 start, goal pairs)"))?;
        if t.len() % 2 != 0 {
            return Err(SectionError {
                what: "tasks (slot 2, u32 start, goal pairs)".into(),
                source: malformed(format!("{} values are not start, goal pairs", t.len())),
            });
        }
        let weights = (0..vectors)
            .map(|v| {
                (
                    &w[v * cells..(v + 1) * cells],
                    &u[v * prims..(v + 1) * prims],
                )
            })
            .collect();
        Ok((weights, t.chunks_exact(2).map(|c| (c[0], c[1])).collect()))
    }

    /// Layout of a response carrying `paths` (vector-major).
    pub fn response_layout(paths: &[BatchPath]) -> Layout {
        let v: usize = paths.iter().map(|p| p.vertices.len()).sum();
        Layout::new()
            .u32(PATH_OFFSETS, paths.len() + 1)
            .u32(VERTICES, v)
            .f64(COSTS, paths.len())
    }

    /// Write a response laid out by [`response_layout`].
    pub fn write_response(out: &mut PayloadWriter<'_>, paths: &[BatchPath]) {
        write_offsets(
            out.u32_mut(PATH_OFFSETS),
            paths.iter().map(|p| p.vertices.len()),
        );
        let mut at = 0;
        let verts = out.u32_mut(VERTICES);
        for p in paths {
            verts[at..at + p.vertices.len()].copy_from_slice(&p.vertices);
            at += p.vertices.len();
        }
        for (c, p) in out.f64_mut(COSTS).iter_mut().zip(paths) {
            *c = p.cost;
        }
    }

    /// Read a response to a request of `vectors` vectors and `tasks` tasks.
    pub fn read_response(
        r: &PayloadReader<'_>,
        vectors: usize,
        tasks: usize,
    ) -> Result<Vec<BatchPath>, ProtocolError> {
        let n = vectors * tasks;
        let po = r.u32_exact(PATH_OFFSETS, n + 1)?;
        let verts = r.u32(VERTICES)?;
        let costs = r.f64_exact(COSTS, n)?;
        check_offsets(po, verts.len(), "plan batch response paths")?;
        Ok((0..n)
            .map(|i| BatchPath {
                vertices: verts[po[i] as usize..po[i + 1] as usize].to_vec(),
                cost: costs[i],
            })
            .collect())
    }
}

/// `SAMPLE`: draw weight vectors from the set consistent with the corrections (request
/// `scalars[0]`: how many, `scalars[1]`: the perturbation's scale; slot 0: the seed); the
/// vectors out, written in place (response scalars: compute ms, vectors drawn, the mixing
/// diagnostic `spread`, the same of the unconstrained perturbations; flags: the perturbed solves
/// that failed).
pub mod sample {
    use super::*;

    /// Request slot: the seed (u32, 2: low and high 32 bits).
    pub const SEED: usize = 0;

    /// Response slot: cell weights of every sample (f64, samples × cells, sample-major).
    pub const W: usize = 0;
    /// Response slot: motion weights of every sample (f64, samples × primitives).
    pub const U: usize = 1;

    /// Layout of a request.
    pub fn request_layout() -> Layout {
        Layout::new().u32(SEED, 2)
    }

    /// Write a request's seed.
    pub fn write_request(out: &mut PayloadWriter<'_>, seed: u64) {
        out.u32_mut(SEED)
            .copy_from_slice(&[seed as u32, (seed >> 32) as u32]);
    }

    /// Read a request's seed.
    pub fn read_request(r: &PayloadReader<'_>) -> Result<u64, SectionError> {
        let s = r
            .u32_exact(SEED, 2)
            .map_err(SectionError::new("seed (slot 0, u32, 2: low, high)"))?;
        Ok(u64::from(s[0]) | (u64::from(s[1]) << 32))
    }

    /// Layout of a response of `samples` samples.
    pub fn response_layout(samples: usize, cells: usize, prims: usize) -> Layout {
        Layout::new()
            .f64(W, samples * cells)
            .f64(U, samples * prims)
    }

    /// Write the samples `(w_s, u_s)` into a response laid out by [`response_layout`].
    pub fn write_response(out: &mut PayloadWriter<'_>, w: &[f64], u: &[f64]) {
        out.f64_mut(W).copy_from_slice(w);
        out.f64_mut(U).copy_from_slice(u);
    }

    /// Read a response: the cell and motion weights of each sample (sample-major).
    pub fn read_response(
        r: &PayloadReader<'_>,
        cells: usize,
        prims: usize,
    ) -> Result<(Vec<f64>, Vec<f64>), ProtocolError> {
        let w = r.f64(W)?;
        if cells == 0 || w.len() % cells != 0 {
            return Err(malformed(format!(
                "sample response: {} cell weights are not a whole number of samples of {cells}",
                w.len()
            )));
        }
        let u = r.f64_exact(U, w.len() / cells * prims)?;
        Ok((w.to_vec(), u.to_vec()))
    }
}

/// A section of a request that could not be read, named for the error message
/// (`w (slot 2, f64, one per cell: 1200): section 2 has 3 elements, expected 1200`).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{what}: {source}")]
pub struct SectionError {
    /// The section: its name, slot, type and expected length.
    pub what: String,
    /// What was wrong with it.
    #[source]
    pub source: ProtocolError,
}

impl SectionError {
    fn new(what: impl Into<String>) -> impl FnOnce(ProtocolError) -> Self {
        let what = what.into();
        move |source| Self { what, source }
    }

    /// The [`crate::ErrorCode`] it is answered with (`MALFORMED`, or `BAD_VERSION`).
    pub fn code(&self) -> crate::ErrorCode {
        self.source.code()
    }
}

impl From<SectionError> for crate::rpc::ServiceError {
    fn from(e: SectionError) -> Self {
        Self::new(e.code(), e.to_string())
    }
}

/// `CORRECT`: a presented path in (scalar 0: the iteration); a correction or "accept" out
/// (flags 0: accept, no payload; flags 1: the correction in slot 0).
pub mod correct {
    use super::*;

    /// Request slot: the task (u32 `start, goal`).
    pub const TASK: usize = 0;
    /// Request slot: the presented path (u32).
    pub const PATH: usize = 1;
    /// Request slot: `w` the path was planned with (f64).
    pub const W: usize = 2;
    /// Request slot: `u` the path was planned with (f64).
    pub const U: usize = 3;

    /// Response slot: the corrected path (u32).
    pub const CORRECTION: usize = 0;
    /// Response flags: the user accepts the path.
    pub const ACCEPT: u32 = 0;
    /// Response flags: slot 0 holds a correction.
    pub const CORRECTED: u32 = 1;

    /// Layout of a request.
    pub fn request_layout(path: usize, cells: usize, prims: usize) -> Layout {
        Layout::new()
            .u32(TASK, 2)
            .u32(PATH, path)
            .f64(W, cells)
            .f64(U, prims)
    }

    /// A CORRECT request as it travels, borrowed from the payload (scalar 0, the iteration,
    /// travels in the header).
    #[derive(Debug, Clone, Copy, PartialEq)]
    pub struct Request<'a> {
        /// The task: `(start, goal)` vertex ids.
        pub task: (u32, u32),
        /// The presented path's vertex ids.
        pub presented: &'a [u32],
        /// The cell weights the path was planned with.
        pub w: &'a [f64],
        /// The motion weights it was planned with.
        pub u: &'a [f64],
    }

    impl Request<'_> {
        /// Its layout.
        pub fn layout(&self) -> Layout {
            request_layout(self.presented.len(), self.w.len(), self.u.len())
        }
    }

    /// Write a request laid out by [`request_layout`] (or [`Request::layout`]).
    pub fn write_request(out: &mut PayloadWriter<'_>, req: &Request<'_>) {
        out.u32_mut(TASK).copy_from_slice(&[req.task.0, req.task.1]);
        out.u32_mut(PATH).copy_from_slice(req.presented);
        out.f64_mut(W).copy_from_slice(req.w);
        out.f64_mut(U).copy_from_slice(req.u);
    }

    /// Read a request; `cells` and `prims`, when known, are the lengths `w` and `u` must have.
    /// Every error names its slot.
    pub fn read_request<'a>(
        r: &PayloadReader<'a>,
        cells: Option<usize>,
        prims: Option<usize>,
    ) -> Result<Request<'a>, SectionError> {
        let task = r
            .u32_exact(TASK, 2)
            .map_err(SectionError::new("task (slot 0, u32 start, goal)"))?;
        let presented = r
            .u32(PATH)
            .map_err(SectionError::new("path (slot 1, u32 vertex ids)"))?;
        let w = match cells {
            Some(n) => r.f64_exact(W, n),
            None => r.f64(W),
        }
        .map_err(SectionError::new(match cells {
            Some(n) => format!("w (slot 2, f64, one per cell: {n})"),
            None => "w (slot 2, f64, one per cell)".to_string(),
        }))?;
        let u = match prims {
            Some(n) => r.f64_exact(U, n),
            None => r.f64(U),
        }
        .map_err(SectionError::new(match prims {
            Some(n) => format!("u (slot 3, f64, one per primitive: {n})"),
            None => "u (slot 3, f64, one per primitive)".to_string(),
        }))?;
        Ok(Request {
            task: (task[0], task[1]),
            presented,
            w,
            u,
        })
    }

    /// A user's answer to CORRECT.
    #[derive(Debug, Clone, PartialEq, Eq)]
    pub enum Answer {
        /// The presented path is good enough (flags [`ACCEPT`], no payload).
        Accept,
        /// A corrected path `Q`, vertex ids from the task's start to its goal (flags
        /// [`CORRECTED`], slot [`CORRECTION`]).
        Correct(Vec<u32>),
    }

    impl Answer {
        /// The response flags.
        pub fn flags(&self) -> u32 {
            match self {
                Answer::Accept => ACCEPT,
                Answer::Correct(_) => CORRECTED,
            }
        }
    }

    /// Layout of a response (fails only for a path too long for the wire format).
    pub fn response_layout(answer: &Answer) -> Result<Layout, ProtocolError> {
        match answer {
            Answer::Accept => Ok(Layout::new()),
            Answer::Correct(q) => {
                Layout::new().try_add(CORRECTION, crate::protocol::SectionType::U32, q.len())
            }
        }
    }

    /// Write a response laid out by [`response_layout`].
    pub fn write_response(out: &mut PayloadWriter<'_>, answer: &Answer) {
        if let Answer::Correct(q) = answer {
            if let Ok(dst) = out.try_u32_mut(CORRECTION) {
                dst.copy_from_slice(q);
            }
        }
    }

    /// Read a response from its flags and payload. A correction without a section reads as
    /// an empty path (the orchestrator rejects it as empty).
    pub fn read_response(flags: u32, r: &PayloadReader<'_>) -> Result<Answer, ProtocolError> {
        match flags {
            ACCEPT => Ok(Answer::Accept),
            CORRECTED => r
                .u32(CORRECTION)
                .map(|q| Answer::Correct(q.to_vec()))
                .map_err(|e| malformed(format!("a correction without a path: {e}"))),
            other => Err(malformed(format!(
                "unknown CORRECT flags {other}: expected 0 (accept) or 1 (corrected)"
            ))),
        }
    }
}

/// `SCORE`: one path per task in; relative errors out (slot 0). A user without a hidden truth
/// answers with error code `UNSUPPORTED`.
pub mod score {
    use super::*;

    /// Request slot: tasks (u32 pairs `start, goal`).
    pub const TASKS: usize = 0;
    /// Request slot: path offsets (u32, tasks + 1).
    pub const PATH_OFFSETS: usize = 1;
    /// Request slot: vertices of all paths (u32).
    pub const VERTICES: usize = 2;

    /// Response slot: relative error of each path (f64).
    pub const ERRORS: usize = 0;

    /// Layout of a request.
    pub fn request_layout(paths: &[Vec<u32>]) -> Layout {
        let v: usize = paths.iter().map(Vec::len).sum();
        Layout::new()
            .u32(TASKS, 2 * paths.len())
            .u32(PATH_OFFSETS, paths.len() + 1)
            .u32(VERTICES, v)
    }

    /// Write a request.
    pub fn write_request(out: &mut PayloadWriter<'_>, tasks: &[(u32, u32)], paths: &[Vec<u32>]) {
        for (dst, &(s, g)) in out.u32_mut(TASKS).chunks_exact_mut(2).zip(tasks) {
            dst[0] = s;
            dst[1] = g;
        }
        write_offsets(out.u32_mut(PATH_OFFSETS), paths.iter().map(Vec::len));
        let mut at = 0;
        let verts = out.u32_mut(VERTICES);
        for p in paths {
            verts[at..at + p.len()].copy_from_slice(p);
            at += p.len();
        }
    }

    /// Tasks as `(start, goal)` and one path per task.
    pub type ScoreRequest = (Vec<(u32, u32)>, Vec<Vec<u32>>);

    /// Read a request: tasks and paths.
    pub fn read_request(r: &PayloadReader<'_>) -> Result<ScoreRequest, ProtocolError> {
        let t = r.u32(TASKS)?;
        if t.len() % 2 != 0 {
            return Err(malformed("score: tasks must be start, goal pairs".into()));
        }
        let n = t.len() / 2;
        let off = r.u32_exact(PATH_OFFSETS, n + 1)?;
        let verts = r.u32(VERTICES)?;
        check_offsets(off, verts.len(), "score paths")?;
        let tasks = t.chunks_exact(2).map(|c| (c[0], c[1])).collect();
        let paths = (0..n)
            .map(|i| verts[off[i] as usize..off[i + 1] as usize].to_vec())
            .collect();
        Ok((tasks, paths))
    }

    /// Layout of a response with one relative error per task (fails only for more errors than
    /// the wire format holds).
    pub fn response_layout(tasks: usize) -> Result<Layout, ProtocolError> {
        Layout::new().try_add(ERRORS, crate::protocol::SectionType::F64, tasks)
    }

    /// Write a response laid out by [`response_layout`].
    pub fn write_response(out: &mut PayloadWriter<'_>, errors: &[f64]) {
        if let Ok(dst) = out.try_f64_mut(ERRORS) {
            dst.copy_from_slice(errors);
        }
    }

    /// Read a response to a request of `tasks` tasks: one relative error each.
    pub fn read_response(r: &PayloadReader<'_>, tasks: usize) -> Result<Vec<f64>, ProtocolError> {
        r.f64_exact(ERRORS, tasks).map(<[f64]>::to_vec)
    }
}
