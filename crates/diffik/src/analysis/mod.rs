//! Singularity analysis: singular values, rank, manipulability and
//! conditioning of a task Jacobian, its velocity and force ellipsoids, the
//! Cartesian directions and joint combinations lost at or near a
//! singularity, boundary versus internal singularities, a plain-words
//! explanation, a search of the configuration space for singular poses
//! ([`find_singularities`]) and how a singularity is "felt" nearby
//! ([`felt_singularity`]).
//!
//! # The task Jacobian
//!
//! A [`Task`] picks rows of the world Jacobian `J` (`6 x n`, rows
//! `[vx, vy, vz, wx, wy, wz]`, tip origin, base axes; m/s and rad/s per unit
//! joint rate). Rows that are zero at every configuration (the `z`, `wx`,
//! `wy` rows of a planar arm, the position rows of a wrist whose tip is its
//! centre) can never be moved and are dropped once, when the [`Analyzer`] is
//! made (tested on sampled configurations); the analysed matrix `J_t` is
//! `m x n` with the `m` remaining rows, `k = min(m, n)` singular values.
//!
//! # Thresholds
//!
//! - Rank: the number of singular values `sigma_i > rcond * sigma_max`,
//!   `rcond` = [`DEFAULT_RCOND`] = 1e-10 by default, the cutoff
//!   [`linalg::pinv`](crate::linalg::pinv) uses, so the rank is the number
//!   of directions the pseudo-inverse inverts.
//! - Generic rank: the largest rank over sampled configurations (usually
//!   `k`); a pose whose rank is below it is singular.
//! - Lost directions: the left singular vectors `u_i` (and joint combinations
//!   `v_i`) of the singular values `sigma_i <= near * sigma_max`, among the
//!   first `generic rank` ones; `near` = [`NEAR_SINGULAR_RCOND`] = 1e-2 by
//!   default: there a unit tip velocity needs 100 times the joint rate of the
//!   best direction. A pose with lost directions is `near_singular`; its
//!   [`kind`](Report::kind) is that of the singularity it is at or near.
//!
//! # Boundary or internal
//!
//! The notes: a boundary singularity puts the tip on the boundary of the
//! workspace, the arm stretched out or folded back, and the lost direction
//! points out of the workspace; an internal one comes from joint axes that
//! line up and become redundant. The test: when two of the joints whose
//! motions have become dependent have (nearly) aligned axes (within 10
//! degrees, lines within 5 % of the robot's size) the singularity is
//! **internal**. Otherwise, on the most-lost direction `u`, it is
//! **boundary** when (1) `u` is mainly a translation (its linear part
//! `u_v` has `|u_v|^2 >= 1/2`) and (2) `u_v` is within
//! [`BOUNDARY_ANGLE_DEG`] of the *reach* `rho`: the vector from the shoulder
//! `s` to the tip, with its component along the second joint's axis removed
//! (the plane the arm bends in), and `|rho|` more than `1e-6` times the
//! robot's size. The shoulder `s` is the point of the first joint's axis
//! nearest to the second joint's axis (their intersection on most arms), or
//! the foot of the tip on the first axis when those axes are parallel
//! (planar arms). Otherwise the singularity is **internal**. "Stretched" or
//! "folded" tells whether some joint axis lies beyond the tip along `rho`.
//!
//! So the planar 2-link arm at theta2 = 0 (stretched) and at theta2 = pi with
//! `l1 != l2` (folded) is at a boundary singularity; with `l1 = l2` the
//! folded tip is on the base, inside the disc it can reach, and the test
//! calls it internal. The spherical wrist at theta5 = 0 and the PUMA's wrist
//! (rotational loss) and shoulder singularity (the lost direction is along
//! the joint-2 axis, across the reach) are internal; its stretched elbow
//! singularity (the lost direction along the reach) is boundary. Its folded
//! elbow nearly coincides with the shoulder singularity (`a2` is within
//! 0.5 mm of `sqrt(a3^2 + d4^2)`, so the folded wrist centre is next to the
//! shoulder): there joint 1 moves the tip along the arm and the lost
//! direction is across it, so it counts as internal. Strictly, the PUMA's
//! shoulder offset `d3` keeps its wrist centre at least `d3` from the
//! axis of joint 1, so its shoulder singularity lies on that inner cylinder;
//! the test follows the usual classification, which counts it internal.

