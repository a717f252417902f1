//! Where each joint's values sit in the configuration `q` and the velocity
//! `v` (Pinocchio's `idx_q`/`idx_v`).

use super::Joint;
use crate::error::{Error, Result};

/// Offsets of each joint in `q` and `v`, and their sizes.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub(crate) struct Layout {
    /// First entry of each joint in `q` (a mimic joint: its master's).
    pub idx_q: Vec<usize>,
    /// First entry of each joint in `v` (a mimic joint: its master's).
    pub idx_v: Vec<usize>,
    pub nq: usize,
    pub nv: usize,
    /// Every joint has one value of its own at `q[i]`, `v[i]` (no mimic, no
    /// base joint): the layout of a serial arm, which the fast paths take.
    pub simple: bool,
}

impl Layout {
    /// The layout of `joints` in order; mimic joints take no entry.
    pub(crate) fn new(joints: &[Joint]) -> Result<Self> {
        let (mut nq, mut nv) = (0, 0);
        let mut idx_q = Vec::with_capacity(joints.len());
        let mut idx_v = Vec::with_capacity(joints.len());
        for j in joints {
            idx_q.push(nq);
            idx_v.push(nv);
            if j.mimic.is_none() {
                nq += j.kind.nq();
                nv += j.kind.nv();
            }
        }
        for (i, j) in joints.iter().enumerate() {
            let Some(m) = j.mimic else { continue };
            let master = joints.get(m.master).filter(|k| k.mimic.is_none() && k.kind.is_one_value());
            if master.is_none() || !j.kind.is_one_value() || !(m.multiplier.is_finite() && m.offset.is_finite()) {
                return Err(Error::invalid(
                    "mimic joint",
                    format!(
                        "joint '{}' mimics joint {} with multiplier {} and offset {}; a mimic joint and its master \
                         are one-value joints, the master mimics no other, and both numbers are finite",
                        j.name,
                        m.master + 1,
                        m.multiplier,
                        m.offset
                    ),
                ));
            }
            idx_q[i] = idx_q[m.master];
            idx_v[i] = idx_v[m.master];
        }
        let simple = joints.iter().all(|j| j.mimic.is_none() && j.kind.is_one_value());
        Ok(Self { idx_q, idx_v, nq, nv, simple })
    }
}
