//! Building transport tables: cells, shards, checkpoints, merging.
//!
//! A **cell** is one (φ_V, d, t) of the grid: one set of adjoint walks from
//! p along −u, which serves every (ψ_V, φ_L) of the table by next-event
//! estimation. Cell c uses the random streams `Rng::for_item(seed, &[c, i])`
//! (path i), so its values depend only on (grid, seed, c): computing a cell
//! in any shard, any order, any thread count, before or after a resume, gives
//! the same bits, and `merge` of N shards equals one run bit for bit.

use super::medium::{Medium, PhaseSpec};
use super::table::{Grid, TransportTable};
use super::view::{simulate_view, ViewConfig, ViewOptions, ViewRequest};
use super::N_GROUPS;
use crate::progress::Progress;
use crate::{Error, Result};
use rayon::prelude::*;
use std::path::Path;
use std::time::Instant;

/// Which cells a run computes: those with `c % count == index`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Shard {
    /// This shard, 0-based.
    pub index: usize,
    /// Number of shards.
    pub count: usize,
}

impl Shard {
    /// The whole table.
    pub const ALL: Shard = Shard { index: 0, count: 1 };

    /// Parses `i/N` (0 ≤ i < N).
    pub fn parse(s: &str) -> Result<Shard> {
        let fix = "write --shard i/N with 0 ≤ i < N, e.g. --shard 3/16";
        let (a, b) = s
            .split_once('/')
            .ok_or_else(|| Error::arg("--shard", format!("'{s}' is not i/N"), fix))?;
        let index: usize = a
            .trim()
            .parse()
            .map_err(|_| Error::arg("--shard", format!("'{a}' is not an integer"), fix))?;
        let count: usize = b
            .trim()
            .parse()
            .map_err(|_| Error::arg("--shard", format!("'{b}' is not an integer"), fix))?;
        if count == 0 || index >= count {
            return Err(Error::arg(
                "--shard",
                format!("need 0 ≤ i < N, got {index}/{count}"),
                fix,
            ));
        }
        Ok(Shard { index, count })
    }

    /// Whether cell `c` belongs to this shard.
    pub fn owns(&self, c: usize) -> bool {
        c % self.count == self.index
    }
}

/// Options of [`precompute`].
#[derive(Clone, Debug)]
pub struct PrecomputeOptions {
    /// Random seed (stored in the header).
    pub seed: u64,
    /// The cells to compute.
    pub shard: Shard,
    /// Where to write checkpoints (the partial table, atomically), if anywhere.
    pub checkpoint: Option<std::path::PathBuf>,
    /// Minimum seconds between checkpoints.
    pub checkpoint_every_s: f64,
    /// Draw a progress bar (on a terminal).
    pub progress: bool,
}

impl Default for PrecomputeOptions {
    fn default() -> Self {
        PrecomputeOptions {
            seed: 1,
            shard: Shard::ALL,
            checkpoint: None,
            checkpoint_every_s: 30.0,
            progress: false,
        }
    }
}

/// Summary of a [`precompute`] run.
#[derive(Clone, Debug, Default)]
pub struct PrecomputeSummary {
    /// Cells computed by this run.
    pub computed: usize,
    /// Cells skipped because a resumed checkpoint already held them.
    pub resumed: usize,
    /// Of the computed cells, how many met the CI target (the rest spent the budget).
    pub converged: usize,
    /// Scattering events simulated by this run.
    pub events: u64,
    /// Wall time of this run, seconds.
    pub seconds: f64,
}

/// The medium a grid names.
pub fn medium_for_grid(grid: &Grid) -> Result<Medium> {
    Medium::from_spec(&PhaseSpec::parse(&grid.phase, "grid.phase")?, "grid.phase")
}

/// The values of one cell, in table order: for each (ψ, φ_L < π/2) the 9 groups' estimates.
fn compute_cell(table: &TransportTable, medium: &Medium, c: usize, seed: u64) -> Result<CellOut> {
    let grid = table.grid();
    let (iv, id, it) = grid.cell_indices(c);
    let p = table.sample_point(iv, 0, 0, id, it);
    let (phi_v, d_frac, t) = (p[0], p[3], p[4]);
    let mut configs = Vec::with_capacity(grid.n_psi * (grid.n_phi_l - 1));
    for il in 0..grid.n_phi_l - 1 {
        for ip in 0..grid.n_psi {
            let q = table.sample_point(iv, ip, il, id, it);
            configs.push(ViewConfig {
                psi: q[1],
                mu_l: q[2].cos(),
            });
        }
    }
    let req = ViewRequest {
        tau: t,
        depth: (d_frac * t).clamp(0.0, t),
        mu_v: phi_v.cos(),
        configs,
    };
    let opts = ViewOptions {
        max_paths: grid.max_paths,
        min_paths: grid.min_paths,
        target_rel_ci: grid.target_rel_ci,
        seed,
        stream: c as u64,
    };
    let r = simulate_view(medium, &req, &opts)?;
    Ok(CellOut {
        cell: c,
        groups: r.groups,
        converged: r.stop == super::StopReason::Converged,
        paths: r.paths,
        events: r.events,
    })
}

