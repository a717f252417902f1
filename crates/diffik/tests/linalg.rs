//! Pseudo-inverses, damped least squares and null-space projection: the
//! Moore–Penrose conditions and the optimality properties of the lecture
//! notes, as property tests on random matrices of every shape and rank.
//!
//! The number of random cases per property is `DIFFIK_PROPTEST_CASES`
//! (default 64).

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use diffik::linalg::{self, LinalgWorkspace, DEFAULT_RCOND, DEFAULT_SDLS_GAMMA_MAX};
use diffik::Error;
use nalgebra::{DMatrix, DVector, Matrix6xX};

/// xorshift64* generator: deterministic, no dependencies.
struct Rng(u64);

impl Rng {
    fn new(seed: u64) -> Self {
        Rng(seed.wrapping_mul(0x9E37_79B9_7F4A_7C15) | 1)
    }

    fn next_u64(&mut self) -> u64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        self.0.wrapping_mul(0x2545_F491_4F6C_DD1D)
    }

    /// Uniform in [0, 1).
    fn uniform(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 / (1u64 << 53) as f64
    }

    fn range(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.uniform()
    }

    fn int(&mut self, lo: usize, hi: usize) -> usize {
        lo + (self.next_u64() % (hi - lo + 1) as u64) as usize
    }

    fn normal(&mut self) -> f64 {
        let u1 = self.uniform().max(1e-300);
        let u2 = self.uniform();
        (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
    }

    fn vector(&mut self, n: usize) -> DVector<f64> {
        DVector::from_fn(n, |_, _| self.normal())
    }

    /// A random matrix with orthonormal columns (`rows x cols`, `rows >= cols`).
    fn orthonormal(&mut self, rows: usize, cols: usize) -> DMatrix<f64> {
        let g = DMatrix::from_fn(rows, cols, |_, _| self.normal());
        g.qr().q().columns(0, cols).into_owned()
    }

    /// `m x n` matrix `U diag(s) V^T` with the given singular values (`len <= min(m, n)`),
    /// so its rank and conditioning are known.
    fn with_singular_values(&mut self, m: usize, n: usize, s: &[f64]) -> DMatrix<f64> {
        self.factored(m, n, s).0
    }

    /// `(U diag(s) V^T, U, V)`.
    fn factored(&mut self, m: usize, n: usize, s: &[f64]) -> (DMatrix<f64>, DMatrix<f64>, DMatrix<f64>) {
        let k = s.len();
        let u = self.orthonormal(m, k);
        let v = self.orthonormal(n, k);
        (&u * DMatrix::from_diagonal(&DVector::from_column_slice(s)) * v.transpose(), u, v)
    }

    /// `m x n` with rank `rank`, singular values spread over two decades and an
    /// overall scale between 1e-2 and 1e2.
    fn matrix(&mut self, m: usize, n: usize, rank: usize) -> DMatrix<f64> {
        let scale = 10f64.powf(self.range(-2.0, 2.0));
        let s: Vec<f64> = (0..rank).map(|_| scale * 10f64.powf(self.range(-1.0, 1.0))).collect();
        self.with_singular_values(m, n, &s)
    }
}

fn cases() -> usize {
    std::env::var("DIFFIK_PROPTEST_CASES").ok().and_then(|v| v.parse().ok()).unwrap_or(64)
}

#[derive(Debug, Clone, Copy, PartialEq)]
enum Shape {
    Wide,
    Tall,
    Square,
}

const SHAPES: [Shape; 3] = [Shape::Wide, Shape::Tall, Shape::Square];

/// A random `(m, n)` of the given shape, sizes 1..=8.
fn dims(rng: &mut Rng, shape: Shape) -> (usize, usize) {
    match shape {
        Shape::Wide => {
            let m = rng.int(1, 7);
            (m, rng.int(m + 1, 8))
        }
        Shape::Tall => {
            let n = rng.int(1, 7);
            (rng.int(n + 1, 8), n)
        }
        Shape::Square => {
            let n = rng.int(1, 8);
            (n, n)
        }
    }
}

/// Every shape, full rank and (where possible) rank-deficient: `(J, rank)`.
fn for_all_matrices(seed: u64, mut check: impl FnMut(&DMatrix<f64>, usize, Shape)) {
    let mut rng = Rng::new(seed);
    for case in 0..cases() {
        for shape in SHAPES {
            let (m, n) = dims(&mut rng, shape);
            let k = m.min(n);
            let full = rng.matrix(m, n, k);
            check(&full, k, shape);
            let rank = rng.int(0, k - 1);
            let deficient = rng.matrix(m, n, rank);
            check(&deficient, rank, shape);
            let _ = case;
        }
    }
}

fn rel(a: &DMatrix<f64>, b: &DMatrix<f64>) -> f64 {
    (a - b).norm() / b.norm().max(a.norm()).max(1e-300)
}

fn assert_close(a: &DMatrix<f64>, b: &DMatrix<f64>, tol: f64, what: &str) {
    let e = rel(a, b);
    assert!(e <= tol, "{what}: relative error {e:e} > {tol:e}\n{a}\n{b}");
}

fn assert_vec_close(a: &DVector<f64>, b: &DVector<f64>, tol: f64, what: &str) {
    let e = (a - b).norm() / b.norm().max(a.norm()).max(1e-300);
    assert!(e <= tol || (a - b).norm() <= 1e-300, "{what}: relative error {e:e} > {tol:e}\n{a}\n{b}");
}