mod cache;
mod explain;
mod felt;
mod geometry;
mod report;
mod search;

use std::sync::Arc;

use nalgebra::{DMatrix, DVector};
use rayon::prelude::*;

use crate::dense::eigen::sym3_eigenvalues;
use crate::dense::gram::{accepts_sym3, GramSvd};
use crate::error::{Error, Result};
use crate::linalg::{LinalgWorkspace, DEFAULT_RCOND};
use crate::model::FrameId;
use crate::statics::{Ellipsoid, NEAR_SINGULAR_RCOND};
use crate::{Data, Model, Reference};
use geometry::{aligned_axes, classify, geometry, linear_part, recognise};

pub use crate::dense::complete_orthonormal;
pub use cache::StructureCache;

pub use felt::{felt_singularity, FeltOptions, FeltSingularity};
pub use report::{AlignedAxes, AnalysisOptions, PartReport, Posture, Report, SingularityKind, Task};
pub use search::{find_singularities, find_singularities_until, SearchOptions};

/// Angular tolerance (degrees) of the boundary test: the lost translation
/// must be within this angle of the arm's reach. A shoulder offset `d`
/// (along the second joint's axis) tilts the lost direction of a stretched
/// arm by `atan(d / reach)` off the arm, since the first joint then moves the
/// tip slightly along the arm: 9.9 degrees on the PUMA 560.
pub const BOUNDARY_ANGLE_DEG: f64 = 20.0;

/// Row names of the world Jacobian, in order.
pub const ROW_NAMES: [&str; 6] = ["vx", "vy", "vz", "wx", "wy", "wz"];

/// Configurations sampled when an [`Analyzer`] is made, to find the rows a
/// robot can never move and the generic rank.
const GENERIC_SAMPLES: usize = 8;
const GENERIC_SEED: u64 = 0x5EED_A11A;

/// Configurations per parallel task of [`Model::analyze_batch`], so that
/// each task's workspace (a cloned analyzer) is made rarely.
const BATCH_BLOCK: usize = 128;

/// Reusable analysis of one model and task: holds the workspaces, the rows
/// the robot can move and the generic rank, found once on sampled
/// configurations. [`Analyzer::analyze`] allocates only the report.
#[derive(Debug, Clone)]
pub struct Analyzer {
    task: Task,
    options: AnalysisOptions,
    /// Analysed rows (indices 0..6).
    rows: Vec<usize>,
    /// Task rows (indices 0..6), the coordinates of the reported directions.
    task_rows: Vec<usize>,
    /// For each analysed row, its index among the task rows.
    row_in_task: Vec<usize>,
    generic_rank: usize,
    jt: DMatrix<f64>,
    ws: LinalgWorkspace,
    gram: GramSvd,
    /// The last decomposition of [`Analyzer::analyze`]: k values, `m x k`, `n x k`.
    sig: DVector<f64>,
    uu: DMatrix<f64>,
    vv: DMatrix<f64>,
    lin: Option<Part>,
    ang: Option<Part>,
    robot: Arc<str>,
    joint_names: Arc<[String]>,
    nq: usize,
    /// The analysed frame.
    frame: FrameId,
    /// The frame's arm: its supporting one-value joints, base to frame, each
    /// with its column of the Jacobian.
    arm: Vec<(usize, usize)>,
    /// The columns of the Jacobian (entries of v) that can move the frame,
    /// ascending: the analysed matrix is `J[rows, cols]` (`m x n`); the
    /// others are zero and would only add arbitrary null-space directions.
    cols: Vec<usize>,
    /// The model's nv: the rows of the reported joint combinations.
    nv: usize,
}

