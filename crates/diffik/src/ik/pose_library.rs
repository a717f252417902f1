//! Configurations drawn once within the limits and the pose each gives one
//! frame (a named frame, or a joint's own), bucketed by position on a grid:
//! which known configurations put that frame nearest a given pose? IK's restarts start from them
//! ([`crate::ik`]). [`PoseLibraries`] builds each library on first use and
//! keeps it, beside the model it was made for (an [`super::IkSolver`] keeps
//! one, and so does the Python `Model`); the draws are fixed, so every solve
//! sees the same library whichever thread built it.

use std::sync::{Arc, Mutex};

use nalgebra::{Rotation3, UnitQuaternion};

use crate::error::{Error, Result};
use crate::model::FrameId;
use crate::spatial::SE3;
use crate::Model;

/// Configurations in a library. With 4096 the IK iterations per solve
/// (Panda, UR5; random and mid-limit starts) are within 2 % of those with
/// 16,384, at a quarter of the build time (about 1 ms) and memory:
/// 4096 x (4 nq + 28) bytes, 229 KB for seven joints.
pub(crate) const POSE_LIBRARY_SIZE: usize = 4096;

/// Joint poses a library may compute in all: a chain of more than 64
/// joints gets fewer entries, so that building stays a few milliseconds
/// however long the chain.
const POSE_LIBRARY_WORK: usize = 1 << 18;

/// Entries per grid cell, on average over the box that holds the library's
/// positions: a query scores the 27 cells around the target (on the Panda
/// about a hundred entries).
const PER_CELL: f64 = 2.0;

/// Seed of the library's draws.
const LIBRARY_SEED: u64 = 0x5EED_F11B;

/// Whose poses a library holds.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum PosesOf {
    /// A frame of the model.
    Frame(FrameId),
    /// Joint `i`'s own frame (after its motion; the one `Data` holds).
    Joint(usize),
}

impl PosesOf {
    /// The joints that move these poses; an error for a frame or joint the
    /// model does not have.
    fn moving(self, model: &Model) -> Result<usize> {
        let nq = model.nq();
        match self {
            Self::Frame(frame) => {
                model.check_frame(frame)?;
                Ok(model.joints_moving(frame))
            }
            Self::Joint(j) if j < nq => Ok(j + 1),
            Self::Joint(j) => Err(Error::invalid("joint", format!("{j} is not a joint of this {nq}-joint model"))),
        }
    }
}

/// Configurations and the poses they give one frame, in grid-cell order.
#[derive(Debug)]
pub(crate) struct PoseLibrary {
    nq: usize,
    /// Configurations, `(count, nq)` row-major (f32: a start needs no more).
    q: Vec<f32>,
    /// The entries' poses by component, `(7, count)`: component `c` of
    /// entry `i` at `c * count + i`; the components are the position (m),
    /// then the rotation's unit quaternion `(w, x, y, z)`. By component so
    /// that a query's scores are one vectorised loop.
    cols: Vec<f32>,
    count: usize,
    /// Lowest corner of the grid's box (m).
    origin: [f64; 3],
    /// Inverse cell size per axis (1/m; 0 on an axis the positions do not span).
    inv_h: [f64; 3],
    /// Cells per axis.
    dims: [usize; 3],
    /// Entries of cell `c` (index `(ix * ny + iy) * nz + iz`): `cell_start[c]..cell_start[c + 1]`.
    cell_start: Vec<u32>,
}

