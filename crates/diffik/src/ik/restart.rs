//! Where the restarts of a search start (and its first attempt, when the
//! caller gave no `q0`): first from the configurations of the model's pose
//! library whose poses are nearest the target, then from random draws that
//! widen from the middle of the ranges to all of them.
//!
//! An attempt that failed mostly ran into a joint limit on its way from a
//! start far from any solution. A start whose pose is already near the
//! target has less of the way to go: on 10,000 random targets each, with
//! the first attempt from a random start / the middle of the ranges,
//! restarts from the library cut the iterations per solve from 15.7 to
//! 13.1 / 14.3 to 11.2 on the Panda, from 13.8 to 11.7 / 14.4 to 12.0 on
//! the UR5 and from 10.3 to 9.5 / 8.7 to 8.4 on the iiwa14, and the 99th
//! percentile from 80 to 58 / 90 to 51 iterations on the Panda.

use std::sync::Arc;

use super::limits::{self, Bound};
use super::options::IkOptions;
use super::pose_library::{take_best, PoseLibraries, PoseLibrary, PosesOf};
use crate::model::{FrameId, Rng};
use crate::spatial::SE3;
use crate::Model;

/// Restarts that start from library entries, the nearest first. On the
/// Panda from random starts (with a 16,384-entry library) one such restart
/// gave 13.6 iterations per solve, three 12.6, ten 12.3 (15.7 without).
const LIBRARY_RESTARTS: usize = 10;

/// The weight of the rotation in the library's distance
/// `|dp|^2 + w theta^2` (m^2, rad^2): on the 2,004 of 4,000 Panda targets
/// whose first attempt (from a random start) failed, a restart from the
/// nearest of 16,384 entries converged in 79.6 % with 0.1, 76.5 % with 1
/// and 57.4 % by position alone.
const ROTATION_WEIGHT: f64 = 0.1;

/// The draws after the library's: draw `k` takes the joints that can block
/// from the middle `k / RESTART_WIDENING` of their ranges, and from the whole
/// range from draw `RESTART_WIDENING` on. Starts in the middle of the ranges
/// converge more often (on the Panda 73 % from the middle quarter against
/// 46 % from anywhere, where the first attempt failed), while the later,
/// uniform draws still reach solutions near a limit.
const RESTART_WIDENING: usize = 4;

/// What the library is asked for a solve: whose poses, what pose of them
/// the target asks for, and the weight of the rotation.
#[derive(Debug, Clone, Copy)]
pub(crate) struct SeedQuery {
    of: PosesOf,
    /// The target of the library's frame is `target * to_library`.
    to_library: SE3,
    rotation_weight: f64,
}

impl SeedQuery {
    /// The query for `frame` under `options`; `None` when no joint moves
    /// the frame or the task does not select the whole position (an
    /// orientation-only task: the library is bucketed by position).
    ///
    /// A full-pose task asks the library of the joint that carries the
    /// frame, for the pose the target gives that joint: its origin depends
    /// on fewer joints than the frame's, and the Panda's solves took 13.1
    /// iterations against 13.3 with the frame's own library (random starts). Without the whole
    /// rotation the target does not fix the joint's pose, and the task asks
    /// the frame's library by position alone.
    pub fn new(model: &Model, frame: FrameId, options: &IkOptions) -> Option<Self> {
        let f = model.frames().get(frame.index())?;
        let joint = f.parent_joint?;
        let w = &options.weights;
        if w[..3].iter().any(|&v| v <= 0.0) {
            return None;
        }
        Some(if w[3..].iter().all(|&v| v > 0.0) {
            Self { of: PosesOf::Joint(joint), to_library: f.offset.inverse(), rotation_weight: ROTATION_WEIGHT }
        } else {
            Self { of: PosesOf::Frame(frame), to_library: SE3::identity(), rotation_weight: 0.0 }
        })
    }
}

/// The model's library, as far as a workspace has asked for it.
enum Library {
    /// Not asked yet (made or fetched at the first restart).
    Unknown,
    /// The library of these poses.
    Ready(PosesOf, Arc<PoseLibrary>),
    /// The library of these poses could not be made (no memory for it): restarts draw.
    Unavailable(PosesOf),
}

impl Library {
    /// Whether this is the answer for the poses of `of`.
    fn is_for(&self, of: PosesOf) -> bool {
        match self {
            Self::Unknown => false,
            Self::Ready(k, _) | Self::Unavailable(k) => *k == of,
        }
    }
}

