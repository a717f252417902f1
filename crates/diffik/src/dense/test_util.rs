//! Deterministic random matrices for the kernels' tests.

use nalgebra::{DMatrix, DVector};

/// xorshift64*: deterministic test input.
pub(crate) struct Rng(pub(crate) u64);

impl Rng {
    pub(crate) fn normal(&mut self) -> f64 {
        let mut u = || {
            self.0 ^= self.0 >> 12;
            self.0 ^= self.0 << 25;
            self.0 ^= self.0 >> 27;
            ((self.0.wrapping_mul(0x2545_F491_4F6C_DD1D) >> 11) as f64 + 0.5) / (1u64 << 53) as f64
        };
        let (u1, u2) = (u(), u());
        (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
    }

    /// `m x n` with the given singular values (`len <= min(m, n)`).
    pub(crate) fn with_singular_values(&mut self, m: usize, n: usize, s: &[f64]) -> DMatrix<f64> {
        let k = s.len();
        let u = DMatrix::from_fn(m, k, |_, _| self.normal()).qr().q().columns(0, k).into_owned();
        let v = DMatrix::from_fn(n, k, |_, _| self.normal()).qr().q().columns(0, k).into_owned();
        u * DMatrix::from_diagonal(&DVector::from_column_slice(s)) * v.transpose()
    }
}
