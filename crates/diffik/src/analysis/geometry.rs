//! The arm's geometry at an analysed pose (shoulder, reach, size, joint
//! axes) and the tests on it: boundary or internal, stretched or folded,
//! aligned axes, and the names "wrist", "elbow" and "shoulder".

use nalgebra::{DMatrix, DVector, Vector3};

use super::{AlignedAxes, Posture, SingularityKind, BOUNDARY_ANGLE_DEG};
use crate::model::{FrameId, JointKind};
use crate::{Data, Model};

/// Joint axes and the geometry of the arm at one pose, from `Data`.
pub(super) struct Geometry {
    pub(super) tip: Vector3<f64>,
    pub(super) shoulder: Vector3<f64>,
    pub(super) reach: Vector3<f64>,
    pub(super) size: f64,
    /// Unit normal of the plane through the first axis parallel to the
    /// second (None when they are parallel or n < 2).
    pub(super) shoulder_normal: Option<Vector3<f64>>,
}

/// The linear part (3-vector, base axes) of a direction in the task's rows.
pub(super) fn linear_part(task_rows: &[usize], u: &DVector<f64>) -> Vector3<f64> {
    let mut v = Vector3::zeros();
    for (i, &r) in task_rows.iter().enumerate() {
        if r < 3 {
            v[r] = u[i];
        }
    }
    v
}

pub(super) fn axis_of(data: &Data, i: usize) -> (Vector3<f64>, Vector3<f64>) {
    match data.joint_poses.get(i) {
        Some(t) => (Vector3::new(t.rotation[(0, 2)], t.rotation[(1, 2)], t.rotation[(2, 2)]), t.translation),
        None => (Vector3::z(), Vector3::zeros()),
    }
}

pub(super) fn geometry(model: &Model, data: &Data, frame: FrameId, arm: &[(usize, usize)]) -> Geometry {
    let tip = model.frame_pose_unchecked(data, frame).translation;
    let n = arm.len();
    let axis = |k: usize| axis_of(data, arm[k].0);
    let mut size = 0.0;
    for k in 0..n {
        let (_, o) = axis(k);
        let next = if k + 1 < n { axis(k + 1).1 } else { tip };
        size += (next - o).norm();
    }
    let size = if size > 0.0 { size } else { 1.0 };
    let (z1, o1) = if n > 0 { axis(0) } else { (Vector3::z(), Vector3::zeros()) };
    let foot = |p: &Vector3<f64>| o1 + z1 * z1.dot(&(p - o1));
    let (shoulder, normal, reach) = if n >= 2 {
        let (z2, o2) = axis(1);
        let cross = z1.cross(&z2);
        let cn = cross.norm();
        let shoulder = if cn > 1e-9 {
            // point of axis 1 nearest to axis 2
            let w0 = o1 - o2;
            let (b, dd, e) = (z1.dot(&z2), z1.dot(&w0), z2.dot(&w0));
            let denom = 1.0 - b * b;
            let t = (b * e - dd) / denom;
            o1 + z1 * t
        } else {
            foot(&tip)
        };
        let r = tip - shoulder;
        let reach = r - z2 * z2.dot(&r);
        (shoulder, if cn > 1e-9 { Some(cross / cn) } else { None }, reach)
    } else {
        let s = foot(&tip);
        (s, None, tip - s)
    };
    Geometry { tip, shoulder, reach, size, shoulder_normal: normal }
}

pub(super) fn classify(
    data: &Data,
    geo: &Geometry,
    uv: &Vector3<f64>,
    arm: &[(usize, usize)],
) -> (SingularityKind, Option<Posture>, Option<f64>) {
    let un = uv.norm();
    let rn = geo.reach.norm();
    if rn <= 1e-6 * geo.size || un <= 1e-12 {
        return (SingularityKind::Internal, None, None);
    }
    let cos = (uv.dot(&geo.reach) / (un * rn)).abs().min(1.0);
    let angle = cos.acos();
    if un * un < 0.5 || angle > BOUNDARY_ANGLE_DEG.to_radians() {
        return (SingularityKind::Internal, None, Some(angle));
    }
    let dir = geo.reach / rn;
    let beyond = arm.iter().skip(1).any(|&(j, _)| {
        let (_, o) = axis_of(data, j);
        (o - geo.shoulder).dot(&dir) > rn + 1e-6 * geo.size
    });
    let posture = if beyond { Posture::Folded } else { Posture::Stretched };
    (SingularityKind::Boundary, Some(posture), Some(angle))
}

/// Pairs of revolute joints of the arm that take part in a dependent
/// combination (component at least a quarter of the largest) with axes
/// within 10 degrees of each other and lines within 5 % of the robot's size;
/// each named by its Jacobian column.
pub(super) fn aligned_axes(
    model: &Model,
    data: &Data,
    dep: &DMatrix<f64>,
    size: f64,
    arm: &[(usize, usize)],
) -> Vec<AlignedAxes> {
    let mut out = Vec::new();
    let revolute = |k: usize| model.joints[arm[k].0].kind != JointKind::Prismatic;
    for c in 0..dep.ncols() {
        let col = dep.column(c);
        let big = col.amax();
        // positions along the arm
        let involved: Vec<usize> = (0..arm.len())
            .filter(|&k| col.get(arm[k].1).is_some_and(|x| x.abs() >= 0.25 * big) && revolute(k))
            .collect();
        for (a_i, &a) in involved.iter().enumerate() {
            for &b in involved.iter().skip(a_i + 1) {
                let (za, oa) = axis_of(data, arm[a].0);
                let (zb, ob) = axis_of(data, arm[b].0);
                let angle = za.cross(&zb).norm().atan2(za.dot(&zb).abs());
                let w = ob - oa;
                let distance = (w - za * za.dot(&w)).norm();
                let (first, second) = (arm[a].1, arm[b].1);
                if angle <= 10f64.to_radians()
                    && distance <= 0.05 * size
                    && !out.iter().any(|x: &AlignedAxes| x.first == first && x.second == second)
                {
                    let wrist_rolls =
                        b == a + 2 && revolute(a + 1) && axis_of(data, arm[a + 1].0).0.dot(&za).abs() < 0.2;
                    out.push(AlignedAxes { first, second, angle, distance, wrist_rolls });
                }
            }
        }
    }
    out
}

pub(super) fn recognise(
    arm: &[(usize, usize)],
    kind: SingularityKind,
    aligned: &[AlignedAxes],
    geo: &Geometry,
    uv: &Vector3<f64>,
) -> Option<&'static str> {
    // the column of the arm's third joint from the frame
    let wrist_start = arm.len().checked_sub(3).map_or(0, |k| arm[k].1);
    if aligned.iter().any(|a| a.wrist_rolls && a.first >= wrist_start) {
        return Some("wrist");
    }
    if kind == SingularityKind::Boundary {
        return Some("elbow");
    }
    if let Some(normal) = geo.shoulder_normal {
        let off = (geo.tip - geo.shoulder).dot(&normal).abs();
        if uv.norm_squared() >= 0.5 && off <= 1e-2 * geo.size {
            return Some("shoulder");
        }
    }
    None
}