/// The restarts of one solve after another, kept by a workspace.
pub(crate) struct Restarts {
    /// The model's libraries, which `library` is fetched from.
    libraries: Arc<PoseLibraries>,
    library: Library,
    /// The library's candidates for the current target, `(score, entry)`;
    /// each library restart takes the best left.
    candidates: Vec<(f32, u32)>,
    /// Library starts of the current solve so far.
    taken: usize,
    /// Random draws of the current solve so far.
    draws: usize,
    /// Whether `candidates` are those of the current target.
    found: bool,
}

impl Restarts {
    pub fn new(libraries: Arc<PoseLibraries>) -> Self {
        Self { libraries, library: Library::Unknown, candidates: Vec::new(), taken: 0, draws: 0, found: false }
    }

    /// A new target: its seeds are looked up at its first restart.
    #[inline]
    pub fn reset(&mut self) {
        self.found = false;
        self.taken = 0;
        self.draws = 0;
    }

    /// The start of the next restart for `target` into `q`: the library's
    /// best entry not yet tried, while there are [`LIBRARY_RESTARTS`] of
    /// them, then a widening draw.
    pub fn start(
        &mut self,
        model: &Model,
        query: Option<&SeedQuery>,
        target: &SE3,
        bounds: &[Bound],
        rng: &mut Rng,
        q: &mut [f64],
    ) {
        if self.library_entry(model, query, target, bounds, q) {
            return;
        }
        self.draws += 1;
        let spread = (self.draws as f64 / RESTART_WIDENING as f64).min(1.0);
        limits::sample_within(bounds, rng, spread, q);
    }

    /// The best library entry not yet tried into `q`, while fewer than
    /// [`LIBRARY_RESTARTS`] have been; whether there was one (`q` is
    /// untouched when not, as when the task has no library). Also the start
    /// of a first attempt that has no `q0`.
    pub fn library_entry(
        &mut self,
        model: &Model,
        query: Option<&SeedQuery>,
        target: &SE3,
        bounds: &[Bound],
        q: &mut [f64],
    ) -> bool {
        if !self.found {
            self.found = true;
            self.find(model, query, target);
        }
        let Library::Ready(_, library) = &self.library else { return false };
        if self.taken >= LIBRARY_RESTARTS {
            return false;
        }
        let Some(entry) = take_best(&mut self.candidates) else { return false };
        self.taken += 1;
        library.configuration(entry as usize, q);
        for (v, b) in q.iter_mut().zip(bounds) {
            // The entry was drawn within the limits; its f32 rounding may not be.
            *v = b.project(*v);
        }
        true
    }

    /// The library's candidates for `target` (none without a query or a library).
    fn find(&mut self, model: &Model, query: Option<&SeedQuery>, target: &SE3) {
        self.candidates.clear();
        let Some(query) = query else { return };
        // A workspace serves one model and one solver's options; a query for
        // other poses fetches their library.
        if !self.library.is_for(query.of) {
            self.library = match self.libraries.get(model, query.of) {
                Ok(library) => Library::Ready(query.of, library),
                Err(_) => Library::Unavailable(query.of),
            };
        }
        if let Library::Ready(_, library) = &self.library {
            library.candidates(&target.mul(&query.to_library), query.rotation_weight, &mut self.candidates);
        }
    }
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

    use super::*;
    use crate::ik::IkSolver;
    use crate::robots;

    /// A solve without `q0` whose first attempt converges is the solve from
    /// the library's entry nearest the target given as `q0`.
    #[test]
    fn the_unseeded_first_attempt_is_the_nearest_entrys() {
        let model = robots::panda().unwrap();
        let options = IkOptions::default();
        let query = SeedQuery::new(&model, model.tip(), &options).unwrap();
        let bounds = limits::bounds(&model);
        let mut solver = IkSolver::new(&model, options).unwrap();
        let mut data = model.data();
        let mut first = 0;
        for q in model.random_configurations(60, 41).unwrap().chunks(7) {
            let target = model.fk(&mut data, q).unwrap();
            let unseeded = solver.solve(&target, None).unwrap();
            let mut entry = vec![0.0; 7];
            assert!(Restarts::new(Arc::default()).library_entry(&model, Some(&query), &target, &bounds, &mut entry));
            if unseeded.restarts == 0 {
                let seeded = solver.solve(&target, Some(&entry)).unwrap();
                assert_eq!((seeded.q, seeded.iterations), (unseeded.q, unseeded.iterations));
                first += 1;
            }
        }
        // About four in five converge in their first attempt.
        assert!(first >= 40, "{first} of 60");
    }
}