struct CellOut {
    cell: usize,
    groups: Vec<[super::GroupEstimate; N_GROUPS]>,
    converged: bool,
    paths: u64,
    events: u64,
}

fn store(table: &mut TransportTable, out: &CellOut) {
    let grid = table.grid().clone();
    let (iv, id, it) = grid.cell_indices(out.cell);
    let mut k = 0;
    for il in 0..grid.n_phi_l {
        for ip in 0..grid.n_psi {
            let e = table.entry(iv, ip, il, id, it);
            if il + 1 < grid.n_phi_l {
                let g = &out.groups[k];
                k += 1;
                // c_x is odd in ψ_V, so it is exactly 0 in the sun's plane
                // (ψ_V = 0 and π): store the exact value, not the Monte-Carlo
                // noise, so the lookup's mirror (c_x → −c_x for ψ < 0) is continuous
                let in_plane = ip == 0 || ip + 1 == grid.n_psi;
                for (gi, est) in g.iter().enumerate() {
                    let o = e + gi * 4;
                    let (cx, cx_se) = if in_plane {
                        (0.0, 0.0)
                    } else {
                        (est.cx, est.cx_se)
                    };
                    let v = [est.t, cx, est.cz, est.sigma];
                    let s = [est.t_se, cx_se, est.cz_se, est.sigma_se];
                    for f in 0..4 {
                        table.values_mut()[o + f] = v[f] as f32;
                        table.stderr_mut()[o + f] = s[f] as f32;
                    }
                }
            } else {
                // grazing sun: T = 0 exactly; c and σ repeat the previous row
                let prev = table.entry(iv, ip, il - 1, id, it);
                for gi in 0..N_GROUPS {
                    let o = e + gi * 4;
                    table.values_mut()[o] = 0.0;
                    table.stderr_mut()[o] = 0.0;
                    for f in 1..4 {
                        let from = prev + gi * 4 + f;
                        table.values_mut()[o + f] = table.values()[from];
                        table.stderr_mut()[o + f] = table.stderr()[from];
                    }
                }
            }
        }
    }
    let rec = &mut table.cells_mut()[out.cell];
    rec.done = true;
    rec.converged = out.converged;
    rec.paths = out.paths;
    rec.events = out.events;
}

/// Computes the cells of `opts.shard` that `resume` (a checkpoint of the same
/// grid and seed) does not already hold; returns the (partial, for a shard)
/// table. Checkpoints are written atomically to `opts.checkpoint`.
pub fn precompute(
    grid: &Grid,
    opts: &PrecomputeOptions,
    resume: Option<TransportTable>,
) -> Result<(TransportTable, PrecomputeSummary)> {
    grid.validate()?;
    let medium = medium_for_grid(grid)?;
    let fresh = TransportTable::empty(grid, medium.id(), medium.truncation(), opts.seed);
    let mut table = match resume {
        Some(t) => {
            if t.header() != fresh.header() {
                return Err(Error::arg(
                    "--resume",
                    "the checkpoint was made with another grid, seed, phase function or generator version",
                    "delete it, or resume with the same --grid and --seed",
                ));
            }
            t
        }
        None => fresh,
    };
    let start = Instant::now();
    let mut pending: Vec<usize> = (0..grid.n_cells())
        .filter(|&c| opts.shard.owns(c) && !table.cells()[c].done)
        .collect();
    let mut summary = PrecomputeSummary {
        resumed: (0..grid.n_cells())
            .filter(|&c| opts.shard.owns(c) && table.cells()[c].done)
            .count(),
        ..Default::default()
    };
    // thickest slabs and deepest viewpoints first (the slowest cells), for
    // load balance; the order changes no value
    pending.sort_by_key(|&c| {
        let (_, id, it) = grid.cell_indices(c);
        std::cmp::Reverse((it, id, c))
    });
    let progress = if opts.progress {
        Progress::new(pending.len() as u64, "precompute")
    } else {
        Progress::hidden()
    };
    let batch = (2 * rayon::current_num_threads()).max(4);
    let mut last_ckpt = Instant::now();
    for chunk in pending.chunks(batch) {
        let outs: Vec<Result<CellOut>> = chunk
            .par_iter()
            .map(|&c| compute_cell(&table, &medium, c, opts.seed))
            .collect();
        for o in outs {
            let o = o?;
            summary.computed += 1;
            summary.converged += o.converged as usize;
            summary.events += o.events;
            store(&mut table, &o);
        }
        progress.inc(chunk.len() as u64);
        if let Some(path) = &opts.checkpoint {
            if last_ckpt.elapsed().as_secs_f64() >= opts.checkpoint_every_s {
                table.save(path)?;
                last_ckpt = Instant::now();
            }
        }
    }
    progress.finish();
    summary.seconds = start.elapsed().as_secs_f64();
    Ok((table, summary))
}

