//! The arm's geometry at an analysed pose (shoulder, reach, size, joint
//! axes) and the tests on it: boundary or internal, stretched or folded,
//! aligned axes, and the names "wrist", "elbow" and "shoulder".

use nalgebra::{DMatrix, DVector, Vector3};

use super::{AlignedAxes, Posture, SingularityKind, BOUNDARY_ANGLE_DEG};
use crate::model::JointKind;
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

pub(super) fn geometry(model: &Model, data: &Data) -> Geometry {
    let tip = model.frame_pose_unchecked(data, model.tip()).translation;
    let n = model.nq().min(data.joint_poses.len());
    let mut size = 0.0;
    for i in 0..n {
        let (_, o) = axis_of(data, i);
        let next = if i + 1 < n { axis_of(data, i + 1).1 } else { tip };
        size += (next - o).norm();
    }
    let size = if size > 0.0 { size } else { 1.0 };
    let (z1, o1) = axis_of(data, 0);
    let foot = |p: &Vector3<f64>| o1 + z1 * z1.dot(&(p - o1));
    let (shoulder, normal, reach) = if n >= 2 {
        let (z2, o2) = axis_of(data, 1);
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
    model: &Model,
    data: &Data,
    geo: &Geometry,
    uv: &Vector3<f64>,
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
    let n = model.nq().min(data.joint_poses.len());
    let beyond = (1..n).any(|i| {
        let (_, o) = axis_of(data, i);
        (o - geo.shoulder).dot(&dir) > rn + 1e-6 * geo.size
    });
    let posture = if beyond { Posture::Folded } else { Posture::Stretched };
    (SingularityKind::Boundary, Some(posture), Some(angle))
}

/// Pairs of revolute joints that take part in a dependent combination
/// (component at least a quarter of the largest) with axes within 10 degrees
/// of each other and lines within 5 % of the robot's size.
pub(super) fn aligned_axes(model: &Model, data: &Data, dep: &DMatrix<f64>, size: f64) -> Vec<AlignedAxes> {
    let mut out = Vec::new();
    let n = model.nq().min(dep.nrows());
    for c in 0..dep.ncols() {
        let col = dep.column(c);
        let big = col.amax();
        let involved: Vec<usize> = (0..n)
            .filter(|&i| {
                col[i].abs() >= 0.25 * big && model.joints.get(i).is_some_and(|j| j.kind != JointKind::Prismatic)
            })
            .collect();
        for (a_i, &a) in involved.iter().enumerate() {
            for &b in involved.iter().skip(a_i + 1) {
                let (za, oa) = axis_of(data, a);
                let (zb, ob) = axis_of(data, b);
                let angle = za.cross(&zb).norm().atan2(za.dot(&zb).abs());
                let w = ob - oa;
                let distance = (w - za * za.dot(&w)).norm();
                if angle <= 10f64.to_radians()
                    && distance <= 0.05 * size
                    && !out.iter().any(|x: &AlignedAxes| x.first == a && x.second == b)
                {
                    let wrist_rolls = b == a + 2
                        && model.joints.get(a + 1).is_some_and(|j| j.kind != JointKind::Prismatic)
                        && axis_of(data, a + 1).0.dot(&za).abs() < 0.2;
                    out.push(AlignedAxes { first: a, second: b, angle, distance, wrist_rolls });
                }
            }
        }
    }
    out
}

pub(super) fn recognise(
    n: usize,
    kind: SingularityKind,
    aligned: &[AlignedAxes],
    geo: &Geometry,
    uv: &Vector3<f64>,
) -> Option<&'static str> {
    let wrist_start = n.saturating_sub(3);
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