// ---------------------------------------------------------------------------
// Moore–Penrose

#[test]
fn moore_penrose_conditions_hold_for_every_shape_and_rank() {
    for_all_matrices(1, |j, rank, shape| {
        let p = linalg::pinv(j, DEFAULT_RCOND).unwrap();
        assert_eq!(p.shape(), (j.ncols(), j.nrows()));
        let what = |c: &str| format!("{c} for {shape:?} {}x{} rank {rank}", j.nrows(), j.ncols());
        // with known singular values (two decades) plain relative tolerances suffice
        assert!((j * &p * j - j).norm() <= 1e-11 * j.norm().max(1e-300), "{}", what("J J+ J = J"));
        assert!((&p * j * &p - &p).norm() <= 1e-11 * p.norm().max(1e-300), "{}", what("J+ J J+ = J+"));
        let jp = j * &p;
        let pj = &p * j;
        assert!((&jp - jp.transpose()).norm() <= 1e-11 * jp.norm().max(1.0), "{}", what("(J J+)^T = J J+"));
        assert!((&pj - pj.transpose()).norm() <= 1e-11 * pj.norm().max(1.0), "{}", what("(J+ J)^T = J+ J"));
        let pp = linalg::pinv(&p, DEFAULT_RCOND).unwrap();
        if rank > 0 {
            assert_close(&pp, j, 1e-10, &what("(J+)+ = J"));
        } else {
            assert_eq!(pp.norm(), 0.0);
        }
        // rank = trace of the projector J+ J
        assert!((pj.trace() - rank as f64).abs() < 1e-9, "{}", what("trace(J+ J) = rank"));
    });
}

#[test]
fn pinv_of_zero_matrix_is_zero() {
    for (m, n) in [(3, 5), (5, 3), (4, 4), (0, 3), (3, 0)] {
        let p = linalg::pinv(&DMatrix::<f64>::zeros(m, n), DEFAULT_RCOND).unwrap();
        assert_eq!(p, DMatrix::zeros(n, m));
        let mut ws = LinalgWorkspace::new(m, n);
        let mut q = DVector::from_element(n, 1.0);
        ws.solve_pinv(&DMatrix::<f64>::zeros(m, n), &DVector::from_element(m, 1.0), DEFAULT_RCOND, &mut q).unwrap();
        assert_eq!(q, DVector::zeros(n));
    }
}

#[test]
fn rcond_drops_small_singular_values() {
    let mut rng = Rng::new(2);
    let j = rng.with_singular_values(4, 6, &[3.0, 1.0, 1e-6]);
    assert_eq!((linalg::pinv(&j, 1e-3).unwrap() * &j).trace().round(), 2.0);
    assert_eq!((linalg::pinv(&j, 1e-10).unwrap() * &j).trace().round(), 3.0);
}

// ---------------------------------------------------------------------------
// Minimum norm and least squares

#[test]
fn pinv_solution_has_minimum_norm_and_null_space_leaves_task_unchanged() {
    let mut rng = Rng::new(3);
    for_all_matrices(4, |j, rank, _| {
        let (m, n) = j.shape();
        if rank == n {
            return; // no null space
        }
        let p = linalg::pinv(j, DEFAULT_RCOND).unwrap();
        // a reachable task velocity
        let x = j * rng.vector(n);
        let q = &p * &x;
        assert!((j * &q - &x).norm() <= 1e-10 * x.norm().max(1e-300) + 1e-300);
        let proj = linalg::nullspace_projector(j, DEFAULT_RCOND).unwrap();
        for _ in 0..4 {
            let z = &proj * rng.vector(n);
            // J z = 0: the task velocity is unchanged
            assert!((j * &z).norm() <= 1e-10 * j.norm() * z.norm() + 1e-300);
            let other = &q + &z;
            assert!((j * &other - &x).norm() <= 1e-9 * x.norm().max(j.norm() * z.norm()) + 1e-300);
            // q is orthogonal to the null space, so ||q + z||^2 = ||q||^2 + ||z||^2 > ||q||^2
            let lhs = other.norm_squared();
            let rhs = q.norm_squared() + z.norm_squared();
            assert!((lhs - rhs).abs() <= 1e-9 * rhs.max(1e-300));
            assert!(other.norm() > q.norm() || z.norm() < 1e-12 * q.norm().max(1e-300));
        }
        let _ = m;
    });
}

#[test]
fn pinv_is_least_squares_in_the_over_constrained_case() {
    let mut rng = Rng::new(5);
    for _ in 0..cases() {
        let n = rng.int(1, 6);
        let m = rng.int(n + 1, 9);
        for rank in [n, rng.int(0, n - 1)] {
            let j = rng.matrix(m, n, rank);
            let x = rng.vector(m);
            let q = linalg::pinv(&j, DEFAULT_RCOND).unwrap() * &x;
            // normal equations: the gradient of ||J q - x||^2 vanishes
            let grad = j.transpose() * (&j * &q - &x);
            assert!(grad.norm() <= 1e-10 * j.norm() * (j.norm() * q.norm() + x.norm()), "gradient {grad}");
            // and no perturbation does better
            for _ in 0..4 {
                let r0 = (&j * &q - &x).norm();
                let r1 = (&j * (&q + 1e-3 * rng.vector(n)) - &x).norm();
                assert!(r1 >= r0 - 1e-12 * r0.max(1.0));
            }
        }
    }
}

