//! Unit tests of the Gram route and the SVD route of the workspace and the
//! allocating functions.

#![allow(clippy::unwrap_used, clippy::expect_used)]
use super::*;
use crate::dense::scale::scale_by_pow2;
use crate::dense::test_util::Rng;

/// `J^+` through the one-sided Jacobi SVD, the route the Gram route replaces.
fn jacobi_pinv(j: &DMatrix<f64>, rcond: f64) -> DMatrix<f64> {
    let svd = thin_svd(j);
    svd_inverse(&svd, kept(&svd.s, rcond), |s| 1.0 / s)
}

fn rel(a: &DMatrix<f64>, b: &DMatrix<f64>) -> f64 {
    (a - b).norm() / b.norm()
}

fn accepted(j: &DMatrix<f64>, rcond: f64) -> bool {
    LinalgWorkspace::new(j.nrows(), j.ncols()).gram_route(j, rcond).is_some()
}

#[test]
fn gram_route_agrees_with_the_jacobi_svd_on_well_conditioned_matrices() {
    let mut rng = Rng(0x9E37_79B9_7F4A_7C15);
    for (m, n) in [(1, 1), (1, 4), (2, 3), (3, 3), (4, 7), (6, 6), (6, 7), (5, 8)] {
        for cond in [1.0_f64, 10.0, 100.0] {
            for _ in 0..20 {
                // singular values spread log-uniformly over [1 / cond, 1], ends included
                let s: Vec<f64> =
                    (0..m).map(|i| if m == 1 { 1.0 } else { cond.powf(-(i as f64) / (m - 1) as f64) }).collect();
                let j = rng.with_singular_values(m, n, &s) * 3.7;
                assert!(accepted(&j, DEFAULT_RCOND), "{m} x {n}, cond {cond}");
                // both routes are accurate to O(eps cond): they agree to a small multiple of it
                let tol = 20.0 * f64::EPSILON * cond;
                let reference = jacobi_pinv(&j, DEFAULT_RCOND);
                let p = pinv(&j, DEFAULT_RCOND).unwrap();
                assert!(rel(&p, &reference) <= tol, "{m} x {n} cond {cond}: {:e}", rel(&p, &reference));
                let mut ws = LinalgWorkspace::new(m, n);
                let x = DVector::from_fn(m, |_, _| rng.normal());
                let mut q = DVector::zeros(n);
                ws.solve_pinv(&j, &x, DEFAULT_RCOND, &mut q).unwrap();
                let want = &reference * &x;
                assert!((&q - &want).norm() <= tol * want.norm(), "{m} x {n} solve");
                let z = DVector::from_fn(n, |_, _| rng.normal());
                ws.solve_nullspace(&j, &x, &z, DEFAULT_RCOND, &mut q).unwrap();
                let want = &reference * &x + &z - &reference * (&j * &z);
                assert!((&q - &want).norm() <= tol * (want.norm() + z.norm()), "{m} x {n} null space");
            }
        }
    }
}

#[test]
fn refinement_keeps_the_error_of_order_eps_cond_near_the_cutoff() {
    // cond 500 passes the bound (b = (1 + 4e-6)(1 + 2.5e5) < 1e6); unrefined, the
    // normal equations would be off by about eps cond^2 = 5e-11, refined by O(eps cond)
    let mut rng = Rng(7);
    let cond = 500.0;
    for (m, n) in [(2, 3), (2, 7)] {
        for _ in 0..50 {
            let j = rng.with_singular_values(m, n, &[1.0, 1.0 / cond]);
            assert!(accepted(&j, DEFAULT_RCOND));
            let e = rel(&pinv(&j, DEFAULT_RCOND).unwrap(), &jacobi_pinv(&j, DEFAULT_RCOND));
            assert!(e <= 20.0 * f64::EPSILON * cond, "relative difference {e:e}");
        }
    }
}

#[test]
fn condition_bound_brackets_cond_and_sigma_min() {
    let mut rng = Rng(3);
    for (m, n) in [(2, 5), (6, 7), (4, 4)] {
        for _ in 0..20 {
            let s: Vec<f64> = (0..m).map(|_| 10f64.powf(rng.normal().clamp(-1.0, 1.0))).collect();
            let j = rng.with_singular_values(m, n, &s);
            let smin = s.iter().copied().fold(f64::INFINITY, f64::min);
            let mut ws = LinalgWorkspace::new(m, n);
            let (_, bound) = ws.gram_route(&j, DEFAULT_RCOND).unwrap();
            // trace(G^-1) lies between 1 / sigma_min^2 and k / sigma_min^2
            // (less the documented 1e-8 discount for rounding)
            assert!(bound <= smin * (1.0 - 0.5e-8) && bound >= smin / (m as f64).sqrt() * (1.0 - 2e-8));
        }
    }
}

