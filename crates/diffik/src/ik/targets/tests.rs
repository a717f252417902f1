//! The stacked Jacobian against finite differences of the stacked error,
//! and the constrained step against its defining equations.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use nalgebra::{DMatrix, DVector};

use super::solve::Problem;
use super::step::{step, System};
use super::{FixedFrame, Mask, MultiIkOptions, TargetSpec};
use crate::model::{JointKind, Limits, ModelBuilder};
use crate::spatial::SE3;
use crate::Model;

/// A free-flyer body with two three-joint arms (the second ending in a
/// spherical wrist) and a two-joint leg.
fn body_with_limbs() -> Model {
    let p = |xyz: [f64; 3], rpy: [f64; 3]| SE3::from_xyz_rpy(xyz, rpy);
    let lim = Limits::position(-2.0, 2.0);
    let mut b = ModelBuilder::new("limbs", "world");
    b.base_joint("root", JointKind::FreeFlyer, "world", "body", p([0.0; 3], [0.0; 3]), Limits::none()).unwrap();
    let mut parent = "body".to_string();
    for (i, axis) in [[0.0, 1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]].iter().enumerate() {
        let link = format!("a{i}");
        b.joint(
            &format!("ja{i}"),
            JointKind::Revolute,
            &parent,
            &link,
            p([0.2, 0.1, 0.05], [0.1, 0.2, 0.0]),
            *axis,
            lim,
        )
        .unwrap();
        parent = link;
    }
    b.frame("hand_a", &parent, p([0.1, 0.0, 0.0], [0.0, 0.3, 0.0])).unwrap();
    let mut parent = "body".to_string();
    for (i, axis) in [[0.0, 0.0, 1.0], [0.0, 1.0, 0.0]].iter().enumerate() {
        let link = format!("b{i}");
        b.joint(
            &format!("jb{i}"),
            JointKind::Revolute,
            &parent,
            &link,
            p([0.1, -0.2, 0.0], [0.0, 0.1, 0.2]),
            *axis,
            lim,
        )
        .unwrap();
        parent = link;
    }
    b.base_joint("wrist", JointKind::Spherical, &parent, "hand_b", p([0.2, 0.0, 0.0], [0.0; 3]), Limits::none())
        .unwrap();
    b.joint("knee", JointKind::Revolute, "body", "shin", p([0.0, 0.0, -0.3], [0.0; 3]), [0.0, 1.0, 0.0], lim).unwrap();
    b.joint("ankle", JointKind::Revolute, "shin", "foot", p([0.0, 0.0, -0.3], [0.0; 3]), [1.0, 0.0, 0.0], lim).unwrap();
    b.build("hand_a").unwrap()
}

fn problem_parts(m: &Model) -> (Vec<TargetSpec>, Vec<FixedFrame>, Vec<f64>) {
    let q = m.random_configurations(2, 7).unwrap();
    let (q0, q1) = q.split_at(m.nq());
    let mut data = m.data();
    let a = m.frame_id("hand_a").unwrap();
    let b = m.frame_id("hand_b").unwrap();
    let foot = m.frame_id("foot").unwrap();
    let targets = vec![
        TargetSpec::new(a, m.fk_frame(&mut data, q1, a).unwrap()).with_weight(2.0),
        // Two rotation components of three, unequally weighted: the exact log derivative.
        TargetSpec::new(b, m.fk_frame(&mut data, q1, b).unwrap())
            .with_mask(Mask([true, true, false, false, true, true]))
            .with_weight(0.5),
    ];
    (targets, vec![FixedFrame::new(foot).with_mask(Mask::POSITION)], q0.to_vec())
}

/// Central differences of the stacked error along each velocity entry, through `integrate`, negated.
fn fd_system(m: &Model, problem: &Problem<'_>, q: &[f64], rows: usize) -> DMatrix<f64> {
    let (nv, h) = (m.nv(), 1e-6);
    let mut fd = DMatrix::zeros(rows, nv);
    for i in 0..nv {
        let mut d = vec![0.0; nv];
        d[i] = h;
        let (_, ep) = problem.system_at(&m.integrate(q, &d).unwrap()).unwrap();
        d[i] = -h;
        let (_, em) = problem.system_at(&m.integrate(q, &d).unwrap()).unwrap();
        fd.set_column(i, &(-(ep - em) / (2.0 * h)));
    }
    fd
}

