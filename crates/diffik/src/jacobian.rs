//! Geometric and analytical Jacobians, `6 x nv`, rows `[v; w]`.

use nalgebra::{Matrix3xX, Matrix6xX, Vector3};

use crate::error::{Error, Result};
use crate::model::{FrameId, JointKind};
use crate::spatial::{euler_rate_matrix_inverse, matrix_to_euler, EulerConvention, SE3};
use crate::{Data, Model};

/// In which frame a Jacobian expresses the tip's velocity.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Reference {
    /// Velocity of the frame's origin and angular velocity, both in base
    /// axes (the J of the lecture notes; Pinocchio's LOCAL_WORLD_ALIGNED).
    #[default]
    World,
    /// The same twist in the frame's own axes (Modern Robotics' body Jacobian).
    Body,
    /// The twist at the base origin, in base axes (Modern Robotics' space
    /// Jacobian; Pinocchio's WORLD).
    Space,
}

impl Reference {
    /// The names [`Reference::parse`] takes, diffik's first, then
    /// Pinocchio's that mean the same.
    pub const NAMES: [&'static str; 5] = ["world", "body", "space", "local", "local_world_aligned"];

    /// Parses a reference name: diffik's `"world"` (tip origin, base axes),
    /// `"body"`, `"space"`, or Pinocchio's names where they mean the same:
    /// `LOCAL` (= body) and `LOCAL_WORLD_ALIGNED` (= world), in either case.
    /// Pinocchio's `WORLD` is diffik's `"space"`, not `"world"`: an upper-
    /// or mixed-case "world" is therefore refused with that explanation
    /// rather than guessed.
    pub fn parse(name: &str) -> Result<Self> {
        if name != "world" && name.eq_ignore_ascii_case("world") {
            return Err(Error::invalid(
                "reference",
                format!(
                    "'{name}' is ambiguous: Pinocchio's WORLD is the twist at the base origin, which diffik calls \
                     'space'; diffik's 'world' (tip origin, base axes) is Pinocchio's LOCAL_WORLD_ALIGNED. \
                     Pass 'space' or 'world'"
                ),
            ));
        }
        match name.to_ascii_lowercase().as_str() {
            "world" | "local_world_aligned" => Ok(Self::World),
            "body" | "local" => Ok(Self::Body),
            "space" => Ok(Self::Space),
            _ => Err(Error::UnknownName {
                kind: "reference",
                name: name.to_string(),
                available: Self::NAMES.iter().map(|s| s.to_string()).collect(),
            }),
        }
    }
}

impl Model {
    /// Jacobian of the tip frame at `q`, `6 x nv`.
    pub fn jacobian<'d>(&self, data: &'d mut Data, q: &[f64], reference: Reference) -> Result<&'d Matrix6xX<f64>> {
        self.frame_jacobian(data, q, self.tip, reference)
    }

    /// Jacobian of `frame` at `q`, `6 x nv`; columns of joints that do not
    /// move the frame are zero.
    pub fn frame_jacobian<'d>(
        &self,
        data: &'d mut Data,
        q: &[f64],
        frame: FrameId,
        reference: Reference,
    ) -> Result<&'d Matrix6xX<f64>> {
        self.check_configuration(q)?;
        self.check_data(data)?;
        self.check_frame(frame)?;
        self.fk_frame_joints(data, q, frame);
        self.jacobian_from_poses(data, frame, reference);
        Ok(&data.jacobian)
    }

    /// Analytical Jacobian of `frame`: rows `[v; a_dot]` with `a` the Euler
    /// angles of the frame's orientation, so `[p_dot; a_dot] = J_A q_dot`.
    /// Fails at gimbal lock, where the rate map is singular.
    pub fn analytical_jacobian<'d>(
        &self,
        data: &'d mut Data,
        q: &[f64],
        frame: FrameId,
        convention: EulerConvention,
    ) -> Result<&'d Matrix6xX<f64>> {
        self.frame_jacobian(data, q, frame, Reference::World)?;
        let pose = self.frame_pose_unchecked(data, frame);
        let angles = matrix_to_euler(&pose.rotation, convention);
        let e_inv = euler_rate_matrix_inverse(&angles, convention)?;
        for mut col in data.jacobian.column_iter_mut() {
            let w = Vector3::new(col[3], col[4], col[5]);
            let rates = e_inv * w;
            col[3] = rates[0];
            col[4] = rates[1];
            col[5] = rates[2];
        }
        Ok(&data.jacobian)
    }

    /// Jacobian of the world velocity of a point rigidly attached to `frame`,
    /// `3 x nv` into `out`: `p_dot = J_p q_dot` (m/s, base axes). `point` is
    /// where the point is now, in base coordinates (m), so it need not be the
    /// frame's origin (a witness point on a link's surface, an elbow).
    ///
    /// Reads the joint poses of the last [`Model::forward_kinematics`] (or
    /// `fk`/`jacobian` call) in `data`: call one of those at `q` first.
    /// Columns of joints that do not move `frame` are zero.
    pub fn point_jacobian(
        &self,
        data: &Data,
        frame: FrameId,
        point: &Vector3<f64>,
        out: &mut Matrix3xX<f64>,
    ) -> Result<()> {
        self.check_data(data)?;
        self.check_frame(frame)?;
        if out.ncols() != self.nv() {
            return Err(Error::SizeMismatch {
                what: "columns of the point Jacobian (nv)".into(),
                expected: self.nv(),
                got: out.ncols(),
            });
        }
        if !point.iter().all(|v| v.is_finite()) {
            return Err(Error::invalid("point", "the point must be finite (base coordinates, m)"));
        }
        self.point_jacobian_unchecked(data, frame, point, out);
        Ok(())
    }

    /// [`Model::point_jacobian`] without the checks, for hot loops.
    pub(crate) fn point_jacobian_unchecked(
        &self,
        data: &Data,
        frame: FrameId,
        point: &Vector3<f64>,
        out: &mut Matrix3xX<f64>,
    ) {
        if self.is_plain_chain() {
            let moving = self.joints_moving(frame);
            for i in 0..moving {
                out.set_column(i, &point_column(&self.joints[i].kind, &data.joint_poses[i], point));
            }
            for i in moving..self.nv() {
                out.column_mut(i).fill(0.0);
            }
            return;
        }
        out.fill(0.0);
        for &i in self.frame_support(frame) {
            self.for_each_axis(i, &data.joint_poses[i], point, |column, v, _, scale| {
                let mut col = out.column_mut(column);
                col += v * scale;
            });
        }
    }

    /// Calls `add(column, v, w, factor)` for each velocity entry of joint
    /// `i` whose moving frame is at `t`: `(v, w)` is the velocity of the
    /// point `at` (base coordinates) and the angular velocity per unit rate,
    /// `factor` a mimic joint's multiplier (1 otherwise). A one-value joint
    /// gives its one column straight from its z axis.
    #[inline(always)]
    pub(crate) fn for_each_axis(
        &self,
        i: usize,
        t: &SE3,
        at: &Vector3<f64>,
        mut add: impl FnMut(usize, Vector3<f64>, Vector3<f64>, f64),
    ) {
        let joint = &self.joints[i];
        if joint.kind.is_one_value() {
            let (v, w) = one_value_velocity(&joint.kind, t, at);
            add(self.layout.idx_v[i], v, w, joint.mimic.map_or(1.0, |m| m.multiplier));
            return;
        }
        let (axes, count) = self.joint_axes(i, t);
        for (column, axis, scale) in axes.iter().take(count) {
            let (v, w) = axis.velocity_at(at);
            add(*column, v, w, *scale);
        }
    }

    /// The motion axes of joint `i` whose moving frame is at `t`: for each
    /// velocity entry it drives, `(column of v, axis, factor)` (the factor
    /// is a mimic joint's multiplier, 1 otherwise).
    #[inline]
    pub(crate) fn joint_axes(&self, i: usize, t: &SE3) -> ([(usize, Axis, f64); 6], usize) {
        let joint = &self.joints[i];
        let b = self.layout.idx_v[i];
        let r = &t.rotation;
        let o = t.translation;
        let e = |k: usize| Vector3::new(r[(0, k)], r[(1, k)], r[(2, k)]);
        let mut out = [(0, Axis::Translation(Vector3::zeros()), 0.0); 6];
        let count = match joint.kind {
            JointKind::FreeFlyer => {
                for k in 0..3 {
                    out[k] = (b + k, Axis::Translation(e(k)), 1.0);
                    out[3 + k] = (b + 3 + k, Axis::Rotation(e(k), o), 1.0);
                }
                6
            }
            JointKind::Planar => {
                out[0] = (b, Axis::Translation(e(0)), 1.0);
                out[1] = (b + 1, Axis::Translation(e(1)), 1.0);
                out[2] = (b + 2, Axis::Rotation(e(2), o), 1.0);
                3
            }
            JointKind::Spherical => {
                for (k, slot) in out.iter_mut().take(3).enumerate() {
                    *slot = (b + k, Axis::Rotation(e(k), o), 1.0);
                }
                3
            }
            kind => {
                let scale = joint.mimic.map_or(1.0, |m| m.multiplier);
                let axis = match kind {
                    JointKind::Prismatic => Axis::Translation(e(2)),
                    JointKind::Helical { pitch } => Axis::Screw(e(2), o, pitch),
                    _ => Axis::Rotation(e(2), o),
                };
                out[0] = (b, axis, scale);
                1
            }
        };
        (out, count)
    }

    /// Fills `data.jacobian` from the joint poses already in `data`.
    pub(crate) fn jacobian_from_poses(&self, data: &mut Data, frame: FrameId, reference: Reference) {
        let Data { joint_poses, jacobian, .. } = data;
        self.jacobian_of_poses(joint_poses, frame, reference, jacobian);
    }

    /// The Jacobian of `frame` (`6 x nv`) into `out` from the joint poses
    /// `poses` (those of [`Model::forward_kinematics`]).
    #[inline]
    pub(crate) fn jacobian_of_poses(
        &self,
        poses: &[SE3],
        frame: FrameId,
        reference: Reference,
        out: &mut Matrix6xX<f64>,
    ) {
        let p = match self.frames[frame.0].parent_joint {
            Some(j) => poses[j].mul(&self.frames[frame.0].offset),
            None => self.frames[frame.0].offset,
        };
        if self.is_plain_chain() {
            // Cut to one length, so that the loop indexes without bounds checks.
            let moving = self.joints_moving(frame).min(poses.len()).min(self.joints.len()).min(out.ncols());
            let (columns, rest) = out.as_mut_slice().split_at_mut(6 * moving);
            for ((col, t), joint) in columns.chunks_exact_mut(6).zip(&poses[..moving]).zip(&self.joints[..moving]) {
                col.copy_from_slice(&twist_column(&joint.kind, t, &p, reference));
            }
            rest.fill(0.0);
            return;
        }
        out.fill(0.0);
        let n = poses.len().min(self.joints.len());
        let nv = out.ncols();
        let columns = out.as_mut_slice();
        for &i in self.frame_support(frame).iter().filter(|&&i| i < n) {
            self.for_each_axis(i, &poses[i], &p.translation, |column, v, w, scale| {
                if column >= nv {
                    return;
                }
                let twist = express(v, w, &p, reference);
                for (x, t) in columns[6 * column..6 * column + 6].iter_mut().zip(twist) {
                    *x += scale * t;
                }
            });
        }
    }
}