/// The entries of v that can move `frame`: those of every joint on its
/// support, and a mimic joint's master's.
fn columns_of(model: &Model, frame: FrameId) -> Vec<usize> {
    let mut cols = Vec::new();
    for &j in model.frame_support(frame) {
        let joint = &model.joints[j];
        let owner = joint.mimic.map_or(j, |m| m.master);
        if let Some(start) = model.idx_v(owner) {
            let width = if joint.mimic.is_some() { 1 } else { model.joints[owner].kind.nv() };
            cols.extend(start..start + width);
        }
    }
    cols.sort_unstable();
    cols.dedup();
    cols
}

/// The joints of `frame`'s support that have one value of their own (not
/// the floating or planar base, not ball or mimic joints), base to frame,
/// each with its column (`idx_v`): the arm whose geometry the analysis reads.
fn arm_of(model: &Model, frame: FrameId) -> Vec<(usize, usize)> {
    model
        .frame_support(frame)
        .iter()
        .filter(|&&j| model.joints[j].mimic.is_none() && model.joints[j].kind.is_one_value())
        .filter_map(|&j| model.idx_v(j).map(|c| (j, c)))
        .collect()
}

#[derive(Debug, Clone)]
struct Part {
    /// Indices into the analysed rows.
    idx: Vec<usize>,
    rows: Vec<usize>,
    j: DMatrix<f64>,
    ws: LinalgWorkspace,
}

impl Part {
    fn new(rows: &[usize], pick: impl Fn(usize) -> bool, n: usize) -> Option<Self> {
        let idx: Vec<usize> = (0..rows.len()).filter(|&i| pick(rows[i])).collect();
        if idx.is_empty() {
            return None;
        }
        let part_rows = idx.iter().map(|&i| rows[i]).collect();
        let m = idx.len();
        Some(Self { idx, rows: part_rows, j: DMatrix::zeros(m, n), ws: LinalgWorkspace::new(m, n) })
    }

    fn report(&mut self, jt: &DMatrix<f64>, gram: &GramSvd, rcond: f64) -> Result<PartReport> {
        // a 3-row part of a wide J: its Gram matrix is a block of J J^T
        if let [a, b, c] = self.idx[..] {
            let g = |x: usize, y: usize| gram.row_gram(x, y);
            if let (Some(g00), Some(g11), Some(g22), Some(g01), Some(g02), Some(g12)) =
                (g(a, a), g(b, b), g(c, c), g(a, b), g(a, c), g(b, c))
            {
                // the whole J passed the Gram route's test, so does this block of
                // its rows (interlacing: its condition number is no larger)
                {
                    let s = sym3_singular_values([g00, g11, g22, g01, g02, g12]);
                    let (rank, manipulability, condition_number) = summarise(&s, rcond);
                    return Ok(PartReport {
                        rows: self.rows.clone(),
                        singular_values: s,
                        rank,
                        manipulability,
                        condition_number,
                    });
                }
            }
        }
        for (r, &i) in self.idx.iter().enumerate() {
            self.j.row_mut(r).copy_from(&jt.row(i));
        }
        let s = match gram_singular_values(&self.j, rcond) {
            Some(s) => s,
            None => {
                self.ws.svd(&self.j)?;
                self.ws.singular_values().clone()
            }
        };
        let (rank, manipulability, condition_number) = summarise(&s, rcond);
        Ok(PartReport { rows: self.rows.clone(), singular_values: s, rank, manipulability, condition_number })
    }
}