// ---------------------------------------------------------------------------
// Closed forms

#[test]
fn closed_forms_equal_the_svd_form_at_full_rank() {
    let mut rng = Rng::new(6);
    for _ in 0..cases() {
        for shape in SHAPES {
            let (m, n) = dims(&mut rng, shape);
            let j = rng.matrix(m, n, m.min(n));
            let p = linalg::pinv(&j, DEFAULT_RCOND).unwrap();
            if m <= n {
                assert_close(&linalg::right_inverse(&j).unwrap(), &p, 1e-10, "right inverse");
            }
            if m >= n {
                assert_close(&linalg::left_inverse(&j).unwrap(), &p, 1e-10, "left inverse");
            }
            if m == n {
                let inv = linalg::inverse(&j).unwrap();
                assert_close(&inv, &p, 1e-10, "inverse");
                assert_close(&(&inv * &j), &DMatrix::identity(n, n), 1e-10, "J^-1 J = I");
            }
        }
    }
}

#[test]
fn closed_forms_refuse_rank_deficient_input() {
    let mut rng = Rng::new(7);
    for _ in 0..cases() {
        for shape in SHAPES {
            let (m, n) = dims(&mut rng, shape);
            let rank = rng.int(0, m.min(n) - 1);
            let j = rng.matrix(m, n, rank);
            let results = match shape {
                Shape::Wide => vec![linalg::right_inverse(&j)],
                Shape::Tall => vec![linalg::left_inverse(&j)],
                Shape::Square => vec![linalg::right_inverse(&j), linalg::left_inverse(&j), linalg::inverse(&j)],
            };
            for r in results {
                match r {
                    Err(Error::Singular(msg)) => assert!(msg.contains("pinv") && msg.contains("dls"), "{msg}"),
                    other => panic!("expected Singular for rank {rank} {m}x{n}, got {other:?}"),
                }
            }
        }
    }
    // nearly singular: below the normal-equations cutoff
    let j = rng.with_singular_values(3, 5, &[1.0, 1.0, 1e-9]);
    assert!(matches!(linalg::right_inverse(&j), Err(Error::Singular(_))));
    assert!(linalg::pinv(&j, DEFAULT_RCOND).is_ok());
}

#[test]
fn closed_forms_refuse_the_wrong_shape() {
    let wide = DMatrix::from_fn(2, 3, |r, c| (r + 2 * c) as f64 + if r == c { 1.0 } else { 0.0 });
    let tall = wide.transpose();
    for (r, hint) in [
        (linalg::left_inverse(&wide), "right_inverse"),
        (linalg::right_inverse(&tall), "left_inverse"),
        (linalg::inverse(&wide), "pinv"),
        (linalg::inverse(&tall), "pinv"),
    ] {
        match r {
            Err(Error::InvalidParameter { reason, .. }) => {
                assert!(reason.contains(hint) && reason.contains("pinv"), "{reason}")
            }
            other => panic!("expected InvalidParameter, got {other:?}"),
        }
    }
}

// ---------------------------------------------------------------------------
// Worked examples of the notes: planar 2-link arm at theta2 = 0 (stretched out)

#[test]
fn two_link_arm_at_the_boundary_singularity() {
    let (l1, l2) = (1.0, 0.7);
    // J at theta1 = 0, theta2 = 0: the columns are dependent, no y-velocity... only y
    let j = DMatrix::from_row_slice(2, 2, &[0.0, 0.0, l1 + l2, l2]);
    assert!(matches!(linalg::inverse(&j), Err(Error::Singular(_))));
    let p = linalg::pinv(&j, DEFAULT_RCOND).unwrap();
    // asking for x-motion (impossible) gives nothing; y-motion is reachable
    let q = &p * DVector::from_vec(vec![1.0, 0.0]);
    assert!(q.norm() < 1e-14);
    let y = DVector::from_vec(vec![0.0, 0.3]);
    assert!((&j * (&p * &y) - &y).norm() < 1e-14);
    // DLS stays bounded as theta2 -> 0 where the inverse blows up
    let lambda = 0.05;
    for theta2 in [1e-1_f64, 1e-3, 1e-6, 0.0] {
        let (s1, c1, s12, c12) = (0.0, 1.0, theta2.sin(), theta2.cos());
        let j = DMatrix::from_row_slice(2, 2, &[-l1 * s1 - l2 * s12, -l2 * s12, l1 * c1 + l2 * c12, l2 * c12]);
        let x = DVector::from_vec(vec![0.1, 0.0]);
        let q = linalg::dls(&j, lambda).unwrap() * &x;
        assert!(q.norm() <= x.norm() / (2.0 * lambda) * (1.0 + 1e-12));
    }
}

