//! [`Report::explain`]: the analysis in plain words.

use std::fmt::Write;

use nalgebra::DVector;

use super::{Posture, Report, SingularityKind, ROW_NAMES};
use crate::error::sci;

fn ordinal(i: usize) -> String {
    let n = i + 1;
    let suffix = match (n % 10, n % 100) {
        (1, r) if r != 11 => "st",
        (2, r) if r != 12 => "nd",
        (3, r) if r != 13 => "rd",
        _ => "th",
    };
    format!("{n}{suffix}")
}

fn vec3(v: &[f64]) -> String {
    let parts: Vec<String> = v.iter().map(|x| format!("{:.3}", if x.abs() < 5e-4 { 0.0 } else { *x })).collect();
    format!("[{}]", parts.join(", "))
}

impl Report {
    /// Name of joint `i` as "joint 2 (shoulder_pan)".
    fn joint_label(&self, i: usize) -> String {
        match self.joint_names.get(i) {
            Some(name) => format!("joint {} ({name})", i + 1),
            None => format!("joint {}", i + 1),
        }
    }

    /// Splits a lost direction (task rows) into its linear and angular parts.
    fn parts_of(&self, c: usize) -> ([f64; 3], [f64; 3]) {
        let rows = self.task.rows();
        let mut lin = [0.0; 3];
        let mut ang = [0.0; 3];
        for (i, &r) in rows.iter().enumerate() {
            let x = self.lost_directions[(i, c)];
            if let Some(slot) = lin.get_mut(r) {
                *slot = x;
            } else if let Some(slot) = ang.get_mut(r - 3) {
                *slot = x;
            }
        }
        (lin, ang)
    }

    fn direction_words(&self, c: usize) -> String {
        let (lin, ang) = self.parts_of(c);
        let nl: f64 = lin.iter().map(|x| x * x).sum();
        let na: f64 = ang.iter().map(|x| x * x).sum();
        if na < 1e-6 {
            format!("translate along {} (base axes)", vec3(&lin))
        } else if nl < 1e-6 {
            format!("rotate about {} (base axes)", vec3(&ang))
        } else {
            format!("move along the twist [v; w] = {} ; {} (base axes)", vec3(&lin), vec3(&ang))
        }
    }

    fn joint_combination(&self, c: usize) -> String {
        let col: DVector<f64> = self.dependent_joints.column(c).into_owned();
        let big = col.amax();
        let terms: Vec<String> = col
            .iter()
            .enumerate()
            .filter(|(_, x)| x.abs() >= 0.05 * big)
            .map(|(i, x)| format!("{x:+.3} q{}_dot", i + 1))
            .collect();
        terms.join(" ")
    }

    /// A few lines of plain words: what the numbers mean, which Cartesian
    /// directions are lost, which joints have become dependent and why,
    /// and whether the singularity is on the workspace boundary or inside.
    pub fn explain(&self) -> String {
        let mut out = String::new();
        let rows: Vec<&str> = self.rows.iter().filter_map(|&r| ROW_NAMES.get(r).copied()).collect();
        let k = self.singular_values.len();
        let smax = self.singular_values.iter().copied().fold(0.0, f64::max);
        let _ = writeln!(
            out,
            "{} at q = {} ({} task, rows [{}], {} joints): rank {} of {} (singular values above {} sigma_max), \
             manipulability {}, condition number {}.",
            self.robot,
            vec3(self.q.as_slice()),
            self.task.label(),
            rows.join(", "),
            self.q.len(),
            self.rank,
            k,
            crate::error::py_float(self.options.rcond),
            sci(self.manipulability, 4),
            sci(self.condition_number, 4)
        );
        if !self.near_singular {
            let smin = self.singular_values.iter().copied().fold(f64::INFINITY, f64::min);
            let _ = writeln!(
                out,
                "Regular: the tip can move in every direction of the task; the weakest direction needs a joint-rate \
                 norm of {:.3} (1 / sigma_min) per unit of tip velocity.",
                if smin > 0.0 { 1.0 / smin } else { f64::INFINITY }
            );
            return out;
        }
        let at = if self.singular { "At a singularity" } else { "Near a singularity" };
        let name = self.name.map(|n| format!(" ({n} singularity)")).unwrap_or_default();
        let _ = writeln!(
            out,
            "{at}{name}: {} of the task's directions {} lost (sigma <= {} sigma_max).",
            self.lost_singular_values.len(),
            if self.lost_singular_values.len() == 1 { "is" } else { "are" },
            crate::error::py_float(self.options.near)
        );
        for c in 0..self.lost_singular_values.len() {
            let sigma = self.lost_singular_values[c];
            let ratio = if smax > 0.0 { sigma / smax } else { 0.0 };
            let can = if self.singular { "cannot" } else { "can barely" };
            let rate = if sigma > self.options.rcond * smax {
                format!("a joint-rate norm of {}", sci(1.0 / sigma, 3))
            } else {
                "infinite joint rates".into()
            };
            let _ = writeln!(
                out,
                "- The tip {can} {} (sigma = {}, {} of sigma_max): a unit tip velocity that way needs \
                 {rate} through the pseudo-inverse, and a small joint torque can balance a huge \
                 force there. Joint rates {} move the tip (almost) not at all.",
                self.direction_words(c),
                sci(sigma, 3),
                sci(ratio, 2),
                self.joint_combination(c)
            );
        }
        match (self.kind, self.posture) {
            (SingularityKind::Boundary, posture) => {
                let how = match posture {
                    Some(Posture::Folded) => "folded back on itself",
                    _ => "stretched out",
                };
                let _ = writeln!(
                    out,
                    "Boundary singularity: the arm is {how}, so the tip cannot move along the arm (towards or away \
                     from the shoulder); the lost direction points out of the reachable workspace, whose boundary \
                     the tip is on."
                );
            }
            (SingularityKind::Internal, _) => {
                let _ = writeln!(
                    out,
                    "Internal singularity: the tip is inside the workspace, but degrees of freedom that are normally \
                     independent have become redundant."
                );
            }
            (SingularityKind::Regular, _) => {}
        }
        for a in &self.aligned {
            let exact = if a.angle < 1e-6 { "aligned" } else { "nearly aligned" };
            let _ = writeln!(
                out,
                "The {} and {} joint axes, of {} and {}, are {exact} (angle {:.3} deg): the two joints turn the \
                 tip about the same line, so they have become redundant.",
                ordinal(a.first),
                ordinal(a.second),
                self.joint_label(a.first),
                self.joint_label(a.second),
                a.angle.to_degrees()
            );
            if a.wrist_rolls {
                let _ = writeln!(
                    out,
                    "They are the first and third roll axes of a roll-pitch-roll wrist (joints 4 and 6 of a six-axis \
                     arm like the notes'): the pitch joint between them, {}, is at 0 or pi, so the two rolls turn \
                     about one line.",
                    self.joint_label(a.first + 1)
                );
            }
        }
        if self.name == Some("shoulder") {
            let _ = writeln!(
                out,
                "The tip lies in the plane through the axis of {} parallel to the axis of {}: turning {} moves it \
                 only along the reach, so it cannot move across that plane.",
                self.joint_label(0),
                self.joint_label(1),
                self.joint_label(0)
            );
        }
        out
    }
}
