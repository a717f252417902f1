//! Exact power-of-two scaling: matrices are brought near unit magnitude
//! before their squares are formed, so sums of squares neither overflow nor
//! underflow, and the results are scaled back without rounding.

/// The exponent `e = round(log2(amax))` of a positive finite `amax`; `None`
/// for zero, negative or non-finite values.
fn nearest_exponent(amax: f64) -> Option<f64> {
    if !(amax > 0.0 && amax.is_finite()) {
        return None;
    }
    if amax < f64::MIN_POSITIVE {
        return Some(amax.log2().round()); // subnormal: no implicit bit to read
    }
    // normal: amax = m 2^e with m in [1, 2); log2(amax) rounds up when m >= sqrt(2)
    let bits = amax.to_bits();
    let e = ((bits >> 52) & 0x7ff) as i64 - 1023;
    let m = f64::from_bits((bits & ((1u64 << 52) - 1)) | (1023u64 << 52));
    Some((e + i64::from(m >= std::f64::consts::SQRT_2)) as f64)
}

/// A power of two `c` with `c * amax` within a factor `sqrt(2)` of 1
/// (scaling by it is exact); `None` for zero, non-finite or extreme `amax`
/// (`|log2 amax| > 1000`).
pub(crate) fn pow2_scale(amax: f64) -> Option<f64> {
    let e = nearest_exponent(amax)?;
    if !(-1000.0..=1000.0).contains(&e) {
        return None;
    }
    // biased exponent 1023 - e is in [23, 2023]: a normal number
    Some(f64::from_bits(((1023 - e as i64) as u64) << 52))
}

/// The power of two nearest `amax`, its exponent clamped to `[-1000, 1000]`
/// (1 for zero or non-finite `amax`): dividing by it brings the largest
/// entry near 1, exactly.
pub(crate) fn pow2_near(amax: f64) -> f64 {
    nearest_exponent(amax).map_or(1.0, |e| f64::from_bits(((1023 + e.clamp(-1000.0, 1000.0) as i64) as u64) << 52))
}

/// The binary exponent of `amax` when it lies outside `[2^-500, 2^500]`
/// (where the Jacobi SVD's sums of squares would underflow into subnormals
/// or overflow), else 0: matrices of ordinary scale are decomposed as given.
pub(crate) fn extreme_exponent(amax: f64) -> i32 {
    if !(amax > 0.0 && amax.is_finite()) || (2f64.powi(-500)..=2f64.powi(500)).contains(&amax) {
        return 0;
    }
    // exact for subnormals too: log2 of the value, rounded down
    let mut e = amax.log2().floor() as i32;
    if scale_by_pow2(amax, -e) >= 2.0 {
        e += 1;
    }
    e
}

/// `v * 2^e`, exact unless the result is subnormal, for `e` in
/// `[-2100, 2100]` (two factors, each a normal power of two).
pub(crate) fn scale_by_pow2(v: f64, e: i32) -> f64 {
    let pow2 = |k: i32| f64::from_bits(((1023 + k.clamp(-1022, 1023)) as u64) << 52);
    let half = e / 2;
    v * pow2(half) * pow2(e - half)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn scales_are_exact_powers_of_two() {
        for amax in [1e-300, 3e-7, 0.7, 1.0, 1.5, 3.0, 1e8, 1e300] {
            let c = pow2_scale(amax).unwrap_or(0.0);
            assert_eq!(c.log2().fract(), 0.0);
            assert!((0.5f64.sqrt()..=2f64.sqrt()).contains(&(c * amax)), "{amax}");
            assert_eq!(pow2_near(amax), 1.0 / c);
        }
        assert_eq!(pow2_scale(0.0), None);
        assert_eq!(pow2_scale(f64::INFINITY), None);
        assert_eq!(pow2_scale(5e-324), None);
        assert_eq!(pow2_near(5e-324), 2f64.powi(-1000));
        assert_eq!(pow2_near(0.0), 1.0);
        for e in [-2100, -1074, -600, 0, 600, 1023, 2000] {
            let e2 = extreme_exponent(scale_by_pow2(1.0, e));
            assert!(e2 == 0 || e2 == e.max(-1074), "{e}: {e2}");
        }
        assert_eq!(scale_by_pow2(3.0, 1000) * 2f64.powi(-1000), 3.0);
        assert_eq!(extreme_exponent(1.0), 0);
        assert_eq!(extreme_exponent(2f64.powi(600) * 1.5), 600);
        assert_eq!(extreme_exponent(2f64.powi(-600) * 1.999), -600);
    }

    #[test]
    fn the_exponent_from_the_bits_is_the_rounded_log2() {
        let mut x: u64 = 0x9E37_79B9_7F4A_7C15;
        for _ in 0..100_000 {
            x ^= x << 13;
            x ^= x >> 7;
            x ^= x << 17;
            let v = f64::from_bits(x >> 1); // any positive double, subnormals and infinities included
            let expected = (v > 0.0 && v.is_finite()).then(|| v.log2().round());
            let got = nearest_exponent(v);
            // the two may differ only where log2 rounds within an ulp of the sqrt(2) midpoint
            let near_mid = v.is_finite() && (v.log2().fract().abs() - 0.5).abs() < 1e-12;
            assert!(got == expected || near_mid, "{v:e}: {got:?} vs {expected:?}");
        }
    }
}