#[test]
fn three_link_planar_position_jacobian_right_inverse() {
    // 2 x 3 position Jacobian of a planar 3-link arm: under-constrained
    let (l1, l2, l3) = (1.0, 0.8, 0.5);
    let (t1, t2, t3) = (0.3_f64, 0.7_f64, -0.4_f64);
    let (s1, s12, s123) = (t1.sin(), (t1 + t2).sin(), (t1 + t2 + t3).sin());
    let (c1, c12, c123) = (t1.cos(), (t1 + t2).cos(), (t1 + t2 + t3).cos());
    let j = DMatrix::from_row_slice(
        2,
        3,
        &[
            -l1 * s1 - l2 * s12 - l3 * s123,
            -l2 * s12 - l3 * s123,
            -l3 * s123,
            l1 * c1 + l2 * c12 + l3 * c123,
            l2 * c12 + l3 * c123,
            l3 * c123,
        ],
    );
    let r = linalg::right_inverse(&j).unwrap();
    assert_close(&(&j * &r), &DMatrix::identity(2, 2), 1e-12, "J J# = I");
    assert_close(&r, &linalg::pinv(&j, DEFAULT_RCOND).unwrap(), 1e-12, "right inverse = pinv");
}

// ---------------------------------------------------------------------------
// Damped least squares

#[test]
fn dls_matches_its_svd_form_and_stays_bounded_near_and_at_singularities() {
    let mut rng = Rng::new(8);
    for _ in 0..cases() {
        for shape in SHAPES {
            let (m, n) = dims(&mut rng, shape);
            let k = m.min(n);
            let mut s: Vec<f64> = (0..k).map(|_| 10f64.powf(rng.range(-1.0, 1.0))).collect();
            // near (1e-6) or at (0) a singularity
            s[k - 1] = if rng.uniform() < 0.5 { 0.0 } else { 1e-6 };
            let (j, u, v) = rng.factored(m, n, &s);
            let lambda = 10f64.powf(rng.range(-3.0, 0.0));
            let d = linalg::dls(&j, lambda).unwrap();
            // the gain sigma / (sigma^2 + lambda^2) per singular direction, from the exact factors
            let l2 = lambda * lambda;
            let g = DVector::from_iterator(k, s.iter().map(|s| s / (s * s + l2)));
            let expected = &v * DMatrix::from_diagonal(&g) * u.transpose();
            // the normal equations lose about cond(J J^T + l^2 I) * eps (up to 1e8 * eps here)
            let smax = s.iter().copied().fold(0.0, f64::max);
            let tol = 1e-12 + 100.0 * f64::EPSILON * (smax * smax + l2) / l2;
            assert_close(&d, &expected, tol, "dls = V diag(s / (s^2 + l^2)) U^T");
            let mut ws = LinalgWorkspace::new(m, n);
            for _ in 0..4 {
                let x = rng.vector(m) * 10f64.powf(rng.range(-2.0, 2.0));
                let q = &d * &x;
                assert!(q.norm() <= x.norm() / (2.0 * lambda) * (1.0 + 1e-9), "||q|| = {}", q.norm());
                let mut qw = DVector::zeros(n);
                ws.solve_dls(&j, &x, lambda, &mut qw).unwrap();
                // solving vs multiplying by the inverse: rounding differs by cond(G) * eps
                assert!((&qw - &q).norm() <= tol * d.norm() * x.norm(), "workspace dls = dls");
                assert!(qw.norm() <= x.norm() / (2.0 * lambda) * (1.0 + 1e-9));
            }
        }
    }
}

#[test]
fn dls_without_damping_is_pinv_at_full_rank_and_refuses_singular_input() {
    let mut rng = Rng::new(9);
    for shape in SHAPES {
        let (m, n) = dims(&mut rng, shape);
        let j = rng.matrix(m, n, m.min(n));
        if m <= n {
            assert_close(&linalg::dls(&j, 0.0).unwrap(), &linalg::pinv(&j, DEFAULT_RCOND).unwrap(), 1e-9, "dls(0)");
        }
    }
    let j = rng.matrix(4, 6, 2);
    match linalg::dls(&j, 0.0) {
        Err(Error::Singular(msg)) => assert!(msg.contains("damping"), "{msg}"),
        other => panic!("expected Singular, got {other:?}"),
    }
    let mut ws = LinalgWorkspace::new(4, 6);
    let mut q = DVector::zeros(6);
    assert!(matches!(ws.solve_dls(&j, &DVector::from_element(4, 1.0), 0.0, &mut q), Err(Error::Singular(_))));
    assert!(ws.solve_dls(&j, &DVector::from_element(4, 1.0), 1e-3, &mut q).is_ok());
    assert!(q.iter().all(|v| v.is_finite()));
}