impl PoseLibrary {
    /// `count` configurations of `model` drawn uniformly within its limits
    /// and the base-frame pose of `of` at each. A library whose positions
    /// are not all finite (unbounded prismatic travel) is empty: its queries
    /// find nothing.
    pub(crate) fn build(model: &Model, of: PosesOf, count: usize) -> Result<Self> {
        let nq = model.nq();
        let moving = of.moving(model)?;
        let oom = || Error::OutOfMemory {
            what: "IK's pose library".to_string(),
            count: count as u128,
            item_bytes: (4 * nq + 28) as u128,
        };
        let mut q: Vec<f32> = Vec::new();
        q.try_reserve_exact(count.checked_mul(nq).ok_or_else(oom)?).map_err(|_| oom())?;
        let mut poses: Vec<[f32; 7]> = Vec::new();
        poses.try_reserve_exact(count).map_err(|_| oom())?;
        let mut data = model.data();
        let mut draws = model.random_draws(LIBRARY_SEED);
        let mut finite = true;
        for _ in 0..count {
            let c = draws.next_configuration();
            model.fk_joints(&mut data, c, moving);
            let pose = pose_entry(&match of {
                PosesOf::Frame(frame) => model.frame_pose_unchecked(&data, frame),
                PosesOf::Joint(j) => data.joint_poses[j],
            });
            finite &= pose.iter().all(|v| v.is_finite());
            q.extend(c.iter().map(|&v| v as f32));
            poses.push(pose);
        }
        if !finite || count == 0 {
            return Ok(Self::empty(nq));
        }
        Ok(Self::bucketed(nq, q, poses))
    }

    fn empty(nq: usize) -> Self {
        Self {
            nq,
            q: Vec::new(),
            cols: Vec::new(),
            count: 0,
            origin: [0.0; 3],
            inv_h: [0.0; 3],
            dims: [1; 3],
            cell_start: vec![0, 0],
        }
    }

    /// The entries sorted into the cells of a grid over their positions.
    fn bucketed(nq: usize, q: Vec<f32>, poses: Vec<[f32; 7]>) -> Self {
        let count = poses.len();
        let mut lo = [f64::INFINITY; 3];
        let mut hi = [f64::NEG_INFINITY; 3];
        for p in &poses {
            for a in 0..3 {
                lo[a] = lo[a].min(f64::from(p[a]));
                hi[a] = hi[a].max(f64::from(p[a]));
            }
        }
        let extent: Vec<f64> = (0..3).map(|a| hi[a] - lo[a]).collect();
        let largest = extent.iter().fold(0.0_f64, |m, &e| m.max(e));
        // Cells of one size h on the axes the positions span, about
        // count / PER_CELL of them over the box.
        let spanned: Vec<usize> = (0..3).filter(|&a| extent[a] > 1e-9 * largest).collect();
        let volume: f64 = spanned.iter().map(|&a| extent[a]).product();
        let mut h = if spanned.is_empty() || volume.is_nan() || volume <= 0.0 {
            f64::INFINITY
        } else {
            (volume * PER_CELL / count as f64).powf(1.0 / spanned.len() as f64)
        };
        let cells_along = |h: f64, a: usize| {
            let n = (extent[a] / h).floor();
            if n.is_finite() && n >= 0.0 {
                n.min(count as f64) as usize + 1
            } else {
                1
            }
        };
        // Axes shorter than a cell (a nearly flat set of positions) would
        // leave the others too many cells: coarser until there are at most
        // 4 count.
        while h.is_finite() && spanned.iter().map(|&a| cells_along(h, a)).product::<usize>() > 4 * count {
            h *= 1.5;
        }
        let mut dims = [1usize; 3];
        let mut inv_h = [0.0; 3];
        for &a in &spanned {
            dims[a] = cells_along(h, a);
            if h.is_finite() && h > 0.0 {
                inv_h[a] = 1.0 / h;
            }
        }
        let cells = dims[0] * dims[1] * dims[2];
        let origin = lo;
        let mut library =
            Self { nq, q: Vec::new(), cols: Vec::new(), count: 0, origin, inv_h, dims, cell_start: Vec::new() };
        // Counting sort of the entries by cell.
        let cell_of: Vec<usize> = poses.iter().map(|p| library.cell([p[0].into(), p[1].into(), p[2].into()])).collect();
        let mut start = vec![0u32; cells + 1];
        for &c in &cell_of {
            start[c + 1] += 1;
        }
        for c in 0..cells {
            start[c + 1] += start[c];
        }
        let mut next = start.clone();
        let mut order = vec![0usize; count];
        for (i, &c) in cell_of.iter().enumerate() {
            order[next[c] as usize] = i;
            next[c] += 1;
        }
        library.q = order.iter().flat_map(|&i| q[i * nq..(i + 1) * nq].iter().copied()).collect();
        let (poses, order) = (&poses, &order);
        library.cols = (0..7).flat_map(|c| order.iter().map(move |&i| poses[i][c])).collect();
        library.count = count;
        library.cell_start = start;
        library
    }