#[test]
fn stacked_jacobian_is_minus_the_derivative_of_the_stacked_error() {
    let m = body_with_limbs();
    let (targets, fixed, q0) = problem_parts(&m);
    let options = MultiIkOptions::default();
    let problem = Problem::new(&m, &targets, &fixed, Some(&q0), &options).unwrap();
    let nv = m.nv();
    // Rows of the full-pose target use the world Jacobian, the derivative of the log error where it
    // vanishes (at a solution; Gauss-Newton's model elsewhere); the partly masked target's rows use the
    // exact derivative everywhere, and the fixed frame's position rows are exact. So: every row at a
    // configuration that meets both targets, and the exact rows anywhere.
    let at_solution = m.random_configurations(2, 7).unwrap()[m.nq()..].to_vec();
    let mut qs = vec![(at_solution, 0)];
    for q in m.random_configurations(5, 11).unwrap().chunks(m.nq()) {
        qs.push((q.to_vec(), 6));
    }
    for (q, first) in qs {
        let (sys, e) = problem.system_at(&q).unwrap();
        let fd = fd_system(&m, &problem, &q, e.len());
        let stacked = DMatrix::from_fn(e.len(), nv, |r, c| if r < 12 { sys.jt[(r, c)] } else { sys.jf[(r - 12, c)] });
        let worst = (stacked.rows(first, e.len() - first) - fd.rows(first, e.len() - first)).abs().max();
        assert!(worst < 1e-7, "stacked Jacobian (rows {first}..) differs from finite differences by {worst:e}");
        assert!(fd.rows(first, e.len() - first).abs().max() > 0.1, "the check is not vacuous");
    }
}

#[test]
fn the_step_keeps_the_fixed_rows_and_solves_the_damped_targets_in_their_null_space() {
    let (k, m, n) = (12, 6, 20);
    let mut rng = crate::model::Rng::new(3);
    let mut r = |rows, cols| DMatrix::from_fn(rows, cols, |_, _| rng.next_f64() - 0.5);
    let sys = System { jt: r(k, n), et: r(k, 1).column(0).into(), jf: r(m, n), ef: r(m, 1).column(0).into() };
    let mut dv = DVector::zeros(n);
    let mut held = vec![None; n];
    let lambda = 1e-3;
    step(&sys, lambda, 0.0, &[], &vec![0.0; n], &mut held, &mut dv);
    assert!((&sys.jf * &dv - &sys.ef).amax() < 1e-12, "J_f dv = e_f");
    // The targets' part minimises |J_t dv - e_t|^2 + lambda |dv_n|^2 over the null space of J_f: its
    // gradient there vanishes. N from the SVD of J_f.
    let svd = sys.jf.clone().svd(true, true);
    let vt = svd.v_t.unwrap();
    let p = DMatrix::identity(n, n) - vt.transpose() * &vt;
    let dv_f = vt.transpose() * (svd.u.unwrap().transpose() * &sys.ef).component_div(&svd.singular_values);
    let dv_n = &dv - &dv_f;
    let grad = &p * (sys.jt.transpose() * (&sys.jt * &dv - &sys.et) + lambda * &dv_n);
    assert!(grad.amax() < 1e-10, "gradient in the null space {:e}", grad.amax());
}