#[test]
fn adaptive_damping_is_zero_far_from_and_positive_near_a_singularity() {
    // scalar law: lambda^2 = (1 - (s/eps)^2) lambda_max^2 below eps
    assert_eq!(linalg::adaptive_damping(0.2, 0.1, 0.5).unwrap(), 0.0);
    assert_eq!(linalg::adaptive_damping(0.1, 0.1, 0.5).unwrap(), 0.0);
    assert_eq!(linalg::adaptive_damping(0.0, 0.1, 0.5).unwrap(), 0.5);
    let l = linalg::adaptive_damping(0.05, 0.1, 0.5).unwrap();
    assert!((l * l - 0.75 * 0.25).abs() < 1e-15);

    let mut rng = Rng::new(10);
    let (eps, lambda_max) = (0.05, 0.2);
    for _ in 0..cases() {
        for shape in SHAPES {
            let (m, n) = dims(&mut rng, shape);
            let k = m.min(n);
            let mut ws = LinalgWorkspace::new(m, n);
            let x = rng.vector(m);
            let mut q = DVector::zeros(n);
            // far: every singular value above eps -> no damping, the pinv solution
            let s: Vec<f64> = (0..k).map(|_| rng.range(0.1, 3.0)).collect();
            let j = rng.with_singular_values(m, n, &s);
            let (d, l) = linalg::dls_adaptive(&j, eps, lambda_max).unwrap();
            assert_eq!(l, 0.0);
            assert_close(&d, &linalg::pinv(&j, DEFAULT_RCOND).unwrap(), 1e-12, "adaptive far = pinv");
            let lw = ws.solve_dls_adaptive(&j, &x, eps, lambda_max, &mut q).unwrap();
            assert_eq!(lw, 0.0);
            assert_vec_close(&q, &(&d * &x), 1e-10, "workspace adaptive far");
            // near or at: smallest below eps -> damping in (0, lambda_max]
            let mut s = s;
            s[k - 1] = if rng.uniform() < 0.3 { 0.0 } else { rng.range(0.0, eps) };
            let j = rng.with_singular_values(m, n, &s);
            let (d, l) = linalg::dls_adaptive(&j, eps, lambda_max).unwrap();
            assert!(l > 0.0 && l <= lambda_max, "lambda {l}");
            let expected = linalg::adaptive_damping(s[k - 1], eps, lambda_max).unwrap();
            assert!((l - expected).abs() <= 1e-6 * lambda_max, "{l} vs {expected}");
            assert_close(&d, &linalg::dls(&j, l).unwrap(), 1e-12, "adaptive near = dls(lambda)");
            let lw = ws.solve_dls_adaptive(&j, &x, eps, lambda_max, &mut q).unwrap();
            assert!((lw - l).abs() <= 1e-9 * lambda_max);
            assert_vec_close(&q, &(&d * &x), 1e-8, "workspace adaptive near");
            assert!(q.norm() <= x.norm() / (2.0 * lw) * (1.0 + 1e-9));
        }
    }
}

// ---------------------------------------------------------------------------
// Selectively damped least squares

#[test]
fn sdls_is_bounded_and_equals_pinv_for_small_steps_away_from_singularities() {
    let mut rng = Rng::new(11);
    for _ in 0..cases() {
        for shape in SHAPES {
            let (m, n) = dims(&mut rng, shape);
            let k = m.min(n);
            // any rank, huge steps: every joint step stays within gamma_max
            for rank in [k, rng.int(0, k - 1)] {
                let mut s: Vec<f64> = (0..rank).map(|_| 10f64.powf(rng.range(-1.0, 1.0))).collect();
                if let Some(last) = s.last_mut() {
                    *last = 1e-7; // nearly singular
                }
                let j = rng.with_singular_values(m, n, &s);
                let x = rng.vector(m) * 10f64.powf(rng.range(-1.0, 3.0));
                let gamma = rng.range(0.05, 1.0);
                let q = linalg::sdls(&j, &x, gamma).unwrap();
                assert!(q.amax() <= gamma * (1.0 + 1e-12), "max |q| {} > {gamma}", q.amax());
                assert!(q.iter().all(|v| v.is_finite()));
            }
            // well-conditioned, tiny step, loose bound: the clamps are inactive
            let s: Vec<f64> = (0..k).map(|_| rng.range(0.5, 2.0)).collect();
            let j = rng.with_singular_values(m, n, &s);
            let x = rng.vector(m) * 1e-4;
            let q = linalg::sdls(&j, &x, DEFAULT_SDLS_GAMMA_MAX).unwrap();
            assert_vec_close(&q, &(linalg::pinv(&j, DEFAULT_RCOND).unwrap() * &x), 1e-10, "sdls = pinv");
        }
    }
}

#[test]
fn sdls_damps_only_the_singular_direction() {
    // a near-singular direction is clamped while a well-conditioned one is followed
    let mut rng = Rng::new(12);
    let j = rng.with_singular_values(3, 5, &[1.0, 1.0, 1e-6]);
    let mut ws = LinalgWorkspace::new(3, 5);
    ws.svd(&j).unwrap();
    let u = ws.left_singular_vectors().clone();
    let good = u.column(0).into_owned() * 1e-3;
    let bad = u.column(2).into_owned() * 1e-3;
    let q_good = linalg::sdls(&j, &good, DEFAULT_SDLS_GAMMA_MAX).unwrap();
    assert_vec_close(&(&j * &q_good), &good, 1e-9, "well-conditioned direction followed");
    let q_bad = linalg::sdls(&j, &bad, DEFAULT_SDLS_GAMMA_MAX).unwrap();
    let q_pinv = linalg::pinv(&j, DEFAULT_RCOND).unwrap() * &bad;
    assert!(q_pinv.amax() > 100.0 && q_bad.amax() < 1e-3, "{} {}", q_pinv.amax(), q_bad.amax());
}

// ---------------------------------------------------------------------------
// Weighted pseudo-inverse