/// Singular values of a `3 x n` matrix (`n >= 3`) from the eigenvalues of
/// its `3 x 3` Gram matrix, when the Gram route's acceptance test
/// ([`crate::dense::gram`]) passes for the cutoff `rcond`; None otherwise
/// (use the SVD).
fn gram_singular_values(j: &DMatrix<f64>, rcond: f64) -> Option<DVector<f64>> {
    if j.nrows() != 3 || j.ncols() < 3 {
        return None;
    }
    let g = |a: usize, b: usize| j.row(a).dot(&j.row(b));
    let gram = [g(0, 0), g(1, 1), g(2, 2), g(0, 1), g(0, 2), g(1, 2)];
    accepts_sym3(gram, rcond).then(|| sym3_singular_values(gram))
}

/// Square roots of the eigenvalues of the symmetric 3x3 Gram matrix
/// `[a00, a11, a22, a01, a02, a12]`, descending.
fn sym3_singular_values(gram: [f64; 6]) -> DVector<f64> {
    DVector::from_iterator(3, sym3_eigenvalues(gram).iter().map(|&x| x.max(0.0).sqrt()))
}

/// (rank, product, condition number) of descending singular values.
fn summarise(s: &DVector<f64>, rcond: f64) -> (usize, f64, f64) {
    let smax = s.iter().copied().fold(0.0, f64::max);
    let rank = if smax > 0.0 { s.iter().filter(|&&x| x > rcond * smax).count() } else { 0 };
    let manipulability = s.iter().product();
    let cond = match s.iter().copied().reduce(f64::min) {
        Some(smin) if rank == s.len() && smin > 0.0 => smax / smin,
        Some(_) => f64::INFINITY,
        None => 1.0,
    };
    (rank, manipulability, cond)
}

impl Analyzer {
    /// An analyzer of `task` on `model`, with `options`. Samples a few
    /// configurations (fixed seed) to find the task rows the robot can move
    /// and the generic rank, and makes the workspaces. The error says when
    /// the robot can move none of the task's rows. To make analyzers of one
    /// model again and again, [`Analyzer::with_memo`] keeps the sampling.
    pub fn new(model: &Model, task: Task, options: AnalysisOptions) -> Result<Self> {
        Self::with_memo(model, task, options, &StructureCache::default())
    }

    /// [`Analyzer::new`] with the sampled structure taken from `memo` when it
    /// has this task's, and kept there when not. A memo serves one model:
    /// give each model its own (the Python `Model` keeps one).
    pub fn with_memo(model: &Model, task: Task, options: AnalysisOptions, memo: &StructureCache) -> Result<Self> {
        options.check()?;
        if let Some(frame) = options.frame {
            model.check_frame(frame)?;
        }
        let task_rows = task.rows();
        if task_rows.is_empty() {
            return Err(Error::invalid("task", "it selects no rows of [vx, vy, vz, wx, wy, wz]"));
        }
        if model.nv() == 0 {
            return Err(Error::invalid("model", "it has no joints, so there is no Jacobian to analyse"));
        }
        let frame = options.frame.unwrap_or(model.tip());
        if columns_of(model, frame).is_empty() {
            return Err(Error::invalid(
                "frame",
                format!(
                    "no joint moves '{}' (it is fixed to the base), so there is no Jacobian to analyse; choose a \
                     frame on a moving link",
                    model.frames()[frame.index()].name
                ),
            ));
        }
        // the memo keeps the tip's structure; another frame's is sampled anew
        let (rows, generic_rank) = if frame == model.tip() {
            memo.get_or_compute(task.mask(), || Self::structure(model, task, frame, &task_rows))?
        } else {
            Self::structure(model, task, frame, &task_rows)?
        };
        Ok(Self::with_structure(model, task, options, task_rows, rows, generic_rank))
    }