    /// Number of entries.
    #[cfg(test)]
    pub(crate) fn len(&self) -> usize {
        self.count
    }

    /// Entry `i`'s pose components.
    #[cfg(test)]
    fn pose(&self, i: usize) -> [f32; 7] {
        std::array::from_fn(|c| self.cols[c * self.count + i])
    }

    /// Entry `i`'s configuration, into `out` (`nq` values).
    pub(crate) fn configuration(&self, i: usize, out: &mut [f64]) {
        for (o, &v) in out.iter_mut().zip(&self.q[i * self.nq..(i + 1) * self.nq]) {
            *o = f64::from(v);
        }
    }

    /// The cell holding `p` (positions outside the box go to its nearest cell).
    fn cell(&self, p: [f64; 3]) -> usize {
        let i = self.cell_coordinates(p);
        (i[0] * self.dims[1] + i[1]) * self.dims[2] + i[2]
    }

    fn cell_coordinates(&self, p: [f64; 3]) -> [usize; 3] {
        std::array::from_fn(|a| {
            let u = (p[a] - self.origin[a]) * self.inv_h[a];
            // NaN and negative go to 0; `as` saturates.
            (u.max(0.0) as usize).min(self.dims[a] - 1)
        })
    }

    /// The scores of the entries in the 27 cells around the target's, as
    /// `(score, entry)` into `out`: `|p - p_t|^2 + rotation_weight (3 -
    /// trace(R^T R_t))`, which is `|dp|^2 + rotation_weight theta^2` for
    /// small angles `theta` (`3 - trace = 4 (1 - <u, u_t>^2)` for the unit
    /// quaternions `u`, `u_t`). Unsorted: a caller that wants the best few
    /// takes them one by one ([`take_best`]).
    pub(crate) fn candidates(&self, target: &SE3, rotation_weight: f64, out: &mut Vec<(f32, u32)>) {
        out.clear();
        if self.count == 0 {
            return;
        }
        let t = pose_entry(target);
        let w = 4.0 * rotation_weight as f32;
        let c = self.cell_coordinates([target.translation.x, target.translation.y, target.translation.z]);
        let range = |a: usize| c[a].saturating_sub(1)..(c[a] + 2).min(self.dims[a]);
        let mut scores = [0.0f32; SCORE_BLOCK];
        for ix in range(0) {
            for iy in range(1) {
                // Cells (ix, iy, iz) for consecutive iz hold consecutive entries.
                let row = (ix * self.dims[1] + iy) * self.dims[2];
                let z = range(2);
                let (from, to) = (self.cell_start[row + z.start] as usize, self.cell_start[row + z.end] as usize);
                for block in (from..to).step_by(SCORE_BLOCK) {
                    let len = (to - block).min(SCORE_BLOCK);
                    self.score_block(block, &t, w, &mut scores[..len]);
                    out.extend(scores[..len].iter().enumerate().map(|(i, &s)| (s, (block + i) as u32)));
                }
            }
        }
    }

    /// The scores of entries `from..from + out.len()` against `t`, with `w`
    /// four times the rotation weight.
    #[inline]
    fn score_block(&self, from: usize, t: &[f32; 7], w: f32, out: &mut [f32]) {
        let n = out.len();
        let col = |c: usize| &self.cols[c * self.count + from..c * self.count + from + n];
        let (px, py, pz) = (col(0), col(1), col(2));
        let (uw, ux, uy, uz) = (col(3), col(4), col(5), col(6));
        for i in 0..n {
            let (dx, dy, dz) = (px[i] - t[0], py[i] - t[1], pz[i] - t[2]);
            let dot = uw[i] * t[3] + ux[i] * t[4] + uy[i] * t[5] + uz[i] * t[6];
            out[i] = dx * dx + dy * dy + dz * dz + w * (1.0 - dot * dot);
        }
    }
}