#[test]
fn weighted_pinv_reduces_to_pinv_and_to_its_closed_forms() {
    let mut rng = Rng::new(13);
    for_all_matrices(14, |j, rank, _| {
        let (m, n) = j.shape();
        let p = linalg::pinv(j, DEFAULT_RCOND).unwrap();
        let unit = linalg::weighted_pinv(j, &vec![1.0; n], &vec![1.0; m], DEFAULT_RCOND).unwrap();
        assert_close(&unit, &p, 1e-10, "unit weights = pinv");
        let wq: Vec<f64> = (0..n).map(|_| rng.range(0.2, 5.0)).collect();
        let wx: Vec<f64> = (0..m).map(|_| rng.range(0.2, 5.0)).collect();
        let w = linalg::weighted_pinv(j, &wq, &wx, DEFAULT_RCOND).unwrap();
        let wq_inv = DMatrix::from_diagonal(&DVector::from_iterator(n, wq.iter().map(|w| 1.0 / w)));
        let wx_m = DMatrix::from_diagonal(&DVector::from_column_slice(&wx));
        if rank == m && m > 0 {
            // full row rank: W_q^-1 J^T (J W_q^-1 J^T)^-1
            let expected = &wq_inv * j.transpose() * (j * &wq_inv * j.transpose()).lu().try_inverse().unwrap();
            // the reference squares the condition number
            assert_close(&w, &expected, 1e-7, "weighted, full row rank");
        }
        if rank == n && n > 0 {
            // full column rank: (J^T W_x J)^-1 J^T W_x
            let expected = (j.transpose() * &wx_m * j).lu().try_inverse().unwrap() * j.transpose() * &wx_m;
            // the normal equations square the condition number
            assert_close(&w, &expected, 1e-7, "weighted, full column rank");
        }
        let mut ws = LinalgWorkspace::new(m, n);
        let x = rng.vector(m);
        let mut q = DVector::zeros(n);
        ws.solve_weighted(j, &x, &wq, &wx, DEFAULT_RCOND, &mut q).unwrap();
        assert_vec_close(&q, &(&w * &x), 1e-9, "workspace weighted = weighted_pinv");
    });
}

#[test]
fn weights_shift_motion_to_light_joints() {
    // one task row, two identical joints: the lighter joint does more
    let j = DMatrix::from_row_slice(1, 2, &[1.0, 1.0]);
    let w = linalg::weighted_pinv(&j, &[1.0, 4.0], &[1.0], DEFAULT_RCOND).unwrap();
    assert!((w[(0, 0)] - 0.8).abs() < 1e-12 && (w[(1, 0)] - 0.2).abs() < 1e-12, "{w}");
    // a zero task weight ignores that row
    let j = DMatrix::from_row_slice(2, 2, &[1.0, 0.0, 0.0, 1.0]);
    let w = linalg::weighted_pinv(&j, &[1.0, 1.0], &[1.0, 0.0], DEFAULT_RCOND).unwrap();
    assert_close(&w, &DMatrix::from_row_slice(2, 2, &[1.0, 0.0, 0.0, 0.0]), 1e-12, "zero task weight");
}

// ---------------------------------------------------------------------------
// Null space

#[test]
fn nullspace_projector_is_an_orthogonal_projector_onto_the_null_space() {
    let mut rng = Rng::new(15);
    for_all_matrices(16, |j, rank, _| {
        let (m, n) = j.shape();
        let proj = linalg::nullspace_projector(j, DEFAULT_RCOND).unwrap();
        assert!((j * &proj).norm() <= 1e-10 * j.norm().max(1e-300));
        assert!((&proj * &proj - &proj).amax() < 1e-10, "N^2 = N");
        assert!((&proj - proj.transpose()).norm() < 1e-12);
        assert!((proj.trace() - (n - rank) as f64).abs() < 1e-9);
        let p = linalg::pinv(j, DEFAULT_RCOND).unwrap();
        let (x, z) = (rng.vector(m), rng.vector(n));
        let expected = &p * &x + &proj * &z;
        let q = linalg::solve_with_nullspace(j, &x, &z, DEFAULT_RCOND).unwrap();
        assert_vec_close(&q, &expected, 1e-9, "solve_with_nullspace");
        // the secondary velocity does not change the task velocity
        assert!((j * &q - j * &p * &x).norm() <= 1e-9 * (j.norm() * z.norm() + x.norm()));
        let mut ws = LinalgWorkspace::new(m, n);
        let mut qw = DVector::zeros(n);
        ws.solve_nullspace(j, &x, &z, DEFAULT_RCOND, &mut qw).unwrap();
        assert_vec_close(&qw, &expected, 1e-9, "workspace solve_nullspace");
        ws.project_nullspace(j, &z, DEFAULT_RCOND, &mut qw).unwrap();
        // N z may be (numerically) zero: compare against the scale of z
        assert!((&qw - &proj * &z).norm() <= 1e-10 * z.norm(), "workspace project_nullspace");
    });
}

// ---------------------------------------------------------------------------
// Workspace against the allocating functions