#[test]
fn the_factored_and_the_truncated_svd_steps_agree() {
    // Full-rank fixed rows take the Cholesky factor of J_f J_f^T; the same rows with a masked (zero) row
    // added take it too, and with one row repeated (rank deficient: the factor is singular) the truncated
    // SVD. The three systems have one solution.
    let (k, m, n) = (12, 6, 20);
    let mut rng = crate::model::Rng::new(5);
    let mut r = |rows, cols| DMatrix::from_fn(rows, cols, |_, _| rng.next_f64() - 0.5);
    let (jt, et, jf, ef) = (r(k, n), r(k, 1).column(0).into_owned(), r(m, n), r(m, 1).column(0).into_owned());
    let stack = |extra: Option<usize>| {
        let mut jf2 = jf.clone().insert_row(m, 0.0);
        let mut ef2 = ef.clone().insert_row(m, 0.0);
        if let Some(i) = extra {
            jf2.set_row(m, &jf.row(i));
            ef2[m] = ef[i];
        }
        System { jt: jt.clone(), et: et.clone(), jf: jf2, ef: ef2 }
    };
    let plain = || System { jt: jt.clone(), et: et.clone(), jf: jf.clone(), ef: ef.clone() };
    // joint 3 with limits -2..2, placed so that the free step would cross one: held there in every system
    let model = body_with_limbs();
    let limits = [super::step::Limit { v: 3, q: 3, bound: crate::ik::limits::bound(&model.joints()[1]) }];
    let mut free = DVector::zeros(n);
    step(&plain(), 1e-3, 0.0, &[], &vec![0.0; n], &mut vec![None; n], &mut free);
    let mut q = vec![0.0; n];
    q[3] = (2.0 - 0.5 * free[3].abs()) * free[3].signum();
    for lambda_f in [0.0, 1e-4] {
        let mut steps = Vec::new();
        // a repeated row counts twice in the damped restoring step: compared undamped only
        let systems =
            if lambda_f == 0.0 { vec![plain(), stack(None), stack(Some(2))] } else { vec![plain(), stack(None)] };
        for sys in systems {
            let mut dv = DVector::zeros(n);
            step(&sys, 1e-3, lambda_f, &limits, &q, &mut vec![None; n], &mut dv);
            steps.push(dv);
        }
        for other in &steps[1..] {
            let d = (other - &steps[0]).amax();
            assert!(d < 1e-9 * (1.0 + steps[0].amax()), "steps differ by {d:e} (lambda_f {lambda_f})");
        }
        assert!((q[3] + steps[0][3]).abs() <= 2.0 + 1e-12, "the held joint stays at its limit");
        assert!((steps[0][3] - free[3]).abs() > 1e-6, "the limit held the joint");
    }
}

#[test]
fn a_solver_checks_its_frames_once_and_its_batch_equals_single_solves() {
    use super::{MultiIkSolver, TargetFrame};
    let m = body_with_limbs();
    let (targets, fixed, q0) = problem_parts(&m);
    let frames: Vec<TargetFrame> =
        targets.iter().map(|t| TargetFrame { frame: t.frame, mask: t.mask, weight: t.weight }).collect();
    let options = MultiIkOptions::default();
    let solver = MultiIkSolver::new(&m, &frames, &fixed, options.clone()).unwrap();
    let poses: Vec<SE3> = targets.iter().map(|t| t.pose).collect();
    let one = solver.solve(&poses, Some(&q0)).unwrap();
    let direct = m.ik_targets(&targets, &fixed, Some(&q0), &options).unwrap();
    assert_eq!(
        (&one.q, one.status, one.iterations, one.restarts),
        (&direct.q, direct.status, direct.iterations, direct.restarts)
    );
    // a batch of three sets, one start for all: each equal to its single solve
    let qs = m.random_configurations(3, 21).unwrap();
    let mut data = m.data();
    let mut sets = Vec::new();
    for q in qs.chunks(m.nq()) {
        sets.extend(frames.iter().map(|f| m.fk_frame(&mut data, q, f.frame).unwrap()));
    }
    let batch = solver.solve_batch(&sets, Some(&q0), &|| false).unwrap();
    assert_eq!(batch.len(), 3);
    for (i, r) in batch.iter().enumerate() {
        let single = solver.solve(&sets[2 * i..2 * i + 2], Some(&q0)).unwrap();
        assert_eq!(r.q, single.q, "solve {i}");
        assert_eq!(r.status, single.status);
    }
    // wrong counts and frames given twice are errors that say so
    let err = solver.solve(&poses[..1], None).unwrap_err().to_string();
    assert!(err.contains("one per target frame"), "{err}");
    let err = solver.solve_batch(&sets[..3], None, &|| false).unwrap_err().to_string();
    assert!(err.contains("whole sets of 2"), "{err}");
    let twice = [frames[0], frames[0]];
    let err = MultiIkSolver::new(&m, &twice, &fixed, options).unwrap_err().to_string();
    assert!(err.contains("twice"), "{err}");
}
