//! The small dense kernels, each in one place, each with its error bound
//! tested in its own file:
//!
//! - [`cholesky`]: `G = L L^T` in place (any `k`, column-major) and written
//!   out for `6 x 6` with a diagonal shift; triangular solves; the Gram matrix
//!   `A^T A + lambda^2 I`; `trace(G^-1)` from the factor.
//! - [`lu`]: LU with partial pivoting and the inverse of a square matrix.
//! - [`svd`]: the one-sided Jacobi SVD and the orthonormal completion of
//!   singular vectors.
//! - [`eigen`]: the symmetric eigenproblem (`k <= 6`) and the closed form
//!   for `3 x 3`.
//! - [`gram`]: the Gram route (pseudo-inverse and thin SVD of a
//!   well-conditioned matrix through its Gram matrix) with its one
//!   acceptance test.
//! - [`scale`]: exact power-of-two scaling.
//! - [`qp`]: the dense dual active-set QP solver (box, general and equality rows; an elastic mode).
//! - [`banded`]: Cholesky of a symmetric positive definite band matrix;
//!   [`ipm`]: the interior-point QP solver over it, for horizons of steps.
//!
//! Everything here works in caller-given buffers; nothing allocates except
//! the explicitly named `*_alloc` helpers.

pub(crate) mod banded;
pub(crate) mod cholesky;
pub(crate) mod eigen;
pub(crate) mod gram;
pub(crate) mod ipm;
pub(crate) mod lu;
pub mod qp;
pub(crate) mod scale;
pub(crate) mod svd;
#[cfg(test)]
pub(crate) mod test_util;

pub use svd::complete_orthonormal;