#[test]
fn svd_recovers_known_singular_values_and_orthonormal_factors() {
    let mut rng = Rng::new(17);
    for _ in 0..cases() {
        for shape in SHAPES {
            let (m, n) = dims(&mut rng, shape);
            let k = m.min(n);
            let rank = if rng.uniform() < 0.5 { k } else { rng.int(0, k - 1) };
            // clusters of close values and wide ranges are the hard cases
            let base = 10f64.powf(rng.range(-3.0, 3.0));
            let mut s: Vec<f64> = (0..rank)
                .map(|i| match i % 3 {
                    0 => base,
                    1 => base * (1.0 + 1e-9 * rng.uniform()),
                    _ => base * 10f64.powf(rng.range(-8.0, 0.0)),
                })
                .collect();
            let j = rng.with_singular_values(m, n, &s);
            s.sort_by(|a, b| b.total_cmp(a));
            s.resize(k, 0.0);
            let expected = DVector::from_vec(s);
            let mut ws = LinalgWorkspace::new(m, n);
            ws.svd(&j).unwrap();
            let got = ws.singular_values();
            assert!((got - &expected).amax() <= 1e-13 * base, "{shape:?} {m}x{n}: {got} vs {expected}");
            assert_eq!(&linalg::singular_values(&j).unwrap(), got);
            let (u, v) = (ws.left_singular_vectors(), ws.right_singular_vectors());
            assert_eq!((u.shape(), v.shape()), ((m, k), (n, k)));
            let rebuilt = u * DMatrix::from_diagonal(got) * v.transpose();
            assert!((&rebuilt - &j).amax() <= 1e-13 * base, "U S V^T != J");
            let ur = u.columns(0, rank);
            let vr = v.columns(0, rank);
            assert!((ur.transpose() * ur - DMatrix::identity(rank, rank)).amax() < 1e-10);
            assert!((vr.transpose() * vr - DMatrix::identity(rank, rank)).amax() < 1e-10);
        }
    }
}

#[test]
fn workspace_svd_and_pinv_solve_equal_the_allocating_functions() {
    let mut rng = Rng::new(17);
    for_all_matrices(18, |j, rank, _| {
        let (m, n) = j.shape();
        let mut ws = LinalgWorkspace::new(m, n);
        ws.svd(j).unwrap();
        let s = ws.singular_values().clone();
        // J = U diag(s) V^T with orthonormal U, V on the kept part
        let u = ws.left_singular_vectors().columns(0, rank).into_owned();
        let v = ws.right_singular_vectors().columns(0, rank).into_owned();
        let sr = DMatrix::from_diagonal(&s.rows(0, rank).into_owned());
        assert_close(&(&u * sr * v.transpose()), j, 1e-12, "U S V^T = J");
        assert!((u.transpose() * &u - DMatrix::identity(rank, rank)).amax() < 1e-10);
        assert!((v.transpose() * &v - DMatrix::identity(rank, rank)).amax() < 1e-10);
        let p = linalg::pinv(j, DEFAULT_RCOND).unwrap();
        let mut q = DVector::zeros(n);
        for _ in 0..4 {
            let x = rng.vector(m);
            ws.solve_pinv(j, &x, DEFAULT_RCOND, &mut q).unwrap();
            assert_vec_close(&q, &(&p * &x), 1e-10, "workspace pinv = pinv");
        }
    });
}

#[test]
fn workspace_takes_the_fixed_size_jacobian_and_views() {
    let mut rng = Rng::new(19);
    let j6 = Matrix6xX::from_fn(7, |_, _| rng.normal());
    let x = nalgebra::Vector6::from_fn(|_, _| rng.normal());
    let mut ws = LinalgWorkspace::new(6, 7);
    let mut q = nalgebra::SVector::<f64, 7>::zeros();
    ws.solve_dls(&j6, &x, 0.05, &mut q).unwrap();
    let expected = linalg::dls(&j6, 0.05).unwrap() * DVector::from_column_slice(x.as_slice());
    assert_vec_close(&DVector::from_column_slice(q.as_slice()), &expected, 1e-10, "fixed-size dls");
    ws.solve_pinv(&j6, &x, DEFAULT_RCOND, &mut q).unwrap();
    let jd = DMatrix::from_column_slice(6, 7, j6.as_slice());
    let expected = linalg::pinv(&jd, DEFAULT_RCOND).unwrap() * DVector::from_column_slice(x.as_slice());
    assert_vec_close(&DVector::from_column_slice(q.as_slice()), &expected, 1e-10, "fixed-size pinv");
    // a view of the first three rows
    let top = jd.rows(0, 3);
    let p = linalg::pinv(&top, DEFAULT_RCOND).unwrap();
    assert_eq!(p.shape(), (7, 3));
}

#[test]
fn workspace_is_reusable_across_calls_and_methods() {
    let mut rng = Rng::new(20);
    let mut ws = LinalgWorkspace::new(6, 7);
    let mut q = DVector::zeros(7);
    for _ in 0..cases() {
        let rank = rng.int(3, 6);
        let j = rng.matrix(6, 7, rank);
        let x = rng.vector(6);
        ws.solve_dls(&j, &x, 0.1, &mut q).unwrap();
        assert_vec_close(&q, &(linalg::dls(&j, 0.1).unwrap() * &x), 1e-7, "dls after reuse");
        ws.solve_pinv(&j, &x, DEFAULT_RCOND, &mut q).unwrap();
        assert_vec_close(&q, &(linalg::pinv(&j, DEFAULT_RCOND).unwrap() * &x), 1e-9, "pinv after reuse");
    }
}

// ---------------------------------------------------------------------------
// Input validation