    /// The task rows `model` can move (zero rows at every sampled
    /// configuration dropped) and the generic rank.
    fn structure(model: &Model, task: Task, frame: FrameId, task_rows: &[usize]) -> Result<(Vec<usize>, usize)> {
        let nq = model.nq();
        let cols = columns_of(model, frame);
        let n = cols.len();
        let mut data = model.data();
        let mut samples = model.random_configurations(GENERIC_SAMPLES, GENERIC_SEED)?;
        samples.extend(model.neutral());
        let mut row_max = [0.0_f64; 6];
        let mut jacobians = Vec::with_capacity(GENERIC_SAMPLES + 1);
        for q in samples.chunks(nq) {
            let j = model.frame_jacobian(&mut data, q, frame, Reference::World)?;
            for (r, m) in row_max.iter_mut().enumerate() {
                *m = j.row(r).iter().fold(*m, |a, &x| a.max(x.abs()));
            }
            jacobians.push(j.select_columns(&cols));
        }
        let overall = row_max.iter().copied().fold(0.0, f64::max);
        let rows: Vec<usize> =
            task_rows.iter().copied().filter(|&r| row_max.get(r).copied().unwrap_or(0.0) > 1e-12 * overall).collect();
        if rows.is_empty() {
            let names: Vec<&str> = task_rows.iter().filter_map(|&r| ROW_NAMES.get(r).copied()).collect();
            return Err(Error::invalid(
                "task",
                format!(
                    "{} cannot move {} in any row of the task {} ([{}] are zero at every configuration); choose other rows",
                    model.name(),
                    if frame == model.tip() {
                        "its tip".to_string()
                    } else {
                        format!("'{}'", model.frames()[frame.index()].name)
                    },
                    task.label(),
                    names.join(", ")
                ),
            ));
        }
        let m = rows.len();
        let mut jt = DMatrix::zeros(m, n);
        let mut ws = LinalgWorkspace::new(m, n);
        let mut generic_rank = 0;
        for j in &jacobians {
            for (i, &r) in rows.iter().enumerate() {
                jt.row_mut(i).copy_from(&j.row(r));
            }
            ws.svd(&jt)?;
            let (rank, _, _) = summarise(ws.singular_values(), 1e-8);
            generic_rank = generic_rank.max(rank);
        }
        Ok((rows, generic_rank))
    }

    fn with_structure(
        model: &Model,
        task: Task,
        options: AnalysisOptions,
        task_rows: Vec<usize>,
        rows: Vec<usize>,
        generic_rank: usize,
    ) -> Self {
        let frame = options.frame.unwrap_or(model.tip());
        let cols = columns_of(model, frame);
        let (n, nq) = (cols.len(), model.nq());
        let row_in_task = rows.iter().filter_map(|r| task_rows.iter().position(|t| t == r)).collect();
        let m = rows.len();
        let (jt, ws) = (DMatrix::zeros(m, n), LinalgWorkspace::new(m, n));
        let k = m.min(n);
        let (gram, sig, uu, vv) = (GramSvd::new(m, n), DVector::zeros(k), DMatrix::zeros(m, k), DMatrix::zeros(n, k));
        let lin = Part::new(&rows, |r| r < 3, n);
        let ang = Part::new(&rows, |r| r >= 3, n);
        Self {
            task,
            options,
            rows,
            task_rows,
            row_in_task,
            generic_rank,
            jt,
            ws,
            gram,
            sig,
            uu,
            vv,
            lin,
            ang,
            robot: Arc::from(model.name()),
            joint_names: Arc::from(model.velocity_names()),
            nq,
            frame,
            arm: arm_of(model, frame),
            cols,
            nv: model.nv(),
        }
    }

    /// The task.
    pub fn task(&self) -> Task {
        self.task
    }

    /// The rank of the task Jacobian at a generic configuration.
    pub fn generic_rank(&self) -> usize {
        self.generic_rank
    }

    /// The analysed rows (the task rows the robot can move).
    pub fn rows(&self) -> &[usize] {
        &self.rows
    }

    /// Loads `J_t(q)` into the workspace and decomposes it; `data` then holds
    /// the joint poses at `q`.
    fn decompose(&mut self, model: &Model, data: &mut Data, q: &[f64]) -> Result<()> {
        self.task_jacobian(model, data, q)?;
        self.ws.svd(&self.jt)
    }

