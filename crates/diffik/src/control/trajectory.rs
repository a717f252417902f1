//! Cartesian trajectories: a geometric [`Path`] (a straight line with the
//! orientation turned at a constant rate about one axis, or an arc of a
//! circle at a constant orientation) followed in time by a [`TimeScaling`]
//! of its parameter `s` in `[0, 1]`.
//!
//! A [`Sample`] at time `t` holds the pose, the twist `[v; w]` (m/s, rad/s,
//! base axes, `v` the velocity of the tool origin) and its time derivative
//! `[a; alpha]`: the `x_d`, `x_dot_d` a controller tracks.

use nalgebra::{Vector3, Vector6};

use crate::error::{check_finite, readable, Error, Result};
use crate::spatial::{check_pose, exp_so3, log_so3, SE3};

/// Largest angle a circle may sweep (rad, either sign): a million radians,
/// about 159,000 turns. Beyond it `angle * s` loses the precision of the
/// pose, and the centripetal term `r angle^2` soon overflows.
pub const MAX_CIRCLE_ANGLE: f64 = 1e6;

/// A geometric path of the tool, parametrised by `s` in `[0, 1]`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Path {
    /// From `start` to `end`: the origin on the straight segment, the
    /// rotation `R0 exp(s w)` with `w = log(R0^T R1)` (slerp).
    Line {
        /// Pose at `s = 0`.
        start: SE3,
        /// Pose at `s = 1`.
        end: SE3,
    },
    /// An arc about the axis through `center` along the unit `axis`
    /// (right-handed), from `start` through the angle `angle` (rad, either
    /// sign; `2 pi` is a full circle); the orientation stays that of `start`.
    Circle {
        /// Pose at `s = 0`; its origin lies on the circle.
        start: SE3,
        /// A point on the circle's axis (m, base frame).
        center: Vector3<f64>,
        /// Direction of the axis (normalised when the trajectory is made).
        axis: Vector3<f64>,
        /// Angle swept (rad).
        angle: f64,
    },
}

/// How the path parameter `s` moves from 0 to 1 in time.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum TimeScaling {
    /// The fifth-order polynomial `s = 10 r^3 - 15 r^4 + 6 r^5`, `r = t / T`:
    /// zero velocity and acceleration at both ends, over `duration` seconds.
    Quintic {
        /// `T`, s.
        duration: f64,
    },
    /// Constant acceleration, cruise, constant deceleration (a triangle when
    /// the path is too short to reach the cruise speed), with the tool's
    /// linear speed at most `v_max` (m/s) and acceleration `a_max` (m/s^2),
    /// and its angular ones at most `w_max` (rad/s) and `alpha_max`
    /// (rad/s^2): whichever bound is tighter for this path sets the profile.
    Trapezoidal {
        /// Largest linear speed, m/s.
        v_max: f64,
        /// Largest linear acceleration, m/s^2.
        a_max: f64,
        /// Largest angular speed, rad/s.
        w_max: f64,
        /// Largest angular acceleration, rad/s^2.
        alpha_max: f64,
    },
}

/// The desired state at one instant.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sample {
    /// Time, s.
    pub t: f64,
    /// Pose of the tool in the base frame.
    pub pose: SE3,
    /// `[v; w]`: velocity of the tool origin and angular velocity, base axes.
    pub twist: Vector6<f64>,
    /// `[a; alpha]`: the time derivative of `twist`.
    pub acceleration: Vector6<f64>,
}

/// A [`Path`] followed with a [`TimeScaling`]; immutable, sampled at any `t`
/// (held at the ends outside `[0, duration]`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Trajectory {
    path: Path,
    /// Body-frame rotation vector of the line, `log(R0^T R1)`.
    turn: Vector3<f64>,
    /// Largest `s_dot` and `s_ddot` (trapezoid), or 0 for the quintic.
    s_dot_max: f64,
    s_ddot_max: f64,
    duration: f64,
    quintic: bool,
}

