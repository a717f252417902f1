//! The memo of what [`Analyzer::new`](super::Analyzer::new) samples: for
//! each task mask, the rows the robot can move and the generic rank. Whoever
//! makes analyzers of one model again and again keeps one beside the model
//! ([`Analyzer::with_memo`](super::Analyzer::with_memo); the Python `Model`
//! does): the model itself stays a plain description, no table is shared
//! between models and nothing is keyed by a hash.

use std::sync::OnceLock;

/// The analysed rows (indices 0..6) and the generic rank of one task.
pub(crate) type Structure = (Vec<usize>, usize);

/// One slot per task mask (six row flags: 64 masks), each filled at most
/// once; for one model. A clone starts empty.
pub struct StructureCache([OnceLock<Structure>; 64]);

impl StructureCache {
    fn slot(mask: [bool; 6]) -> usize {
        mask.iter().enumerate().fold(0, |acc, (i, &b)| acc | (usize::from(b) << i))
    }

    /// The structure of `mask`, computed by `compute` on the first call.
    /// Errors are returned and not kept.
    pub(crate) fn get_or_compute<E>(
        &self,
        mask: [bool; 6],
        compute: impl FnOnce() -> Result<Structure, E>,
    ) -> Result<Structure, E> {
        let Some(cell) = self.0.get(Self::slot(mask)) else { return compute() };
        if let Some(found) = cell.get() {
            return Ok(found.clone());
        }
        let found = compute()?;
        // another thread may have filled it meanwhile: the same value
        let _ = cell.set(found.clone());
        Ok(found)
    }
}

impl Default for StructureCache {
    fn default() -> Self {
        Self(std::array::from_fn(|_| OnceLock::new()))
    }
}

impl Clone for StructureCache {
    fn clone(&self) -> Self {
        Self::default()
    }
}

impl std::fmt::Debug for StructureCache {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let known = self.0.iter().filter(|c| c.get().is_some()).count();
        write!(f, "StructureCache({known} tasks)")
    }
}