#[test]
fn extreme_scales_give_scaled_singular_values() {
    let mut rng = Rng(5);
    let j = rng.with_singular_values(6, 7, &[3.0, 2.0, 1.0, 0.5, 0.25, 1e-3]);
    let s = singular_values(&j).unwrap();
    // large: the power-of-two scaling is exact, so are the values
    for e in [600, 1000] {
        let big = singular_values(&(&j * scale_by_pow2(1.0, e))).unwrap();
        assert_eq!(big, s.map(|v| scale_by_pow2(v, e)));
    }
    // subnormal: entries keep about 52 - (1074 - 1040) = 18 bits, sigma
    // is off by about that rounding of the entries relative to sigma_max
    let tiny = singular_values(&(&j * scale_by_pow2(1.0, -1040))).unwrap();
    for (t, v) in tiny.iter().zip(s.iter()) {
        let back = scale_by_pow2(*t, 1040);
        assert!((back - v).abs() <= 1e-4 * s[0], "{back} vs {v}");
    }
    // the smallest subnormal: a rank-one matrix of 5e-324 entries
    let sub = singular_values(&DMatrix::from_element(6, 7, 5e-324)).unwrap();
    assert!(sub.iter().all(|v| v.is_finite()) && sub[0] > 0.0 && sub[1] == 0.0, "{sub}");
}

#[test]
fn ill_conditioned_rank_deficient_and_cutoff_cases_take_the_svd() {
    let mut rng = Rng(11);
    let ill = rng.with_singular_values(3, 5, &[1.0, 0.5, 1e-4]);
    let deficient = rng.with_singular_values(3, 5, &[1.0, 0.5]);
    let singular = rng.with_singular_values(6, 7, &[2.0, 1.0, 1.0, 1.0, 0.5, 1e-9]);
    let tall = rng.with_singular_values(7, 4, &[1.0, 1.0, 1.0, 1.0]);
    let tiny = DMatrix::from_element(2, 3, 1e-310);
    assert!(!accepted(&tiny, DEFAULT_RCOND));
    // rank 1 with sigma = sqrt(6) 1e-310: 1 / sigma is beyond the double range
    assert!(matches!(pinv(&tiny, DEFAULT_RCOND), Err(Error::Singular(_))));
    for j in [&ill, &deficient, &singular, &tall, &DMatrix::zeros(3, 5)] {
        assert!(!accepted(j, DEFAULT_RCOND), "{j}");
        // the SVD route, bit for bit
        assert_eq!(pinv(j, DEFAULT_RCOND).unwrap(), jacobi_pinv(j, DEFAULT_RCOND));
        let (m, n) = j.shape();
        let mut ws = LinalgWorkspace::new(m, n);
        let x = DVector::from_fn(m, |_, _| rng.normal());
        let mut q = DVector::zeros(n);
        ws.solve_pinv(j, &x, DEFAULT_RCOND, &mut q).unwrap();
        assert!((&q - jacobi_pinv(j, DEFAULT_RCOND) * &x).norm() <= 1e-12 * q.norm().max(1e-300));
    }
    // a cutoff near a singular value: the SVD decides the rank
    let j = rng.with_singular_values(2, 4, &[1.0, 0.1]);
    assert!(accepted(&j, 1e-3));
    for (rcond, rank) in [(0.09, 2.0), (0.2, 1.0)] {
        assert!(!accepted(&j, rcond));
        assert_eq!((pinv(&j, rcond).unwrap() * &j).trace().round(), rank);
    }
}

#[test]
fn gram_route_is_exact_under_power_of_two_scaling() {
    let mut rng = Rng(5);
    let j = rng.with_singular_values(6, 7, &[3.0, 2.0, 1.0, 1.0, 0.5, 0.2]);
    let p = pinv(&j, DEFAULT_RCOND).unwrap();
    for e in [-900, -40, 40, 900] {
        let c = 2f64.powi(e);
        assert!(accepted(&(&j * c), DEFAULT_RCOND));
        assert_eq!(pinv(&(&j * c), DEFAULT_RCOND).unwrap() * c, p, "2^{e}");
    }
}

#[test]
fn adaptive_damping_takes_the_gram_route_only_without_damping() {
    let mut rng = Rng(13);
    let (threshold, lambda_max) = (0.05, 0.2);
    let far = rng.with_singular_values(6, 7, &[2.0, 1.5, 1.0, 1.0, 0.8, 0.6]);
    let near = rng.with_singular_values(6, 7, &[2.0, 1.5, 1.0, 1.0, 0.8, 0.03]);
    let x = DVector::from_fn(6, |_, _| rng.normal());
    let mut ws = LinalgWorkspace::new(6, 7);
    let mut q = DVector::zeros(7);
    assert!(ws.gram_route(&far, DEFAULT_RCOND).is_some_and(|(_, s)| s >= threshold));
    assert_eq!(ws.solve_dls_adaptive(&far, &x, threshold, lambda_max, &mut q).unwrap(), 0.0);
    let want = jacobi_pinv(&far, DEFAULT_RCOND) * &x;
    assert!((&q - &want).norm() <= 1e-13 * want.norm());
    // near: sigma_min = 0.03 < threshold, damped through the SVD
    let l = ws.solve_dls_adaptive(&near, &x, threshold, lambda_max, &mut q).unwrap();
    let expected = adaptive_damping(0.03, threshold, lambda_max).unwrap();
    assert!((l - expected).abs() <= 1e-12, "{l} vs {expected}");
    let (d, l2) = dls_adaptive(&near, threshold, lambda_max).unwrap();
    assert_eq!(l, l2);
    assert!((&q - &d * &x).norm() <= 1e-10 * q.norm());
}