impl Trajectory {
    /// A trajectory along `path` timed by `timing`. Errors: poses that are
    /// not rigid, non-finite or non-positive bounds, a zero circle axis, a
    /// circle start on its axis, a circle angle beyond
    /// [`MAX_CIRCLE_ANGLE`], and bounds or a duration that make the motion
    /// take forever or its speed or acceleration overflow (a subnormal
    /// `a_max`, a quintic of `1e-200` s): a trajectory never samples NaN.
    pub fn new(path: Path, timing: TimeScaling) -> Result<Self> {
        let path = checked_path(path)?;
        // (length, turn, body rotation vector, centripetal factor r angle^2)
        let (length, turn_angle, turn, centripetal) = match &path {
            Path::Line { start, end } => {
                let w = log_so3(&(start.rotation.transpose() * end.rotation));
                ((end.translation - start.translation).norm(), w.norm(), w, 0.0)
            }
            Path::Circle { start, center, axis, angle } => {
                let radius = radial(&start.translation, center, axis).norm();
                (radius * angle.abs(), 0.0, Vector3::zeros(), radius * angle * angle)
            }
        };
        if !(length.is_finite() && centripetal.is_finite()) {
            return Err(Error::invalid(
                "path",
                format!(
                    "its length ({} m) or its centripetal term (radius x angle^2 = {} m) overflows; \
                     keep the poses and the circle's centre within a range whose distances are finite",
                    readable(length),
                    readable(centripetal)
                ),
            ));
        }
        let mut t = Trajectory { path, turn, s_dot_max: 0.0, s_ddot_max: 0.0, duration: 0.0, quintic: false };
        match timing {
            TimeScaling::Quintic { duration } => {
                positive("duration", duration)?;
                t.duration = duration;
                t.quintic = true;
            }
            TimeScaling::Trapezoidal { v_max, a_max, w_max, alpha_max } => {
                let bounds = [("v_max", v_max), ("a_max", a_max), ("w_max", w_max), ("alpha_max", alpha_max)];
                for (name, v) in bounds {
                    positive(name, v)?;
                }
                // s_dot <= v_max / L and w_max / theta; likewise for s_ddot
                let bound = |linear: f64, angular: f64| {
                    let a = if length > 0.0 { linear / length } else { f64::INFINITY };
                    let b = if turn_angle > 0.0 { angular / turn_angle } else { f64::INFINITY };
                    a.min(b)
                };
                let (vd, ad) = (bound(v_max, w_max), bound(a_max, alpha_max));
                if vd.is_infinite() || ad.is_infinite() {
                    // a path that neither moves nor turns takes no time
                    t.duration = 0.0;
                } else if vd * vd / ad >= 1.0 {
                    // triangle: accelerate to s = 1/2, decelerate
                    t.s_dot_max = ad.sqrt();
                    t.s_ddot_max = ad;
                    t.duration = 2.0 / ad.sqrt();
                } else {
                    t.s_dot_max = vd;
                    t.s_ddot_max = ad;
                    t.duration = 1.0 / vd + vd / ad;
                }
                if !t.duration.is_finite() {
                    // the tighter bound of a pair underflowed to 0 once divided by the path
                    let per_path = |linear: f64, angular: f64| {
                        let a = if length > 0.0 { linear / length } else { f64::INFINITY };
                        let b = if turn_angle > 0.0 { angular / turn_angle } else { f64::INFINITY };
                        a <= b
                    };
                    let accel = ad == 0.0 || (vd / ad).is_infinite();
                    let name = match (accel, per_path(a_max, alpha_max), per_path(v_max, w_max)) {
                        (true, true, _) => "a_max",
                        (true, false, _) => "alpha_max",
                        (false, _, true) => "v_max",
                        (false, _, false) => "w_max",
                    };
                    let value = bounds.iter().find(|(n, _)| *n == name).map_or(f64::NAN, |(_, v)| *v);
                    return Err(Error::invalid(
                        name,
                        format!(
                            "{name} = {} is too small for this path ({} m, {} rad): the motion would never end \
                             (duration {} s); give a larger bound",
                            readable(value),
                            readable(length),
                            readable(turn_angle),
                            readable(t.duration)
                        ),
                    ));
                }
            }
        }
        t.check_peaks(length, turn_angle, centripetal)?;
        Ok(t)
    }

    /// Refuses a profile whose largest speed or acceleration is not finite
    /// (a quintic of a tiny duration: `1 / T^2` overflows).
    fn check_peaks(&self, length: f64, turn_angle: f64, centripetal: f64) -> Result<()> {
        let (s_dot, s_ddot) = if self.quintic {
            // peaks of the quintic: 15 / (8 T) at the middle, 10 / (sqrt(3) T^2) at the ends' inflexions
            (15.0 / (8.0 * self.duration), 10.0 / (3f64.sqrt() * self.duration * self.duration))
        } else {
            (self.s_dot_max, self.s_ddot_max)
        };
        let peaks = [
            length * s_dot,
            turn_angle * s_dot,
            length * s_ddot + centripetal * s_dot * s_dot,
            turn_angle * s_ddot,
            s_dot,
            s_ddot,
        ];
        if peaks.iter().all(|p| p.is_finite()) {
            return Ok(());
        }
        let name = if self.quintic { "duration" } else { "trajectory bounds" };
        Err(Error::invalid(
            name,
            format!(
                "the motion's peak speed or acceleration overflows (duration {} s for {} m and {} rad): \
                 give a longer duration or smaller bounds",
                readable(self.duration),
                readable(length),
                readable(turn_angle)
            ),
        ))
    }