    /// The smallest singular value of the task Jacobian at `q` among the
    /// first `generic rank` ones, with its singular vectors (analysed rows,
    /// joints); used by the search.
    pub(crate) fn weakest(
        &mut self,
        model: &Model,
        data: &mut Data,
        q: &[f64],
    ) -> Result<(f64, f64, DVector<f64>, DVector<f64>)> {
        self.decompose(model, data, q)?;
        let i = self.generic_rank.max(1) - 1;
        let s = self.ws.singular_values();
        let smax = s.iter().copied().fold(0.0, f64::max);
        let sigma = s.get(i).copied().unwrap_or(0.0);
        let mut u = self.ws.left_singular_vectors().clone();
        let mut v = self.ws.right_singular_vectors().clone();
        complete_orthonormal(&mut u);
        complete_orthonormal(&mut v);
        Ok((sigma, smax, u.column(i).into_owned(), v.column(i).into_owned()))
    }

    /// The task Jacobian rows at `q` (analysed rows x n), as `DMatrix`.
    /// Errors when `model` is not the one the analyzer was made for.
    pub(crate) fn task_jacobian(&mut self, model: &Model, data: &mut Data, q: &[f64]) -> Result<&DMatrix<f64>> {
        if model.nq() != self.nq || model.name() != &*self.robot {
            return Err(Error::invalid(
                "model",
                format!(
                    "this analyzer was made for {} ({} joints); make one for {}",
                    self.robot,
                    self.nq,
                    model.name()
                ),
            ));
        }
        let j = model.frame_jacobian(data, q, self.frame, Reference::World)?;
        for (i, &r) in self.rows.iter().enumerate() {
            for (c, &col) in self.cols.iter().enumerate() {
                self.jt[(i, c)] = j[(r, col)];
            }
        }
        Ok(&self.jt)
    }

    /// Decomposes `J_t(q)` into `sig`, `uu`, `vv`: through the Gram matrix
    /// when well conditioned, else the one-sided Jacobi SVD (completed to
    /// orthonormal singular vectors).
    fn decompose_report(&mut self, model: &Model, data: &mut Data, q: &[f64]) -> Result<()> {
        self.task_jacobian(model, data, q)?;
        if self.gram.svd(&self.jt, self.options.rcond, &mut self.sig, &mut self.uu, &mut self.vv, self.options.near) {
            return Ok(());
        }
        self.ws.svd(&self.jt)?;
        self.sig.copy_from(self.ws.singular_values());
        self.uu.copy_from(self.ws.left_singular_vectors());
        self.vv.copy_from(self.ws.right_singular_vectors());
        complete_orthonormal(&mut self.uu);
        complete_orthonormal(&mut self.vv);
        Ok(())
    }