#[test]
fn bad_input_is_an_error_with_a_useful_message() {
    let j = DMatrix::from_row_slice(2, 3, &[1.0, 0.0, 0.0, 0.0, 1.0, 0.0]);
    let mut bad = j.clone();
    bad[(1, 2)] = f64::NAN;
    match linalg::pinv(&bad, DEFAULT_RCOND) {
        Err(Error::NonFinite { what, index, .. }) => {
            assert!(what.contains("(1, 2)"), "{what}");
            assert_eq!(index, 5);
        }
        other => panic!("expected NonFinite, got {other:?}"),
    }
    for r in [linalg::dls(&bad, 0.1), linalg::right_inverse(&bad), linalg::nullspace_projector(&bad, 1e-10)] {
        assert!(matches!(r, Err(Error::NonFinite { .. })));
    }
    for (r, name) in [
        (linalg::pinv(&j, -1.0), "rcond"),
        (linalg::pinv(&j, f64::NAN), "rcond"),
        (linalg::pinv(&j, 1.0), "rcond"),
        (linalg::dls(&j, -0.1), "damping"),
        (linalg::dls(&j, f64::NAN), "damping"),
        (linalg::dls(&j, f64::INFINITY), "damping"),
        (linalg::dls_adaptive(&j, 0.0, 0.1).map(|r| r.0), "threshold"),
        (linalg::dls_adaptive(&j, 0.1, -1.0).map(|r| r.0), "lambda_max"),
        (linalg::weighted_pinv(&j, &[1.0, 0.0, 1.0], &[1.0, 1.0], 1e-10), "w_q"),
        (linalg::weighted_pinv(&j, &[1.0, 1.0, 1.0], &[1.0, -1.0], 1e-10), "w_x"),
    ] {
        match r {
            Err(Error::InvalidParameter { name: got, reason }) => {
                assert_eq!(got, name);
                assert!(reason.contains("expected") || reason.contains("must be"), "{reason}");
            }
            other => panic!("expected InvalidParameter for {name}, got {other:?}"),
        }
    }
    let msg = linalg::dls(&j, -0.1).unwrap_err().to_string();
    assert!(msg.contains(">= 0") && msg.contains("-0.1"), "{msg}");
    assert!(matches!(linalg::adaptive_damping(-1.0, 0.1, 0.1), Err(Error::InvalidParameter { .. })));
    assert!(matches!(linalg::sdls(&j, &DVector::zeros(2), 0.0), Err(Error::InvalidParameter { .. })));
    assert!(matches!(
        linalg::weighted_pinv(&j, &[1.0, 1.0], &[1.0, 1.0], 1e-10),
        Err(Error::SizeMismatch { expected: 3, got: 2, .. })
    ));

    let mut ws = LinalgWorkspace::new(2, 3);
    let mut q = DVector::zeros(3);
    let x = DVector::from_element(2, 1.0);
    let wrong = DMatrix::<f64>::zeros(3, 3);
    match ws.solve_dls(&wrong, &x, 0.1, &mut q) {
        Err(Error::SizeMismatch { what, expected: 2, got: 3 }) => assert!(what.contains("2 x 3"), "{what}"),
        other => panic!("expected SizeMismatch, got {other:?}"),
    }
    assert!(matches!(
        ws.solve_pinv(&j, &DVector::zeros(3), 1e-10, &mut q),
        Err(Error::SizeMismatch { expected: 2, got: 3, .. })
    ));
    assert!(matches!(
        ws.solve_pinv(&j, &x, 1e-10, &mut DVector::zeros(2)),
        Err(Error::SizeMismatch { expected: 3, got: 2, .. })
    ));
    assert!(matches!(ws.solve_pinv(&bad, &x, 1e-10, &mut q), Err(Error::NonFinite { .. })));
    let xnan = DVector::from_vec(vec![1.0, f64::INFINITY]);
    assert!(matches!(ws.solve_dls(&j, &xnan, 0.1, &mut q), Err(Error::NonFinite { index: 1, .. })));
    assert!(matches!(ws.solve_dls(&j, &x, -1.0, &mut q), Err(Error::InvalidParameter { .. })));
    assert!(matches!(
        ws.solve_nullspace(&j, &x, &DVector::zeros(2), 1e-10, &mut q),
        Err(Error::SizeMismatch { expected: 3, got: 2, .. })
    ));
}

#[test]
fn results_never_contain_nan_even_for_extreme_inputs() {
    let mut rng = Rng::new(21);
    for scale in [1e-150, 1e-20, 1.0, 1e20, 1e150] {
        for (m, n, rank) in [(6, 7, 6), (6, 7, 4), (7, 4, 2), (5, 5, 5)] {
            let j = rng.matrix(m, n, rank) * scale;
            let x = rng.vector(m);
            let mut ws = LinalgWorkspace::new(m, n);
            let mut q = DVector::zeros(n);
            let finite = |q: &DVector<f64>| q.iter().all(|v| v.is_finite());
            if ws.solve_pinv(&j, &x, DEFAULT_RCOND, &mut q).is_ok() {
                assert!(finite(&q));
            }
            if ws.solve_dls(&j, &x, 0.1 * scale, &mut q).is_ok() {
                assert!(finite(&q));
            }
            if ws.solve_sdls(&j, &x, 0.5, &mut q).is_ok() {
                assert!(finite(&q));
            }
            if let Ok(p) = linalg::pinv(&j, DEFAULT_RCOND) {
                assert!(p.iter().all(|v| v.is_finite()));
            }
            // well-scaled input always succeeds
            if scale == 1.0 {
                assert!(linalg::pinv(&j, DEFAULT_RCOND).is_ok());
                assert!(ws.solve_pinv(&j, &x, DEFAULT_RCOND, &mut q).is_ok());
            }
        }
    }
}