/// Entries scored at a time by a query.
const SCORE_BLOCK: usize = 64;

/// Removes the best (lowest-score) candidate from `candidates` and returns its entry.
pub(crate) fn take_best(candidates: &mut Vec<(f32, u32)>) -> Option<u32> {
    let best = candidates.iter().enumerate().min_by(|a, b| a.1 .0.total_cmp(&b.1 .0))?.0;
    Some(candidates.swap_remove(best).1)
}

/// Position, then the unit quaternion `(w, x, y, z)` of the rotation.
fn pose_entry(t: &SE3) -> [f32; 7] {
    let p = &t.translation;
    let u = UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(t.rotation));
    [p.x as f32, p.y as f32, p.z as f32, u.w as f32, u.i as f32, u.j as f32, u.k as f32]
}

/// The pose libraries of one model, one per frame asked for, built on first
/// use: IK's starts without `q0` and its restarts come from them. Keep one
/// for as long as the model lives and pass it to every solve on that model
/// ([`super::IkSolver::with_libraries`], [`Model::ik_until_with`]), so that
/// each library is built once (about a millisecond); a solve given none
/// builds what it needs and drops it. A memo serves one model: the one
/// whose solves first filled it. A clone starts empty.
#[derive(Default)]
pub struct PoseLibraries(Mutex<Vec<(PosesOf, Arc<PoseLibrary>)>>);

impl PoseLibraries {
    /// The library of `of` for `model`, built on the first call and kept.
    pub(crate) fn get(&self, model: &Model, of: PosesOf) -> Result<Arc<PoseLibrary>> {
        let count = POSE_LIBRARY_SIZE.min(POSE_LIBRARY_WORK / of.moving(model)?.max(1)).max(1);
        self.get_or_build(of, || PoseLibrary::build(model, of, count))
    }

    /// The library of `of`, built by `build` on the first call. Errors
    /// are returned and not kept.
    pub(crate) fn get_or_build(
        &self,
        of: PosesOf,
        build: impl FnOnce() -> Result<PoseLibrary>,
    ) -> Result<Arc<PoseLibrary>> {
        // A thread that panicked while holding the lock left the list as it
        // was (entries are pushed whole).
        let mut built = self.0.lock().unwrap_or_else(|e| e.into_inner());
        if let Some((_, library)) = built.iter().find(|(k, _)| *k == of) {
            return Ok(Arc::clone(library));
        }
        let library = Arc::new(build()?);
        built.push((of, Arc::clone(&library)));
        Ok(library)
    }
}

impl Clone for PoseLibraries {
    fn clone(&self) -> Self {
        Self::default()
    }
}

