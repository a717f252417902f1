//! The MPC refuses the QP controller's whole-body tasks (a centre of mass,
//! a relative frame, a posture of some joints) with an error that names
//! them, instead of planning with tasks it does not model.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use std::sync::Arc;

use diffik::control::{ComTask, FrameTask, MpcController, MpcOptions, QpTask, RelativeTask};
use diffik::robots;

#[test]
fn the_mpc_refuses_whole_body_tasks() {
    let model = Arc::new(robots::panda().unwrap());
    let q = model.neutral();
    let tip = model.tip();
    let pose = model.fk(&mut model.data(), &q).unwrap();
    let base = model.frame_id(&model.base_frame().name.clone()).unwrap();
    let refused = [
        ("ComTask", QpTask::Com(ComTask::new(1.0, 1.0))),
        (
            "RelativeTask",
            QpTask::Relative(RelativeTask { task: FrameTask::new(tip, pose, 1.0), root: base, cost: [1.0; 6] }),
        ),
        ("posture_of", QpTask::posture_of(&model, &[model.joints()[0].name.as_str()], q.clone(), 1.0, 1.0).unwrap()),
    ];
    for (name, task) in refused {
        let mut options = MpcOptions::defaults(&model).unwrap();
        options.tasks.push(task);
        let Err(err) = MpcController::new(model.clone(), options) else { panic!("the MPC took a {name}") };
        let message = err.to_string();
        assert!(message.contains(name), "the error does not name {name}: {message}");
        assert!(message.contains("QpController"), "the error does not say what takes it: {message}");
    }
    // the defaults themselves are still taken
    assert!(MpcController::new(model.clone(), MpcOptions::defaults(&model).unwrap()).is_ok());
}
