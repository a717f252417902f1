//! The batches against the allocating functions, shapes, errors and threads.

#![allow(clippy::unwrap_used)]
use super::*;
use crate::linalg;

fn sample(m: usize, n: usize, seed: u64) -> Vec<f64> {
    let mut s = seed.wrapping_mul(0x9E37_79B9_7F4A_7C15) | 1;
    (0..m * n)
        .map(|_| {
            s ^= s << 13;
            s ^= s >> 7;
            s ^= s << 17;
            (s >> 11) as f64 / (1u64 << 53) as f64 - 0.5
        })
        .collect()
}

#[test]
fn single_calls_match_the_allocating_functions() {
    for (m, n) in [(2, 3), (6, 7), (6, 6), (7, 3), (1, 1)] {
        let v = sample(m, n, (m * 10 + n) as u64);
        let j = DMatrix::from_row_slice(m, n, &v);
        let mut out = vec![0.0; n * m];
        pinv(&v, m, n, 1e-10, false, &mut out).unwrap();
        let p = linalg::pinv(&j, 1e-10).unwrap();
        assert!((DMatrix::from_row_slice(n, m, &out) - &p).amax() < 1e-12);
        dls(&v, m, n, 0.05, false, &mut out).unwrap();
        let d = linalg::dls(&j, 0.05).unwrap();
        assert!((DMatrix::from_row_slice(n, m, &out) - &d).amax() < 1e-12);
        if m == n {
            let mut o = vec![0.0; n * n];
            inverse(&v, m, n, false, &mut o).unwrap();
            let inv = linalg::inverse(&j).unwrap();
            assert!((DMatrix::from_row_slice(n, n, &o) - inv).amax() < 1e-9);
        }
        let mut lam = [0.0];
        dls_adaptive(&v, m, n, 10.0, 0.1, false, &mut out, &mut lam).unwrap();
        let (a, l) = linalg::dls_adaptive(&j, 10.0, 0.1).unwrap();
        assert!((lam[0] - l).abs() < 1e-12);
        assert!((DMatrix::from_row_slice(n, m, &out) - a).amax() < 1e-10);
    }
}

#[test]
fn parallel_batches_equal_serial_ones() {
    let (m, n, count) = (6, 7, PARALLEL_MIN * 3 + 5);
    let js: Vec<f64> = (0..count).flat_map(|i| sample(m, n, i as u64 + 1)).collect();
    let mut big = vec![0.0; count * n * m];
    pinv(&js, m, n, 1e-10, true, &mut big).unwrap();
    for i in [0, 17, count - 1] {
        let mut one = vec![0.0; n * m];
        pinv(&js[i * m * n..(i + 1) * m * n], m, n, 1e-10, false, &mut one).unwrap();
        assert_eq!(&big[i * n * m..(i + 1) * n * m], &one[..]);
    }
}

#[test]
fn the_first_failing_matrix_is_named() {
    let (m, n, count) = (2, 2, PARALLEL_MIN * 2);
    let mut js: Vec<f64> = (0..count).flat_map(|i| [1.0 + i as f64, 0.0, 0.0, 1.0]).collect();
    for bad in [70, 100] {
        js[bad * 4 + 3] = 0.0;
    }
    let mut out = vec![0.0; count * 4];
    let e = inverse(&js, m, n, true, &mut out).unwrap_err();
    assert!(e.to_string().contains("J[70]"), "{e}");
    js[5 * 4 + 1] = f64::NAN;
    let e = pinv(&js, m, n, 1e-10, true, &mut out).unwrap_err();
    assert!(e.to_string().contains("J[5] entry (0, 1)"), "{e}");
}

#[test]
fn every_operation_matches_the_allocating_function() {
    use nalgebra::DVector;
    for (m, n) in [(2, 3), (6, 7), (3, 3), (7, 3), (1, 4), (4, 1)] {
        let v = sample(m, n, (m * 100 + n) as u64);
        let j = DMatrix::from_row_slice(m, n, &v);
        let close = |out: &[f64], rows: usize, cols: usize, want: &DMatrix<f64>, tol: f64| {
            let got = DMatrix::from_row_slice(rows, cols, out);
            assert!((got - want).amax() < tol, "{m} x {n}");
        };
        let mut inv = vec![0.0; n * m];
        if m <= n {
            right_inverse(&v, m, n, false, &mut inv).unwrap();
            close(&inv, n, m, &linalg::right_inverse(&j).unwrap(), 1e-10);
        } else {
            assert!(right_inverse(&v, m, n, false, &mut inv).is_err());
        }
        if m >= n {
            left_inverse(&v, m, n, false, &mut inv).unwrap();
            close(&inv, n, m, &linalg::left_inverse(&j).unwrap(), 1e-10);
        }
        let wq: Vec<f64> = (0..n).map(|i| 0.5 + i as f64).collect();
        let wx: Vec<f64> = (0..m).map(|i| 1.0 + 0.25 * i as f64).collect();
        weighted_pinv(&v, m, n, &wq, &wx, 1e-10, false, &mut inv).unwrap();
        close(&inv, n, m, &linalg::weighted_pinv(&j, &wq, &wx, 1e-10).unwrap(), 1e-10);
        let mut proj = vec![0.0; n * n];
        nullspace_projector(&v, m, n, 1e-10, false, &mut proj).unwrap();
        close(&proj, n, n, &linalg::nullspace_projector(&j, 1e-10).unwrap(), 1e-12);
        let mut sv = vec![0.0; m.min(n)];
        singular_values(&v, m, n, false, &mut sv).unwrap();
        let want = linalg::singular_values(&j).unwrap();
        assert!((DVector::from_vec(sv) - want).amax() < 1e-14);
        let x: Vec<f64> = (0..m).map(|i| 0.3 - 0.1 * i as f64).collect();
        let z: Vec<f64> = (0..n).map(|i| 0.2 * i as f64 - 0.4).collect();
        let (xv, zv) = (DVector::from_vec(x.clone()), DVector::from_vec(z.clone()));
        let mut q = vec![0.0; n];
        sdls(&v, m, n, &x, 0.5, false, &mut q).unwrap();
        assert!((DVector::from_vec(q.clone()) - linalg::sdls(&j, &xv, 0.5).unwrap()).amax() < 1e-14);
        solve_with_nullspace(&v, m, n, &x, &z, 1e-10, false, &mut q).unwrap();
        let want = linalg::solve_with_nullspace(&j, &xv, &zv, 1e-10).unwrap();
        assert!((DVector::from_vec(q) - want).amax() < 1e-12);
    }
}

