//! The shape of a model's kinematic tree: each joint's parent and the
//! joints that support it (the path from the base to it).
//!
//! Joints are stored in topological order: a joint's parent comes before
//! it (`parent(i) < i`), so one pass in index order meets every parent
//! before its children. A serial chain is the tree where joint `i` hangs
//! from joint `i - 1`.

use crate::error::{Error, Result};

/// Parents and supports of the joints of a [`crate::Model`].
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub(crate) struct Topology {
    /// The joint each joint hangs from; `None` for the joints on the base.
    parents: Vec<Option<usize>>,
    /// Every joint's support, ascending, concatenated: joint `i`'s is
    /// `support[start[i]..start[i + 1]]`.
    support: Vec<usize>,
    start: Vec<usize>,
    /// True when joint `i` hangs from joint `i - 1` for every `i`.
    chain: bool,
}

impl Topology {
    /// The topology of `parents`, which must be in topological order.
    pub(crate) fn new(parents: Vec<Option<usize>>) -> Result<Self> {
        let mut support = Vec::new();
        let mut start = Vec::with_capacity(parents.len() + 1);
        start.push(0);
        for (i, p) in parents.iter().enumerate() {
            match *p {
                Some(p) if p >= i => {
                    return Err(Error::invalid(
                        "joint parents",
                        format!(
                            "joint {} hangs from joint {}; joints must come after their parent (topological order)",
                            i + 1,
                            p + 1
                        ),
                    ))
                }
                Some(p) => support.extend_from_within(start[p]..start[p + 1]),
                None => {}
            }
            support.push(i);
            start.push(support.len());
        }
        let chain = parents.iter().enumerate().all(|(i, p)| *p == i.checked_sub(1));
        Ok(Self { parents, support, start, chain })
    }

    /// The topology of a serial chain of `n` joints.
    pub(crate) fn chain(n: usize) -> Self {
        let parents = (0..n).map(|i| i.checked_sub(1)).collect();
        // A chain is always in topological order.
        Self::new(parents).unwrap_or_default()
    }

    /// The joint `joint` hangs from (`None`: the base).
    #[inline(always)]
    pub(crate) fn parent(&self, joint: usize) -> Option<usize> {
        self.parents.get(joint).copied().flatten()
    }

    /// Every joint's parent, in joint order.
    pub(crate) fn parents(&self) -> &[Option<usize>] {
        &self.parents
    }

    /// The joints from the base to `joint`, ascending, `joint` last.
    #[inline(always)]
    pub(crate) fn support(&self, joint: usize) -> &[usize] {
        match (self.start.get(joint), self.start.get(joint + 1)) {
            (Some(&a), Some(&b)) => &self.support[a..b],
            _ => &[],
        }
    }

    /// True for a serial chain (joint `i` hangs from joint `i - 1`).
    #[inline(always)]
    pub(crate) fn is_chain(&self) -> bool {
        self.chain
    }
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use super::*;

    #[test]
    fn supports_of_a_branching_tree() {
        // 0 -> 1 -> 2, 0 -> 3, base -> 4 -> 5
        let t = Topology::new(vec![None, Some(0), Some(1), Some(0), None, Some(4)]).unwrap();
        assert_eq!(t.support(2), &[0, 1, 2]);
        assert_eq!(t.support(3), &[0, 3]);
        assert_eq!(t.support(5), &[4, 5]);
        assert_eq!(t.parent(3), Some(0));
        assert!(!t.is_chain());
        assert!(Topology::chain(4).is_chain());
        assert_eq!(Topology::chain(4).support(3), &[0, 1, 2, 3]);
    }

    #[test]
    fn a_parent_after_its_child_is_refused() {
        let err = Topology::new(vec![None, Some(2), None]).unwrap_err();
        assert!(err.to_string().contains("topological order"), "{err}");
    }
}
