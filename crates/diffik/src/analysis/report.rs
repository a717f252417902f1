//! The vocabulary of the analysis: which rows are analysed ([`Task`]), its
//! thresholds ([`AnalysisOptions`]), and what it answers ([`Report`] with
//! its [`SingularityKind`], [`Posture`], per-part reports and aligned axes).

use nalgebra::{DMatrix, DVector};

use super::*;
/// Which rows of the world Jacobian `[v; w]` are analysed.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Task {
    /// All six rows `[v; w]`.
    #[default]
    Full,
    /// The three rows of the tip origin's velocity `v`.
    Position,
    /// The three rows of the angular velocity `w`.
    Orientation,
    /// The rows marked true, in order `[vx, vy, vz, wx, wy, wz]`.
    Mask([bool; 6]),
}

impl Task {
    /// Parses "full", "position" or "orientation"; the error lists them.
    pub fn parse(name: &str) -> Result<Self> {
        match name.to_ascii_lowercase().as_str() {
            "full" | "pose" => Ok(Self::Full),
            "position" | "translation" => Ok(Self::Position),
            "orientation" | "rotation" => Ok(Self::Orientation),
            _ => Err(Error::UnknownName {
                kind: "task",
                name: name.to_string(),
                available: vec!["full".into(), "position".into(), "orientation".into(), "a 6-entry row mask".into()],
            }),
        }
    }

    /// A mask from six flags `[vx, vy, vz, wx, wy, wz]`.
    pub fn from_mask(mask: &[bool]) -> Result<Self> {
        let m: [bool; 6] = mask.try_into().map_err(|_| Error::SizeMismatch {
            what: "task mask entries ([vx, vy, vz, wx, wy, wz])".into(),
            expected: 6,
            got: mask.len(),
        })?;
        if !m.iter().any(|&b| b) {
            return Err(Error::invalid(
                "task mask",
                "it selects no rows; mark at least one of [vx, vy, vz, wx, wy, wz]",
            ));
        }
        Ok(Self::Mask(m))
    }

    /// The six flags of this task.
    pub fn mask(&self) -> [bool; 6] {
        match self {
            Self::Full => [true; 6],
            Self::Position => [true, true, true, false, false, false],
            Self::Orientation => [false, false, false, true, true, true],
            Self::Mask(m) => *m,
        }
    }

    /// Indices (0..6) of the rows of this task.
    pub fn rows(&self) -> Vec<usize> {
        self.mask().iter().enumerate().filter(|(_, &b)| b).map(|(i, _)| i).collect()
    }

    /// "full", "position", "orientation" or the mask's row names.
    pub fn label(&self) -> String {
        match self {
            Self::Full => "full".into(),
            Self::Position => "position".into(),
            Self::Orientation => "orientation".into(),
            Self::Mask(_) => {
                let names: Vec<&str> = self.rows().iter().filter_map(|&r| ROW_NAMES.get(r).copied()).collect();
                format!("rows [{}]", names.join(", "))
            }
        }
    }
}

/// Thresholds of the analysis (see the module docs).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AnalysisOptions {
    /// Relative rank cutoff: `sigma_i > rcond * sigma_max` counts; in `[0, 1)`.
    pub rcond: f64,
    /// Relative threshold of lost directions: `sigma_i <= near * sigma_max`;
    /// in `(0, 1)`.
    pub near: f64,
    /// The analysed frame; `None` is the model's tip. On a tree, the columns
    /// of the joints that do not move the frame are zero, and the arm of the
    /// geometric tests (boundary, aligned axes) is the frame's support.
    pub frame: Option<FrameId>,
}

impl Default for AnalysisOptions {
    fn default() -> Self {
        Self { rcond: DEFAULT_RCOND, near: NEAR_SINGULAR_RCOND, frame: None }
    }
}

impl AnalysisOptions {
    pub(crate) fn check(&self) -> Result<()> {
        if !(0.0..1.0).contains(&self.rcond) {
            return Err(Error::invalid(
                "rcond",
                format!(
                    "expected a relative singular-value cutoff in [0, 1) (default {}), got {}",
                    crate::error::py_float(DEFAULT_RCOND),
                    crate::error::py_float(self.rcond)
                ),
            ));
        }
        if !(self.near > 0.0 && self.near < 1.0) {
            return Err(Error::invalid(
                "near",
                format!(
                    "expected a relative threshold in (0, 1) for lost directions (default {NEAR_SINGULAR_RCOND}), got {}",
                    self.near
                ),
            ));
        }
        Ok(())
    }
}

/// Regular, or the kind of singularity a pose is at or near.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SingularityKind {
    /// No lost direction: every singular value above `near * sigma_max`.
    Regular,
    /// The tip is on the workspace boundary, the arm stretched or folded.
    Boundary,
    /// Inside the workspace: joint axes lined up, degrees of freedom redundant.
    Internal,
}