#[test]
fn shared_and_per_matrix_vectors() {
    let (m, n, count) = (2, 3, 4);
    let js: Vec<f64> = (0..count).flat_map(|i| sample(m, n, 7 + i as u64)).collect();
    let x = [0.1, -0.2];
    let per: Vec<f64> = (0..count).flat_map(|_| x).collect();
    let (mut a, mut b) = (vec![0.0; count * n], vec![0.0; count * n]);
    sdls(&js, m, n, &x, 0.7, true, &mut a).unwrap();
    sdls(&js, m, n, &per, 0.7, true, &mut b).unwrap();
    assert_eq!(a, b);
    let e = sdls(&js, m, n, &per[..6], 0.7, true, &mut b).unwrap_err();
    assert!(matches!(e, Error::SizeMismatch { expected: 8, got: 6, .. }), "{e}");
    let mut w = vec![1.0; count * n];
    w[n + 1] = -1.0;
    let mut inv = vec![0.0; count * n * m];
    let e = weighted_pinv(&js, m, n, &w, &[1.0, 1.0], 1e-10, true, &mut inv).unwrap_err();
    assert!(e.to_string().contains("joint weights must be > 0"), "{e}");
}

#[test]
fn bad_shapes_and_parameters() {
    let mut out = vec![0.0; 6];
    assert!(matches!(pinv(&[], 0, 3, 1e-10, false, &mut out), Err(Error::InvalidParameter { .. })));
    // two matrices where one is expected
    let e = pinv(&[1.0; 12], 2, 3, 1e-10, false, &mut out).unwrap_err();
    assert!(matches!(e, Error::SizeMismatch { expected: 6, got: 12, .. }), "{e}");
    let e = pinv(&[1.0; 7], 2, 3, 1e-10, true, &mut out).unwrap_err();
    assert!(matches!(e, Error::SizeMismatch { .. }), "{e}");
    assert!(pinv(&[1.0; 6], 2, 3, 1.0, false, &mut out).is_err());
    assert!(dls(&[1.0; 6], 2, 3, -1.0, false, &mut out).is_err());
    assert!(dls_adaptive(&[1.0; 6], 2, 3, 0.0, 0.1, false, &mut out, &mut [0.0]).is_err());
    // wrong output size
    assert!(pinv(&[1.0; 6], 2, 3, 1e-10, false, &mut out[..5]).is_err());
    // empty batch
    pinv(&[], 2, 3, 1e-10, true, &mut []).unwrap();
    // a rank-deficient J with no damping
    let e = dls(&[1.0, 2.0, 2.0, 4.0], 2, 2, 0.0, false, &mut out[..4]).unwrap_err();
    assert!(matches!(e, Error::Singular(_)), "{e}");
}

#[test]
fn solves_equal_inverse_times_vector() {
    let (m, n, count) = (6, 7, 80);
    let js: Vec<f64> = (0..count).flat_map(|i| sample(m, n, 40 + i as u64)).collect();
    let xs: Vec<f64> = sample(count, m, 3);
    let mut q = vec![0.0; count * n];
    let mut inv = vec![0.0; count * n * m];
    let mut lam = vec![0.0; count];
    let mut lam2 = vec![0.0; count];
    let check = |q: &[f64], inv: &[f64]| {
        for i in 0..count {
            let p = DMatrix::from_row_slice(n, m, &inv[i * n * m..(i + 1) * n * m]);
            let x = nalgebra::DVector::from_row_slice(&xs[i * m..(i + 1) * m]);
            let want = p * x;
            let got = nalgebra::DVector::from_row_slice(&q[i * n..(i + 1) * n]);
            assert!((got - want).amax() < 1e-10, "matrix {i}");
        }
    };
    solve_pinv(&js, m, n, &xs, 1e-10, true, &mut q).unwrap();
    pinv(&js, m, n, 1e-10, true, &mut inv).unwrap();
    check(&q, &inv);
    solve_dls(&js, m, n, &xs, 0.05, true, &mut q).unwrap();
    dls(&js, m, n, 0.05, true, &mut inv).unwrap();
    check(&q, &inv);
    solve_dls_adaptive(&js, m, n, &xs, 0.3, 0.1, true, &mut q, &mut lam).unwrap();
    dls_adaptive(&js, m, n, 0.3, 0.1, true, &mut inv, &mut lam2).unwrap();
    check(&q, &inv);
    assert_eq!(lam, lam2);
}