/// `dJ/dq_k` of a world Jacobian (tip origin, base axes; [`Reference::World`])
/// into `out` (`6 x n`), from `J` alone: with `v_c`, `w_c` the linear and
/// angular parts of column `c` (`w_c` is the joint's axis for a revolute
/// joint, zero for a prismatic one),
///
/// - `c > k`: `dJ_c/dq_k = [w_k x v_c; w_k x w_c]` (joint k turns column c),
/// - `c <= k`: `dJ_c/dq_k = [w_c x v_k; 0]` (joint k moves the tip),
///
/// so `J_dot = sum_k dJ/dq_k q_dot_k`. Errors: `k >= n`.
pub fn world_jacobian_derivative(j: &Matrix6xX<f64>, k: usize, out: &mut Matrix6xX<f64>) -> Result<()> {
    let n = j.ncols();
    if k >= n || out.ncols() != n {
        return Err(Error::SizeMismatch {
            what: format!("columns (joint index {k} must be below them)"),
            expected: n,
            got: out.ncols().min(k),
        });
    }
    let vk = Vector3::new(j[(0, k)], j[(1, k)], j[(2, k)]);
    let wk = Vector3::new(j[(3, k)], j[(4, k)], j[(5, k)]);
    for c in 0..n {
        let vc = Vector3::new(j[(0, c)], j[(1, c)], j[(2, c)]);
        let wc = Vector3::new(j[(3, c)], j[(4, c)], j[(5, c)]);
        let (dv, dw) = if c > k { (wk.cross(&vc), wk.cross(&wc)) } else { (wc.cross(&vk), Vector3::zeros()) };
        let mut col = out.column_mut(c);
        col[0] = dv.x;
        col[1] = dv.y;
        col[2] = dv.z;
        col[3] = dw.x;
        col[4] = dw.y;
        col[5] = dw.z;
    }
    Ok(())
}