impl SingularityKind {
    /// "regular", "boundary" or "internal".
    pub fn as_str(&self) -> &'static str {
        match self {
            Self::Regular => "regular",
            Self::Boundary => "boundary",
            Self::Internal => "internal",
        }
    }
}

/// Whether a boundary singularity has the arm stretched out or folded back.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Posture {
    /// Every joint axis lies between the shoulder and the tip along the reach.
    Stretched,
    /// Some joint axis lies beyond the tip: the arm folds back on itself.
    Folded,
}

/// Singular values and their summaries of one part (translation or
/// rotation) of the task Jacobian.
#[derive(Debug, Clone, PartialEq)]
pub struct PartReport {
    /// Rows of the world Jacobian in this part (indices into [`ROW_NAMES`]).
    pub rows: Vec<usize>,
    /// Singular values, descending (m/s or rad/s per rad/s).
    pub singular_values: DVector<f64>,
    /// Number above `rcond * sigma_max`.
    pub rank: usize,
    /// Product of the singular values, `sqrt(det(J_p J_p^T))` (rows <= n).
    pub manipulability: f64,
    /// `sigma_max / sigma_min`; infinite when rank-deficient.
    pub condition_number: f64,
}

/// Two joints whose axes are (nearly) collinear at the analysed pose, among
/// the joints whose motions have become dependent.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AlignedAxes {
    /// Index of the first joint (0-based).
    pub first: usize,
    /// Index of the second joint (0-based).
    pub second: usize,
    /// Angle between the axes, rad.
    pub angle: f64,
    /// Distance of the second axis' origin from the first axis' line, m.
    pub distance: f64,
    /// The two are the outer (roll) joints of a roll-pitch-roll wrist: the
    /// joint between them turns about an axis perpendicular to theirs.
    pub wrist_rolls: bool,
}

/// The result of [`Model::analyze`] at one configuration.
#[derive(Debug, Clone, PartialEq)]
pub struct Report {
    /// The configuration analysed (rad or m).
    pub q: DVector<f64>,
    /// The task.
    pub task: Task,
    /// Rows of the world Jacobian analysed (the task's rows the robot can
    /// move, indices into [`ROW_NAMES`]): `m` of them.
    pub rows: Vec<usize>,
    /// The `k = min(m, n)` singular values of `J_t`, descending.
    pub singular_values: DVector<f64>,
    /// Numerical rank: singular values above `rcond * sigma_max`.
    pub rank: usize,
    /// The rank at a generic configuration of this robot and task.
    pub generic_rank: usize,
    /// `sqrt(det(J_t J_t^T))`, the product of the singular values (for
    /// `m > n`: `sqrt(det(J_t^T J_t))`). Units of J to the power m.
    pub manipulability: f64,
    /// `sigma_max / sigma_min`; `f64::INFINITY` when rank < k.
    pub condition_number: f64,
    /// The translational rows of the task alone (None without any).
    pub translational: Option<PartReport>,
    /// The rotational rows of the task alone (None without any).
    pub rotational: Option<PartReport>,
    /// `{J_t q_dot : |q_dot| <= 1}`: axes (`m_task x k`, unit columns in the
    /// task's rows) and semi-axes `sigma_i`.
    pub velocity_ellipsoid: Ellipsoid,
    /// `{w : |J_t^T w| <= 1}`: the same axes, semi-axes `1 / sigma_i`
    /// (infinite for `sigma_i = 0`).
    pub force_ellipsoid: Ellipsoid,
    /// Unit directions (columns, in the task's rows: `[v; w]` for the full
    /// task) along which the tip cannot move, or barely: `m_task x d`.
    pub lost_directions: DMatrix<f64>,
    /// Their singular values (d entries, ascending: the most-lost first).
    pub lost_singular_values: DVector<f64>,
    /// Unit joint-rate combinations (columns, `n x d`) that give (almost)
    /// no tip motion, the right singular vectors paired with the lost
    /// directions: the joints whose motions have become dependent.
    pub dependent_joints: DMatrix<f64>,
    /// Rank below the generic rank (singular to working precision).
    pub singular: bool,
    /// At least one lost direction (`sigma_i <= near * sigma_max`).
    pub near_singular: bool,
    /// Regular, or the kind of the singularity the pose is at or near.
    pub kind: SingularityKind,
    /// Stretched or folded, for boundary singularities.
    pub posture: Option<Posture>,
    /// A recognised name: "wrist" (the roll axes of a roll-pitch-roll wrist
    /// among the last three joints aligned), "elbow" (boundary: stretched or folded), "shoulder" (the
    /// tip in the plane through the first joint's axis parallel to the
    /// second's), or None.
    pub name: Option<&'static str>,
    /// Dependent joints whose axes are (nearly) aligned.
    pub aligned: Vec<AlignedAxes>,
    /// The thresholds used.
    pub options: AnalysisOptions,
    pub(crate) robot: Arc<str>,
    pub(crate) joint_names: Arc<[String]>,
    /// Angle (rad) between the lost translation and the reach, when defined.
    pub(crate) reach_angle: Option<f64>,
}