    /// Analyses the task Jacobian of `model` at `q` (nq values, rad or m).
    pub fn analyze(&mut self, model: &Model, data: &mut Data, q: &[f64]) -> Result<Report> {
        self.decompose_report(model, data, q)?;
        let m_task = self.task_rows.len();
        let rcond = self.options.rcond;
        let s = self.sig.clone();
        let k = s.len();
        let (rank, manipulability, condition_number) = summarise(&s, rcond);
        let smax = s.iter().copied().fold(0.0, f64::max);
        let (u, v) = (&self.uu, &self.vv);

        // axes in the task's rows
        let mut axes = DMatrix::zeros(m_task, k);
        for (i, &t) in self.row_in_task.iter().enumerate() {
            for c in 0..k {
                axes[(t, c)] = u[(i, c)];
            }
        }
        let velocity_ellipsoid = Ellipsoid { axes: axes.clone(), lengths: s.clone() };
        let force_ellipsoid =
            Ellipsoid { axes: axes.clone(), lengths: s.map(|x| if x > 0.0 { 1.0 / x } else { f64::INFINITY }) };

        let g = self.generic_rank.min(k);
        let lost: Vec<usize> = (0..g).rev().filter(|&i| smax == 0.0 || s[i] <= self.options.near * smax).collect();
        let d = lost.len();
        let mut lost_directions = DMatrix::zeros(m_task, d);
        let mut dependent_joints = DMatrix::zeros(self.nv, d);
        let mut lost_singular_values = DVector::zeros(d);
        for (c, &i) in lost.iter().enumerate() {
            lost_directions.column_mut(c).copy_from(&axes.column(i));
            for (r, &col) in self.cols.iter().enumerate() {
                dependent_joints[(col, c)] = v[(r, i)];
            }
            lost_singular_values[c] = s[i];
        }

        let translational = match self.lin.as_mut() {
            Some(p) => Some(p.report(&self.jt, &self.gram, rcond)?),
            None => None,
        };
        let rotational = match self.ang.as_mut() {
            Some(p) => Some(p.report(&self.jt, &self.gram, rcond)?),
            None => None,
        };

        let geo = geometry(model, data, self.frame, &self.arm);
        let aligned =
            if d == 0 { Vec::new() } else { aligned_axes(model, data, &dependent_joints, geo.size, &self.arm) };
        let (kind, posture, reach_angle) = if d == 0 {
            (SingularityKind::Regular, None, None)
        } else if !aligned.is_empty() {
            // joint axes lined up: redundant degrees of freedom
            (SingularityKind::Internal, None, None)
        } else {
            let uv = linear_part(&self.task_rows, &lost_directions.column(0).into_owned());
            classify(data, &geo, &uv, &self.arm)
        };
        let name = if d == 0 {
            None
        } else {
            let uv = linear_part(&self.task_rows, &lost_directions.column(0).into_owned());
            recognise(&self.arm, kind, &aligned, &geo, &uv)
        };

        Ok(Report {
            q: DVector::from_column_slice(q),
            task: self.task,
            rows: self.rows.clone(),
            singular_values: s,
            rank,
            generic_rank: self.generic_rank,
            manipulability,
            condition_number,
            translational,
            rotational,
            velocity_ellipsoid,
            force_ellipsoid,
            lost_directions,
            lost_singular_values,
            dependent_joints,
            singular: rank < self.generic_rank,
            near_singular: d > 0,
            kind,
            posture,
            name,
            aligned,
            options: self.options,
            robot: self.robot.clone(),
            joint_names: self.joint_names.clone(),
            reach_angle,
        })
    }
}

impl Report {
    /// Angle (rad) between the most-lost translation and the arm's reach,
    /// the quantity of the boundary test, when both are defined.
    pub fn reach_angle(&self) -> Option<f64> {
        self.reach_angle
    }
}

impl Model {
    /// Singularity analysis of `task` at `q` (nq values), with the default
    /// thresholds (see [`crate::analysis`]). Makes an [`Analyzer`] (its
    /// workspaces; the sampling of the rows and generic rank happens once per
    /// robot and task); to analyse many poses, make one [`Analyzer`] and call
    /// [`Analyzer::analyze`], which allocates only the report.
    pub fn analyze(&self, data: &mut Data, q: &[f64], task: Task) -> Result<Report> {
        self.check_configuration(q)?;
        Analyzer::new(self, task, AnalysisOptions::default())?.analyze(self, data, q)
    }

    /// [`Model::analyze`] of each row of a row-major `(N, nq)` batch, spread
    /// over the cores; one report per configuration, in order.
    pub fn analyze_batch(&self, qs: &[f64], task: Task, options: AnalysisOptions) -> Result<Vec<Report>> {
        let count = self.check_batch(qs)?;
        let analyzer = Analyzer::new(self, task, options)?;
        let nq = self.nq();
        if count < 64 {
            let mut a = analyzer;
            let mut data = self.data();
            return qs.chunks(nq).map(|q| a.analyze(self, &mut data, q)).collect();
        }
        qs.par_chunks(nq)
            .with_min_len(BATCH_BLOCK)
            .map_init(|| (analyzer.clone(), self.data()), |(a, data), q| a.analyze(self, data, q))
            .collect()
    }
}
