//! Retargeting the QP controller's tasks between steps: the frame tasks by
//! their count, and any task by its place in the task list (levels in
//! order), with the target its kind takes.

use nalgebra::{Vector3, Vector6};

use super::super::qp_tasks::QpTask;
use super::super::task::FrameTask;
use super::QpController;
use crate::error::{check_finite, Error, Result};
use crate::spatial::SE3;

/// A new target for one task of a [`QpController`].
#[derive(Debug, Clone, PartialEq)]
pub enum TaskTarget {
    /// A frame task's pose (world) and twist `[v; w]` (m/s, rad/s, world
    /// axes), or a relative frame task's (in its root's frame and axes).
    Pose(SE3, Vector6<f64>),
    /// A centre-of-mass task's position (m, world) and velocity (m/s).
    Com(Vector3<f64>, Vector3<f64>),
    /// A posture task's reference configuration (nq).
    Posture(Vec<f64>),
}

impl QpController {
    /// Sets the target pose and twist of frame task `k`, counting the frame
    /// tasks of every level in order (0 is the first, the one
    /// [`Controller::set_target`](super::super::Controller::set_target) sets).
    pub fn set_task_target(&mut self, k: usize, pose: SE3, twist: Vector6<f64>) -> Result<()> {
        check_finite("task twist", twist.as_slice())?;
        let frames = self.levels.iter_mut().flat_map(|l| l.tasks.iter_mut()).filter_map(|t| match t {
            QpTask::Frame { task, .. } => Some(task),
            _ => None,
        });
        set_frame_target(frames, k, pose, twist)
    }

    /// Sets the target of task `index`, counting every task of every level
    /// in order (as [`QpController::levels`] lists them): a pose for a
    /// frame or relative frame task, a position for the centre of mass, a
    /// configuration for a posture task.
    ///
    /// # Errors
    /// No task `index`, a target of another kind than the task's (the
    /// kinds named), a non-finite twist or velocity, a reference of the
    /// wrong size or with a non-unit quaternion.
    pub fn set_target_of(&mut self, index: usize, target: TaskTarget) -> Result<()> {
        let model = self.model.clone();
        let count = self.levels.iter().map(|l| l.tasks.len()).sum::<usize>();
        let Some(task) = self.levels.iter_mut().flat_map(|l| l.tasks.iter_mut()).nth(index) else {
            return Err(Error::invalid(
                "task",
                format!("task {index} does not exist; this controller has {count} (0 is the first, levels in order)"),
            ));
        };
        match (task, target) {
            (QpTask::Frame { task, .. }, TaskTarget::Pose(pose, twist))
            | (
                QpTask::Relative(super::super::relative_task::RelativeTask { task, .. }),
                TaskTarget::Pose(pose, twist),
            ) => {
                check_finite("task twist", twist.as_slice())?;
                task.target = pose;
                task.target_twist = twist;
            }
            (QpTask::Com(t), TaskTarget::Com(c, v)) => {
                check_finite("CoM target", c.as_slice())?;
                check_finite("CoM target velocity", v.as_slice())?;
                t.target = Some(c);
                t.target_velocity = v;
            }
            (QpTask::Posture { q_ref, .. } | QpTask::PostureOf { q_ref, .. }, TaskTarget::Posture(q)) => {
                model.check_configuration(&q)?;
                *q_ref = q;
            }
            (task, target) => {
                let wants = match task {
                    QpTask::Frame { .. } | QpTask::Relative(_) => "a pose (4, 4) and twist",
                    QpTask::Com(_) => "a centre-of-mass position (3,)",
                    QpTask::Posture { .. } | QpTask::PostureOf { .. } => "a configuration (nq,)",
                    _ => "no target (it has none)",
                };
                let given = match target {
                    TaskTarget::Pose(..) => "a pose",
                    TaskTarget::Com(..) => "a position",
                    TaskTarget::Posture(_) => "a configuration",
                };
                return Err(Error::invalid("target", format!("task {index} takes {wants}, and was given {given}")));
            }
        }
        Ok(())
    }
}

/// Points the `k`-th of `frames` at `pose` moving with `twist`; an error
/// naming how many there are when there is no `k`-th.
pub(crate) fn set_frame_target<'a>(
    frames: impl Iterator<Item = &'a mut FrameTask>,
    k: usize,
    pose: SE3,
    twist: Vector6<f64>,
) -> Result<()> {
    let mut count = 0;
    for (i, task) in frames.enumerate() {
        if i == k {
            task.target = pose;
            task.target_twist = twist;
            return Ok(());
        }
        count += 1;
    }
    Err(Error::invalid(
        "task",
        format!("frame task {k} does not exist; this controller has {count} (0 is the first, in the order given)"),
    ))
}