/// Velocity of the point `point` (base coordinates) per unit rate of a joint
/// of kind `kind` whose internal frame is at `t` (its axis the z column).
#[inline(always)]
fn point_column(kind: &JointKind, t: &SE3, point: &Vector3<f64>) -> Vector3<f64> {
    let z = Vector3::new(t.rotation[(0, 2)], t.rotation[(1, 2)], t.rotation[(2, 2)]);
    match kind {
        JointKind::Prismatic => z,
        JointKind::Helical { pitch } => z.cross(&(point - t.translation)) + z * *pitch,
        _ => z.cross(&(point - t.translation)),
    }
}

/// The Jacobian column `[v; w]` of a one-value joint of kind `kind` at `t`
/// for the frame at `p`, in `reference`.
#[inline(always)]
fn twist_column(kind: &JointKind, t: &SE3, p: &SE3, reference: Reference) -> [f64; 6] {
    let (v, w) = one_value_velocity(kind, t, &p.translation);
    express(v, w, p, reference)
}

/// The velocity `(v, w)` of the point `at` (base coordinates) per unit rate
/// of a one-value joint of kind `kind` whose internal frame is at `t`.
#[inline(always)]
fn one_value_velocity(kind: &JointKind, t: &SE3, at: &Vector3<f64>) -> (Vector3<f64>, Vector3<f64>) {
    let z = Vector3::new(t.rotation[(0, 2)], t.rotation[(1, 2)], t.rotation[(2, 2)]);
    match kind {
        JointKind::Prismatic => (z, Vector3::zeros()),
        JointKind::Helical { pitch } => (z.cross(&(at - t.translation)) + z * *pitch, z),
        _ => (z.cross(&(at - t.translation)), z),
    }
}

