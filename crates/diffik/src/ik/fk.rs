//! Forward kinematics along the search, with the joints' sines and cosines
//! carried from one iterate to the next.
//!
//! An iterate differs from the last accepted one by a step `d` that is
//! usually short, so `sin(q + d)` and `cos(q + d)` follow from `sin q`,
//! `cos q` by the angle-sum formulas, with `sin d` and `cos d` from their
//! Taylor series (truncation below 1e-17 for `|d| <= 0.5`): a few multiplies
//! instead of a call to `sin_cos`, which is most of the cost of forward
//! kinematics. Longer steps, wraps and every [`RESYNC`]-th update use
//! `sin_cos` itself, so rounding cannot build up over a long attempt. The
//! poses are then the products of [`Model::fk`], in the same order.

use crate::kinematics::chain_poses;
use crate::{Data, Model};

/// Longest step (rad) updated through the series.
const SERIES_MAX: f64 = 0.5;

/// Updates through the series before the sines and cosines are computed
/// afresh (each update adds a few ulps of rounding).
pub(crate) const RESYNC: u32 = 16;

/// Sines and cosines of one configuration and the number of series updates
/// since they were last computed with `sin_cos`.
#[derive(Debug, Clone)]
pub(crate) struct Trig {
    pub sc: Vec<(f64, f64)>,
    pub age: u32,
}

impl Trig {
    pub fn new(n: usize) -> Self {
        Self { sc: vec![(0.0, 1.0); n], age: 0 }
    }

    /// `(sin q_i, cos q_i)` of the angular joints, computed afresh.
    #[inline]
    pub fn exact(&mut self, model: &Model, q: &[f64], count: usize) {
        let n = count.min(self.sc.len()).min(model.joints.len()).min(q.len());
        let (sc, joints, q) = (&mut self.sc[..n], &model.joints[..n], &q[..n]);
        for i in 0..n {
            if joints[i].kind.is_angular() {
                sc[i] = q[i].sin_cos();
            }
        }
        self.age = 0;
    }

    /// The sines and cosines of `q_new` from `from`, those of `q`.
    #[inline]
    pub fn step(&mut self, model: &Model, from: &Trig, q: &[f64], q_new: &[f64], count: usize) {
        if from.age >= RESYNC {
            return self.exact(model, q_new, count);
        }
        let n = count.min(self.sc.len()).min(from.sc.len()).min(model.joints.len()).min(q.len()).min(q_new.len());
        let (sc, old, joints) = (&mut self.sc[..n], &from.sc[..n], &model.joints[..n]);
        let (q, q_new) = (&q[..n], &q_new[..n]);
        for i in 0..n {
            if joints[i].kind.is_angular() {
                let (s, c) = old[i];
                let d = q_new[i] - q[i];
                sc[i] = if d.abs() <= SERIES_MAX {
                    let (sd, cd) = small_sin_cos(d);
                    (s * cd + c * sd, c * cd - s * sd)
                } else {
                    q_new[i].sin_cos()
                };
            }
        }
        self.age = from.age + 1;
    }
}

/// `(sin d, cos d)` for `|d| <= 0.5` by their Taylor series to `d^13` and
/// `d^14` (the first omitted terms are below 2.4e-17 and 1e-18 there).
#[inline(always)]
fn small_sin_cos(d: f64) -> (f64, f64) {
    let x = d * d;
    let s = d
        * (1.0
            + x * (-1.0 / 6.0
                + x * (1.0 / 120.0
                    + x * (-1.0 / 5040.0
                        + x * (1.0 / 362_880.0 + x * (-1.0 / 39_916_800.0 + x * (1.0 / 6_227_020_800.0)))))));
    let c = 1.0
        + x * (-0.5
            + x * (1.0 / 24.0
                + x * (-1.0 / 720.0
                    + x * (1.0 / 40_320.0
                        + x * (-1.0 / 3_628_800.0 + x * (1.0 / 479_001_600.0 + x * (-1.0 / 87_178_291_200.0)))))));
    (s, c)
}

/// The world poses of the first `count` joints at `q` into `data`, as
/// `Model::fk` computes them, from the sines and cosines in `trig`.
#[inline]
pub(crate) fn joint_poses(model: &Model, data: &mut Data, q: &[f64], trig: &Trig, count: usize) {
    chain_poses(model, &mut data.joint_poses, q, &trig.sc, count);
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

    use super::*;
    use crate::robots;

    #[test]
    fn series_matches_sin_cos() {
        for k in -100..=100 {
            let d = 0.005 * k as f64;
            let (s, c) = small_sin_cos(d);
            // Within rounding: an ulp of 1 is 1.1e-16.
            assert!((s - d.sin()).abs() < 2.5e-16 && (c - d.cos()).abs() < 2.5e-16, "{d}");
        }
    }

    #[test]
    fn carried_poses_match_forward_kinematics() {
        let model = robots::panda().unwrap();
        let n = model.nq();
        let mut data = model.data();
        let mut reference = model.data();
        let qs = model.random_configurations(40, 3).unwrap();
        let mut q = qs[..n].to_vec();
        let (mut a, mut b) = (Trig::new(n), Trig::new(n));
        a.exact(&model, &q, n);
        for (k, target) in qs.chunks(n).enumerate().skip(1) {
            // Short steps towards each configuration in turn, and some long ones.
            let f = if k % 5 == 0 { 1.0 } else { 0.05 };
            let q_new: Vec<f64> = q.iter().zip(target).map(|(x, y)| x + f * (y - x)).collect();
            b.step(&model, &a, &q, &q_new, n);
            std::mem::swap(&mut a, &mut b);
            q = q_new;
            joint_poses(&model, &mut data, &q, &a, n);
            model.forward_kinematics(&mut reference, &q).unwrap();
            for (p, r) in data.joint_poses.iter().zip(&reference.joint_poses) {
                assert!((p.translation - r.translation).amax() < 1e-14);
                assert!((p.rotation - r.rotation).amax() < 1e-14);
            }
        }
    }
}