impl std::fmt::Debug for PoseLibraries {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let known = self.0.lock().map(|l| l.len()).unwrap_or(0);
        write!(f, "PoseLibraries({known} frames)")
    }
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use super::*;
    use crate::robots;

    /// `|dp|^2 + w (3 - trace(R^T R_t))` in f64, from the poses themselves.
    fn distance(a: &SE3, b: &SE3, w: f64) -> f64 {
        (a.translation - b.translation).norm_squared() + w * (3.0 - (a.rotation.transpose() * b.rotation).trace())
    }

    fn entry_pose(model: &Model, lib: &PoseLibrary, i: usize) -> SE3 {
        let mut q = vec![0.0; model.nq()];
        lib.configuration(i, &mut q);
        model.fk(&mut model.data(), &q).unwrap()
    }

    #[test]
    fn every_entry_sits_in_its_cell_and_gives_its_pose() {
        let model = robots::panda().unwrap();
        let lib = PoseLibrary::build(&model, PosesOf::Frame(model.tip()), 2000).unwrap();
        assert_eq!(lib.len(), 2000);
        for c in 0..lib.cell_start.len() - 1 {
            for i in lib.cell_start[c] as usize..lib.cell_start[c + 1] as usize {
                let p = lib.pose(i);
                assert_eq!(lib.cell([p[0].into(), p[1].into(), p[2].into()]), c);
                let t = pose_entry(&entry_pose(&model, &lib, i));
                // the configuration is rounded to f32: about 1e-7 rad per joint
                assert!((0..3).all(|a| (t[a] - p[a]).abs() < 1e-5), "{t:?} {p:?}");
                let dot: f32 = (3..7).map(|a| t[a] * p[a]).sum();
                assert!(dot.abs() > 1.0 - 1e-5, "{t:?} {p:?}");
            }
        }
        assert_eq!(*lib.cell_start.last().unwrap() as usize, 2000);
    }

    #[test]
    fn candidates_are_the_neighbouring_cells_with_their_distances() {
        let model = robots::panda().unwrap();
        let lib = PoseLibrary::build(&model, PosesOf::Frame(model.tip()), 4000).unwrap();
        let mut data = model.data();
        let targets = model.random_configurations(30, 3).unwrap();
        let mut out = Vec::new();
        for q in targets.chunks(7) {
            let target = model.fk(&mut data, q).unwrap();
            lib.candidates(&target, 0.1, &mut out);
            let c = lib.cell_coordinates([target.translation.x, target.translation.y, target.translation.z]);
            let mut expected: Vec<u32> = (0..lib.len() as u32)
                .filter(|&i| {
                    let p = lib.pose(i as usize);
                    let e = lib.cell_coordinates([p[0].into(), p[1].into(), p[2].into()]);
                    (0..3).all(|a| e[a].abs_diff(c[a]) <= 1)
                })
                .collect();
            let mut got: Vec<u32> = out.iter().map(|c| c.1).collect();
            got.sort_unstable();
            expected.sort_unstable();
            assert!(!got.is_empty());
            assert_eq!(got, expected);
            for &(score, i) in &out {
                let d = distance(&entry_pose(&model, &lib, i as usize), &target, 0.1);
                assert!((f64::from(score) - d).abs() < 1e-5 * (1.0 + d), "{score} vs {d}");
            }
        }
    }

    #[test]
    fn take_best_hands_out_the_candidates_in_order() {
        let model = robots::ur5().unwrap();
        let lib = PoseLibrary::build(&model, PosesOf::Frame(model.tip()), 1000).unwrap();
        let mut out = Vec::new();
        for i in (0..1000).step_by(37) {
            // an entry's own pose: it is its own best candidate
            let own = entry_pose(&model, &lib, i);
            lib.candidates(&own, 0.1, &mut out);
            let scores: std::collections::HashMap<u32, f32> = out.iter().map(|c| (c.1, c.0)).collect();
            let first = take_best(&mut out).unwrap();
            assert!(scores[&first] < 1e-5, "entry {i}: {}", scores[&first]);
            let mut last = scores[&first];
            while let Some(next) = take_best(&mut out) {
                assert!(scores[&next] >= last);
                last = scores[&next];
            }
        }
    }

    #[test]
    fn unbounded_positions_give_an_empty_library() {
        use crate::model::{JointKind, Limits, ModelBuilder};
        let mut b = ModelBuilder::new("slide", "r");
        b.joint("x", JointKind::Prismatic, "r", "a", SE3::identity(), [1.0, 0.0, 0.0], Limits::position(-1e300, 1e300))
            .unwrap();
        let model = b.build("a").unwrap();
        let lib = PoseLibrary::build(&model, PosesOf::Frame(model.tip()), 100).unwrap();
        assert_eq!(lib.len(), 0);
        let mut out = vec![(0.0, 7)];
        lib.candidates(&SE3::identity(), 0.1, &mut out);
        assert!(out.is_empty() && take_best(&mut out).is_none());
    }
}