    /// The path.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Time from start to end, s.
    pub fn duration(&self) -> f64 {
        self.duration
    }

    /// `(s, s_dot, s_ddot)` at time `t`, held at the ends outside
    /// `[0, duration]`. Errors: a non-finite `t`.
    pub fn scaling(&self, t: f64) -> Result<(f64, f64, f64)> {
        check_finite("t", &[t])?;
        Ok(self.scaling_at(t))
    }

    fn scaling_at(&self, t: f64) -> (f64, f64, f64) {
        let total = self.duration;
        if total <= 0.0 || t >= total {
            return (1.0, 0.0, 0.0);
        }
        if t <= 0.0 {
            return (0.0, 0.0, 0.0);
        }
        if self.quintic {
            let r = t / total;
            let s = r * r * r * (10.0 - 15.0 * r + 6.0 * r * r);
            let ds = 30.0 * r * r * (1.0 - r) * (1.0 - r) / total;
            let dds = 60.0 * r * (1.0 - 3.0 * r + 2.0 * r * r) / (total * total);
            return (s, ds, dds);
        }
        let (v, a) = (self.s_dot_max, self.s_ddot_max);
        let ramp = v / a;
        if t < ramp {
            (0.5 * a * t * t, a * t, a)
        } else if t <= total - ramp {
            (0.5 * a * ramp * ramp + v * (t - ramp), v, 0.0)
        } else {
            let left = total - t;
            (1.0 - 0.5 * a * left * left, a * left, -a)
        }
    }

    /// The desired pose, twist and acceleration at time `t` (s). Errors: a
    /// non-finite `t`.
    pub fn sample(&self, t: f64) -> Result<Sample> {
        let (s, ds, dds) = self.scaling(t)?;
        let (pose, twist, acceleration) = match &self.path {
            Path::Line { start, end } => {
                let dp = end.translation - start.translation;
                let w_base = start.rotation * self.turn;
                let rotation = start.rotation * exp_so3(&(self.turn * s));
                let pose = SE3::new(rotation, start.translation + dp * s);
                (pose, stack(dp * ds, w_base * ds), stack(dp * dds, w_base * dds))
            }
            Path::Circle { start, center, axis, angle } => {
                let r0 = radial(&start.translation, center, axis);
                let r = exp_so3(&(axis * (angle * s))) * r0;
                let tangent = axis.cross(&r) * *angle;
                let inward = axis.cross(&axis.cross(&r)) * (angle * angle);
                let pose = SE3::new(start.rotation, start.translation - r0 + r);
                (
                    pose,
                    stack(tangent * ds, Vector3::zeros()),
                    stack(tangent * dds + inward * (ds * ds), Vector3::zeros()),
                )
            }
        };
        Ok(Sample { t, pose, twist, acceleration })
    }
}

fn stack(a: Vector3<f64>, b: Vector3<f64>) -> Vector6<f64> {
    Vector6::new(a.x, a.y, a.z, b.x, b.y, b.z)
}

/// The component of `p - center` across the (unit) `axis`.
fn radial(p: &Vector3<f64>, center: &Vector3<f64>, axis: &Vector3<f64>) -> Vector3<f64> {
    let d = p - center;
    d - axis * axis.dot(&d)
}

fn positive(name: &str, v: f64) -> Result<()> {
    if v.is_finite() && v > 0.0 {
        return Ok(());
    }
    Err(Error::invalid(name, format!("expected a finite value > 0, got {}", readable(v))))
}

fn checked_path(path: Path) -> Result<Path> {
    match path {
        Path::Line { start, end } => {
            Ok(Path::Line { start: check_pose(&start, "start")?, end: check_pose(&end, "end")? })
        }
        Path::Circle { start, center, axis, angle } => {
            let start = check_pose(&start, "start")?;
            check_finite("center", center.as_slice())?;
            check_finite("axis", axis.as_slice())?;
            check_finite("angle", &[angle])?;
            if angle.abs() > MAX_CIRCLE_ANGLE {
                return Err(Error::invalid(
                    "angle",
                    format!(
                        "the circle sweeps {} rad; at most {} rad (about 159,000 turns) is accepted: \
                         split the motion, or run a shorter circle more than once",
                        readable(angle),
                        readable(MAX_CIRCLE_ANGLE)
                    ),
                ));
            }
            let n = axis.norm();
            if n <= 1e-12 {
                return Err(Error::invalid("axis", "the circle's axis is zero; give its direction, e.g. [0, 0, 1]"));
            }
            let axis = axis / n;
            if radial(&start.translation, &center, &axis).norm() < 1e-12 {
                return Err(Error::invalid(
                    "center",
                    "the start lies on the circle's axis (radius 0); move the center or the axis",
                ));
            }
            Ok(Path::Circle { start, center, axis, angle })
        }
    }
}