/// Merges shard tables of one grid and seed into one. Every cell must be done
/// in at least one part; a cell done in several must have identical values.
/// With `allow_partial`, missing cells are allowed (the result stays partial).
/// [`merge_part`] and [`check_merged`] do the same one part at a time, so that
/// only two tables are in memory whatever the number of parts.
pub fn merge(
    parts: &[(std::path::PathBuf, TransportTable)],
    allow_partial: bool,
) -> Result<TransportTable> {
    let (first_path, first) = parts
        .first()
        .ok_or_else(|| Error::arg("PARTS", "no input tables", "pass the shard files"))?;
    let mut out = first.clone();
    for (path, t) in &parts[1..] {
        merge_part(&mut out, first_path, t, path)?;
    }
    check_merged(&out, allow_partial)?;
    Ok(out)
}

/// Adds the done cells of `part` (read from `path`) to `acc`, the merge of the
/// parts before it (the first of them read from `first_path`, named in the
/// error when the headers differ). A cell done in both must have identical
/// values and statistics.
pub fn merge_part(
    acc: &mut TransportTable,
    first_path: &Path,
    part: &TransportTable,
    path: &Path,
) -> Result<()> {
    if part.header() != acc.header() {
        return Err(Error::input(
            path,
            "header",
            format!(
                "differs from {} (grid, seed, phase or generator)",
                first_path.display()
            ),
            "merge only shards of one precompute job",
        ));
    }
    for c in 0..part.cells().len() {
        if !part.cells()[c].done {
            continue;
        }
        if acc.cells()[c].done {
            if !same_cell(acc, part, c) {
                return Err(Error::input(
                    path,
                    format!("cell {c}"),
                    "computed differently in two parts",
                    "merge only shards of one precompute job",
                ));
            }
            continue;
        }
        copy_cell(acc, part, c);
    }
    Ok(())
}

/// The end of a merge: fails, naming how many, when cells are in no part
/// (unless `allow_partial`).
pub fn check_merged(t: &TransportTable, allow_partial: bool) -> Result<()> {
    let missing = t.cells().iter().filter(|c| !c.done).count();
    if missing > 0 && !allow_partial {
        return Err(Error::arg(
            "PARTS",
            format!("{missing} of {} cells are in no part", t.cells().len()),
            "pass every shard (or finish them with --resume)",
        ));
    }
    Ok(())
}

fn cell_entries(t: &TransportTable, c: usize) -> Vec<usize> {
    let g = t.grid();
    let (iv, id, it) = g.cell_indices(c);
    let mut v = Vec::with_capacity(g.n_psi * g.n_phi_l);
    for il in 0..g.n_phi_l {
        for ip in 0..g.n_psi {
            v.push(t.entry(iv, ip, il, id, it));
        }
    }
    v
}

fn same_cell(a: &TransportTable, b: &TransportTable, c: usize) -> bool {
    a.cells()[c] == b.cells()[c]
        && cell_entries(a, c).into_iter().all(|e| {
            let r = e..e + N_GROUPS * 4;
            a.values()[r.clone()]
                .iter()
                .zip(&b.values()[r.clone()])
                .all(|(x, y)| x.to_bits() == y.to_bits())
                && a.stderr()[r.clone()]
                    .iter()
                    .zip(&b.stderr()[r])
                    .all(|(x, y)| x.to_bits() == y.to_bits())
        })
}

fn copy_cell(dst: &mut TransportTable, src: &TransportTable, c: usize) {
    for e in cell_entries(src, c) {
        let r = e..e + N_GROUPS * 4;
        dst.values_mut()[r.clone()].copy_from_slice(&src.values()[r.clone()]);
        dst.stderr_mut()[r.clone()].copy_from_slice(&src.stderr()[r]);
    }
    dst.cells_mut()[c] = src.cells()[c];
}

/// Loads a checkpoint for `--resume` if `path` exists.
pub fn load_checkpoint(path: &Path) -> Result<Option<TransportTable>> {
    if path.exists() {
        Ok(Some(TransportTable::load_any(path)?))
    } else {
        Ok(None)
    }
}
