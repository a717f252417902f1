//! The support polygon, a hard limit of the QP controller: the ground
//! projection `(x, y)` of the centre of mass stays inside the convex hull of
//! the contact frames' soles, shrunk by a margin.
//!
//! Each contact frame gives its sole as a polygon in its own `x, y` axes
//! (m; a square of half-side [`DEFAULT_SOLE_HALF_SIDE`] when none is given);
//! the corners are placed in the world, projected on the ground, and their
//! convex hull's edges `n_k . p <= h_k` (`n_k` the outward unit normal) are
//! kept with velocity dampers on the CoM Jacobian's first two rows `J_xy`:
//!
//! ```text
//! n_k^T J_xy v <= gain s_k / dt,    s_k = h_k - margin - n_k . c_xy   (m)
//! ```
//!
//! so a step covers at most `gain` of the distance left to an edge: the
//! centre of mass slows down as it nears the edge and stops on it. An edge
//! whose row holds with equality is reported active
//! ([`super::ConstraintKind::SupportPolygon`], its index the edge's).

use nalgebra::{DMatrix, Matrix3xX, Vector2, Vector3};

use crate::error::{check_finite, readable, Error, Result};
use crate::model::FrameId;
use crate::{Data, Model};

/// Half the side of the default sole, m.
pub const DEFAULT_SOLE_HALF_SIDE: f64 = 0.05;

/// The support polygon limit (see the module docs).
#[derive(Debug, Clone, PartialEq)]
pub struct SupportPolygon {
    /// The contact frames.
    pub frames: Vec<FrameId>,
    /// Per frame, its sole's corners in its own `x, y` axes (m), at least
    /// one each; empty: the default square for every frame.
    pub soles: Vec<Vec<[f64; 2]>>,
    /// How far inside the hull the centre of mass stays, m (>= 0).
    pub margin: f64,
    /// The damper's fraction of the distance to an edge per step, (0, 1].
    pub gain: f64,
}

impl SupportPolygon {
    /// The default square sole under each of `frames`, margin `margin`, gain 0.5.
    pub fn new(frames: Vec<FrameId>, margin: f64) -> Self {
        Self { frames, soles: Vec::new(), margin, gain: 0.5 }
    }

    /// The corners of frame `k`'s sole.
    fn sole(&self, k: usize) -> Vec<[f64; 2]> {
        match self.soles.get(k) {
            Some(s) => s.clone(),
            None => {
                let h = DEFAULT_SOLE_HALF_SIDE;
                vec![[h, h], [-h, h], [-h, -h], [h, -h]]
            }
        }
    }

    /// The most rows (hull edges) a step can have: one per corner (at least 4).
    pub fn max_rows(&self) -> usize {
        // a single corner gives the four sides of its zero-size box
        (0..self.frames.len()).map(|k| self.sole(k).len()).sum::<usize>().max(4)
    }

    /// Checks the frames, soles, margin and gain against `model`.
    pub fn check(&self, model: &Model) -> Result<()> {
        if self.frames.is_empty() {
            return Err(Error::invalid("SupportPolygonLimit", "give at least one contact frame"));
        }
        for f in &self.frames {
            model.frame(*f)?;
        }
        if !self.soles.is_empty() && self.soles.len() != self.frames.len() {
            return Err(Error::SizeMismatch {
                what: "soles (one polygon per contact frame)".into(),
                expected: self.frames.len(),
                got: self.soles.len(),
            });
        }
        for s in &self.soles {
            if s.is_empty() {
                return Err(Error::invalid("polygon", "each sole needs at least one corner (x, y), m"));
            }
            for p in s {
                check_finite("polygon", p)?;
            }
        }
        if !(self.margin.is_finite() && self.margin >= 0.0) {
            return Err(Error::invalid(
                "margin",
                format!("the margin must be >= 0 (m), got {}", readable(self.margin)),
            ));
        }
        if !(self.gain.is_finite() && self.gain > 0.0 && self.gain <= 1.0) {
            return Err(Error::invalid(
                "gain",
                format!("the damper's gain must be in (0, 1], got {}", readable(self.gain)),
            ));
        }
        if model.mass() <= 0.0 {
            return Err(Error::invalid(
                "SupportPolygonLimit",
                "the model has no link masses, so it has no centre of mass to keep over the feet",
            ));
        }
        Ok(())
    }

