//! The model's structure as data: joint placements and frame placements
//! rebuild forward kinematics, so another program (a simulator) can be given
//! the same chain.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

mod common;

use common::{assert_pose_close, cases, random_q, Rng, SEED};
use diffik::{robots, JointKind, SE3};
use nalgebra::{Matrix3, Vector3};

/// `M(q)` of one joint about (along) its internal z axis.
fn motion(kind: JointKind, q: f64) -> SE3 {
    let (s, c) = q.sin_cos();
    let rz = Matrix3::new(c, -s, 0.0, s, c, 0.0, 0.0, 0.0, 1.0);
    match kind {
        JointKind::Revolute | JointKind::Continuous => SE3::new(rz, Vector3::zeros()),
        JointKind::Prismatic => SE3::new(Matrix3::identity(), Vector3::new(0.0, 0.0, q)),
        JointKind::Helical { pitch } => SE3::new(rz, Vector3::new(0.0, 0.0, pitch * q)),
        other => panic!("the built-ins have one-value joints only, not {}", other.name()),
    }
}

#[test]
fn joint_and_frame_placements_rebuild_forward_kinematics() {
    let mut rng = Rng::new(SEED);
    for name in robots::NAMES {
        let model = robots::by_name(name).unwrap();
        assert_eq!(model.joint_placements().len(), model.nq());
        let mut data = model.data();
        let mut poses = Vec::new();
        for _ in 0..cases() {
            let q = random_q(&model, &mut rng);
            model.fk_all(&mut data, &q, &mut poses).unwrap();
            let mut joints = Vec::new();
            let mut t = SE3::identity();
            for ((placement, joint), &qi) in model.joint_placements().iter().zip(model.joints()).zip(&q) {
                t = t.mul(placement).mul(&motion(joint.kind, qi));
                joints.push(t);
            }
            for (frame, want) in model.frames().iter().zip(&poses) {
                let parent = frame.parent_joint.map_or(SE3::identity(), |j| joints[j]);
                assert_pose_close(&parent.mul(frame.placement()), want, 1e-12, &format!("{name}: {}", frame.name));
            }
        }
    }
}
