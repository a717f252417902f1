//! Angle functions used by the SO(3) and SE(3) exp/log maps. Their closed
//! forms divide zero by zero at angle 0, so Taylor series take over below a
//! small angle, where the series' truncation error is far below rounding.

/// Below this angle (rad) `sinc` uses its series; the first dropped term is
/// t^6/5040 < 1e-21.
const SINC_SERIES_BELOW: f64 = 1e-3;

/// Below this angle (rad) the SE(3) coefficients use their series (first
/// dropped term < 1e-21); above it the closed forms' cancellation costs less
/// than rounding once the coefficient is multiplied by the t^2-sized W^2.
const SE3_SERIES_BELOW: f64 = 2e-2;

/// sin(t) / t.
pub(super) fn sinc(t: f64) -> f64 {
    if t.abs() < SINC_SERIES_BELOW {
        let t2 = t * t;
        1.0 - t2 / 6.0 * (1.0 - t2 / 20.0)
    } else {
        t.sin() / t
    }
}

/// (1 - cos t) / t^2, written as sinc(t/2)^2 / 2 so there is no cancellation.
pub(super) fn one_minus_cos_over_sq(t: f64) -> f64 {
    let s = sinc(0.5 * t);
    0.5 * s * s
}

/// (t - sin t) / t^3.
pub(super) fn t_minus_sin_over_cube(t: f64) -> f64 {
    if t.abs() < SE3_SERIES_BELOW {
        let t2 = t * t;
        1.0 / 6.0 - t2 / 120.0 + t2 * t2 / 5040.0 - t2 * t2 * t2 / 362_880.0
    } else {
        (t - t.sin()) / (t * t * t)
    }
}

/// (1 - (t/2) cot(t/2)) / t^2, the W^2 coefficient of the inverse of the
/// SE(3) left Jacobian. Finite on [0, 2 pi).
pub(super) fn inverse_jacobian_coefficient(t: f64) -> f64 {
    let t2 = t * t;
    if t.abs() < SE3_SERIES_BELOW {
        1.0 / 12.0 + t2 / 720.0 + t2 * t2 / 30_240.0 + t2 * t2 * t2 / 1_209_600.0
    } else {
        let half = 0.5 * t;
        (1.0 - half * half.cos() / half.sin()) / t2
    }
}