    /// The hull's edges `(n_k, h_k)` (outward unit normal, offset: inside
    /// is `n . p <= h`) at the joint poses in `data`, into `edges`.
    pub(crate) fn edges(
        &self,
        model: &Model,
        data: &Data,
        corners: &mut Vec<Vector2<f64>>,
        edges: &mut Vec<(Vector2<f64>, f64)>,
    ) {
        corners.clear();
        for (k, &f) in self.frames.iter().enumerate() {
            let pose = model.frame_pose_unchecked(data, f);
            for c in self.sole(k) {
                let p = pose.transform_point(&Vector3::new(c[0], c[1], 0.0));
                corners.push(Vector2::new(p.x, p.y));
            }
        }
        hull_edges(corners, edges);
    }

    /// Fills rows `c` (`max_rows x nv`, unused rows zero with `d = 1`) at
    /// the joint poses in `data` (forward kinematics done at the step's
    /// `q`); returns the number of edges.
    #[allow(clippy::too_many_arguments)]
    pub(crate) fn fill(
        &self,
        model: &Model,
        data: &mut Data,
        jc: &mut Matrix3xX<f64>,
        corners: &mut Vec<Vector2<f64>>,
        edges: &mut Vec<(Vector2<f64>, f64)>,
        c: &mut DMatrix<f64>,
        d: &mut [f64],
        first: usize,
        dt: f64,
    ) -> Result<usize> {
        let com = model.com_jacobian_from_poses(data, jc)?;
        self.edges(model, data, corners, edges);
        for (k, (n, h)) in edges.iter().enumerate() {
            let s = h - self.margin - (n.x * com.x + n.y * com.y);
            for col in 0..model.nv() {
                c[(first + k, col)] = n.x * jc[(0, col)] + n.y * jc[(1, col)];
            }
            d[first + k] = self.gain * s / dt;
        }
        for k in edges.len()..self.max_rows() {
            c.row_mut(first + k).fill(0.0);
            d[first + k] = 1.0;
        }
        Ok(edges.len())
    }
}

/// The edges of the convex hull of `points` (Andrew's monotone chain,
/// counter-clockwise): `(outward unit normal n, h)` with the hull `n . p <=
/// h`. Two or fewer distinct points (a point contact, a line of them) give
/// the edges of that segment both ways, so the hull is the segment itself.
pub(crate) fn hull_edges(points: &mut [Vector2<f64>], edges: &mut Vec<(Vector2<f64>, f64)>) {
    edges.clear();
    points.sort_by(|a, b| a.x.total_cmp(&b.x).then(a.y.total_cmp(&b.y)));
    let cross =
        |o: &Vector2<f64>, a: &Vector2<f64>, b: &Vector2<f64>| (a.x - o.x) * (b.y - o.y) - (a.y - o.y) * (b.x - o.x);
    let mut hull: Vec<Vector2<f64>> = Vec::with_capacity(points.len() + 1);
    // the lower chain left to right, then the upper chain right to left
    for pass in 0..2 {
        let start = hull.len();
        for k in 0..points.len() {
            let p = if pass == 0 { points[k] } else { points[points.len() - 1 - k] };
            while hull.len() >= start + 2 && cross(&hull[hull.len() - 2], &hull[hull.len() - 1], &p) <= 1e-15 {
                hull.pop();
            }
            hull.push(p);
        }
        hull.pop();
    }
    let m = hull.len();
    for i in 0..m {
        let (a, b) = (hull[i], hull[(i + 1) % m]);
        let t = b - a;
        let len = t.norm();
        if len <= 1e-12 {
            continue;
        }
        // counter-clockwise: the outward normal is the edge turned clockwise
        let n = Vector2::new(t.y / len, -t.x / len);
        edges.push((n, n.dot(&a)));
    }
    if edges.is_empty() {
        if let Some(p) = points.first() {
            // a single point: its box of zero size
            for n in [Vector2::new(1.0, 0.0), Vector2::new(-1.0, 0.0), Vector2::new(0.0, 1.0), Vector2::new(0.0, -1.0)]
            {
                edges.push((n, n.dot(p)));
            }
        }
    }
}