/// A motion a joint's velocity entry drives, in base coordinates.
#[derive(Debug, Clone, Copy)]
pub(crate) enum Axis {
    /// A rotation about the unit axis through the point.
    Rotation(Vector3<f64>, Vector3<f64>),
    /// A translation along the unit axis.
    Translation(Vector3<f64>),
    /// A rotation about the axis through the point with `pitch` m/rad along it.
    Screw(Vector3<f64>, Vector3<f64>, f64),
}

impl Axis {
    /// The velocity `(v, w)` of the point `at` per unit rate.
    #[inline(always)]
    pub(crate) fn velocity_at(&self, at: &Vector3<f64>) -> (Vector3<f64>, Vector3<f64>) {
        match *self {
            Axis::Rotation(a, o) => (a.cross(&(at - o)), a),
            Axis::Translation(a) => (a, Vector3::zeros()),
            Axis::Screw(a, o, pitch) => (a.cross(&(at - o)) + a * pitch, a),
        }
    }
}

/// The twist `(v, w)` of the frame at `p` (origin velocity, base axes) in `reference`.
#[inline(always)]
fn express(v: Vector3<f64>, w: Vector3<f64>, p: &SE3, reference: Reference) -> [f64; 6] {
    let tip = p.translation;
    let (v, w) = match reference {
        Reference::World => (v, w),
        Reference::Body => (p.rotation.tr_mul(&v), p.rotation.tr_mul(&w)),
        Reference::Space => (v + tip.cross(&w), w),
    };
    [v.x, v.y, v.z, w.x, w.y, w.z]
}
