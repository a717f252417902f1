//! [`CollisionData`] and the query: placements, a bounding-sphere broad
//! phase, the distance of every pair, and distance Jacobians.

use nalgebra::{Matrix3xX, Vector3};

use super::closed_form::Contact;
use super::distance::{placed_distance, World};
use super::model::{CollisionModel, Side};
use crate::error::{readable, Error, Result};
use crate::spatial::SE3;
use crate::{Data, Model};

/// The outcome of one pair in a query.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PairDistance {
    /// Signed distance, m (negative = penetration depth). For a pair not
    /// computed (`computed == false`) a lower bound from the bounding
    /// spheres, greater than the query's `max_distance`.
    pub distance: f64,
    /// Witness point on side `a`, base coordinates (zero when not computed).
    pub point_a: Vector3<f64>,
    /// Witness point on side `b`, base coordinates (zero when not computed).
    pub point_b: Vector3<f64>,
    /// Unit normal from `a` to `b` (zero when not computed);
    /// `point_b - point_a = distance * normal`.
    pub normal: Vector3<f64>,
    /// False when the broad phase found the pair certainly farther than
    /// `max_distance` and skipped it.
    pub computed: bool,
}

impl PairDistance {
    const NONE: PairDistance = PairDistance {
        distance: f64::INFINITY,
        point_a: Vector3::new(0.0, 0.0, 0.0),
        point_b: Vector3::new(0.0, 0.0, 0.0),
        normal: Vector3::new(0.0, 0.0, 0.0),
        computed: false,
    };

    fn from_contact(c: &Contact) -> Self {
        PairDistance { distance: c.distance, point_a: c.point_a, point_b: c.point_b, normal: c.normal, computed: true }
    }
}

/// Per-query workspace of a [`CollisionModel`]: geometry placements, pair
/// results and distance Jacobians. Made once by [`CollisionModel::data`];
/// queries reuse it without allocating.
#[derive(Debug, Clone)]
pub struct CollisionData {
    /// Base-frame poses: the robot geometries, then the obstacles.
    pub(crate) poses: Vec<SE3>,
    pub(crate) world: Vec<World>,
    /// Bounding-sphere centres in base coordinates, same order.
    pub(crate) centers: Vec<Vector3<f64>>,
    pub(crate) results: Vec<PairDistance>,
    /// Row-major `P x nv`.
    pub(crate) jacobians: Vec<f64>,
    pub(crate) with_jacobian: Vec<bool>,
    pub(crate) ja: Matrix3xX<f64>,
    pub(crate) jb: Matrix3xX<f64>,
    nv: usize,
    geometries: usize,
}

impl CollisionData {
    pub(crate) fn new(cm: &CollisionModel, nv: usize) -> Self {
        let n = cm.geometries.len() + cm.obstacles.len();
        let p = cm.pairs.len();
        CollisionData {
            poses: vec![SE3::identity(); n],
            world: vec![World::Hull; n],
            centers: vec![Vector3::zeros(); n],
            results: vec![PairDistance::NONE; p],
            jacobians: vec![0.0; p * nv],
            with_jacobian: vec![false; p],
            ja: Matrix3xX::zeros(nv),
            jb: Matrix3xX::zeros(nv),
            nv,
            geometries: cm.geometries.len(),
        }
    }

    /// One result per pair, in [`CollisionModel::pairs`] order.
    pub fn results(&self) -> &[PairDistance] {
        &self.results
    }

    /// Base-frame poses of the robot geometries after the last query, in
    /// [`CollisionModel::geometries`] order.
    pub fn geometry_poses(&self) -> &[SE3] {
        &self.poses[..self.geometries]
    }

    /// The smallest distance of the last query (m); `inf` without pairs.
    /// Pairs skipped by the broad phase count with their lower bound, which
    /// exceeds the query's `max_distance`.
    pub fn min_distance(&self) -> f64 {
        self.results.iter().map(|r| r.distance).fold(f64::INFINITY, f64::min)
    }

    /// The pair with the smallest distance, if any.
    pub fn closest_pair(&self) -> Option<usize> {
        (0..self.results.len()).min_by(|&i, &j| self.results[i].distance.total_cmp(&self.results[j].distance))
    }

    /// True when a pair of the last query touches or overlaps (distance <= 0).
    pub fn in_collision(&self) -> bool {
        self.results.iter().any(|r| r.computed && r.distance <= 0.0)
    }

    /// The `P x nv` distance Jacobians of the last
    /// [`CollisionModel::compute_jacobians`], row-major; rows of pairs it
    /// left out are zero.
    pub fn jacobians(&self) -> &[f64] {
        &self.jacobians
    }

    /// The distance Jacobian row of pair `index` (`nv` values), if computed.
    pub fn jacobian_row(&self, index: usize) -> Option<&[f64]> {
        match self.with_jacobian.get(index) {
            Some(true) => self.jacobians.get(index * self.nv..(index + 1) * self.nv),
            _ => None,
        }
    }
}

impl CollisionModel {
    /// Places every geometry from the frame poses in `data` (call
    /// [`Model::forward_kinematics`], or any fk/Jacobian call that computes
    /// every joint, at `q` first) and computes the distance of every pair
    /// into `cdata`. Pairs whose bounding spheres are farther apart than
    /// `max_distance` (m; `f64::INFINITY` computes all) are skipped and
    /// marked `computed == false`.
    pub fn compute(&self, model: &Model, data: &Data, cdata: &mut CollisionData, max_distance: f64) -> Result<()> {
        self.check_model(model)?;
        model.check_data(data)?;
        self.check_cdata(cdata, model)?;
        if max_distance.is_nan() {
            return Err(Error::invalid("max_distance", "got nan; give a distance in m, or inf to compute every pair"));
        }
        let g = self.geometries.len();
        for (i, geom) in self.geometries.iter().enumerate() {
            let pose = model.frame_pose_unchecked(data, geom.frame).mul(&geom.placement);
            cdata.world[i] = World::new(&geom.shape, &pose);
            cdata.centers[i] = pose.transform_point(&self.robot_bounds[i].0);
            cdata.poses[i] = pose;
        }
        for (k, o) in self.obstacles.iter().enumerate() {
            cdata.world[g + k] = World::new(&o.shape, &o.pose);
            cdata.centers[g + k] = match self.obstacle_bounds[k] {
                Some((c, _)) => o.pose.transform_point(&c),
                None => o.pose.translation,
            };
            cdata.poses[g + k] = o.pose;
        }
        for (p, pair) in self.pairs.iter().enumerate() {
            let ia = pair.a;
            let (ib, bound_b) = match pair.b {
                Side::Robot(j) => (j, Some(self.robot_bounds[j].1)),
                Side::Obstacle(k) => (g + k, self.obstacle_bounds[k].map(|b| b.1)),
            };
            let ra = self.robot_bounds[ia].1;
            let lower = match (bound_b, &cdata.world[ib]) {
                (Some(rb), _) => (cdata.centers[ia] - cdata.centers[ib]).norm() - ra - rb,
                (None, World::HalfSpace { n, offset }) => n.dot(&cdata.centers[ia]) - offset - ra,
                (None, _) => f64::NEG_INFINITY,
            };
            cdata.with_jacobian[p] = false;
            if lower > max_distance {
                cdata.results[p] = PairDistance { distance: lower, ..PairDistance::NONE };
                continue;
            }
            let shape_b = match pair.b {
                Side::Robot(j) => &self.geometries[j].shape,
                Side::Obstacle(k) => &self.obstacles[k].shape,
            };
            let c = placed_distance(
                &self.geometries[ia].shape,
                &cdata.poses[ia],
                &cdata.world[ia],
                shape_b,
                &cdata.poses[ib],
                &cdata.world[ib],
            )?;
            cdata.results[p] = PairDistance::from_contact(&c);
        }
        Ok(())
    }

    /// The distance Jacobian of pair `index` from the last [`compute`]:
    /// `dd/dq = n^T (J_b(p_b) - J_a(p_a))` into `out` (`nv` values, m/rad or
    /// m/m), with `J(p)` the `3 x nv` Jacobian of the witness point fixed on
    /// its link ([`Model::point_jacobian`]) and zero for an obstacle. `data`
    /// must hold the same configuration as for `compute`.
    ///
    /// [`compute`]: CollisionModel::compute
    pub fn distance_jacobian(
        &self,
        model: &Model,
        data: &Data,
        cdata: &mut CollisionData,
        index: usize,
        out: &mut [f64],
    ) -> Result<()> {
        self.check_model(model)?;
        model.check_data(data)?;
        self.check_cdata(cdata, model)?;
        if out.len() != model.nv() {
            return Err(Error::SizeMismatch {
                what: "values of a distance Jacobian row (nv)".into(),
                expected: model.nv(),
                got: out.len(),
            });
        }
        let pair = *self.pairs.get(index).ok_or_else(|| {
            Error::invalid("pair index", format!("{index} is out of range; there are {} pairs", self.pairs.len()))
        })?;
        if !cdata.results[index].computed {
            return Err(Error::invalid(
                "pair index",
                format!(
                    "pair {index} was not computed (farther than max_distance; its lower bound is {} m); \
                     compute with a larger max_distance first",
                    readable(cdata.results[index].distance)
                ),
            ));
        }
        self.row_unchecked(model, data, cdata, pair.a, pair.b, index, out);
        Ok(())
    }

    /// Distance Jacobians of every computed pair with distance `<= within`
    /// (m) into [`CollisionData::jacobians`]; other rows are zero. Returns
    /// how many rows were filled.
    pub fn compute_jacobians(
        &self,
        model: &Model,
        data: &Data,
        cdata: &mut CollisionData,
        within: f64,
    ) -> Result<usize> {
        self.check_model(model)?;
        model.check_data(data)?;
        self.check_cdata(cdata, model)?;
        if within.is_nan() {
            return Err(Error::invalid("within", "got nan; give a distance in m, or inf for every computed pair"));
        }
        let nv = model.nv();
        let mut rows = std::mem::take(&mut cdata.jacobians);
        let mut count = 0;
        for (p, (pair, row)) in self.pairs.iter().zip(rows.chunks_exact_mut(nv.max(1))).enumerate() {
            let r = &cdata.results[p];
            let wanted = r.computed && r.distance <= within;
            cdata.with_jacobian[p] = wanted;
            if wanted {
                self.row_unchecked(model, data, cdata, pair.a, pair.b, p, row);
                count += 1;
            } else {
                row.fill(0.0);
            }
        }
        cdata.jacobians = rows;
        Ok(count)
    }

    #[allow(clippy::too_many_arguments)]
    fn row_unchecked(
        &self,
        model: &Model,
        data: &Data,
        cdata: &mut CollisionData,
        a: usize,
        b: Side,
        index: usize,
        out: &mut [f64],
    ) {
        let r = cdata.results[index];
        let n = r.normal;
        model.point_jacobian_unchecked(data, self.geometries[a].frame, &r.point_a, &mut cdata.ja);
        match b {
            Side::Robot(j) => {
                model.point_jacobian_unchecked(data, self.geometries[j].frame, &r.point_b, &mut cdata.jb);
                for (c, v) in out.iter_mut().enumerate() {
                    *v = n.dot(&(cdata.jb.column(c) - cdata.ja.column(c)));
                }
            }
            Side::Obstacle(_) => {
                for (c, v) in out.iter_mut().enumerate() {
                    *v = -n.dot(&cdata.ja.column(c));
                }
            }
        }
    }

    fn check_cdata(&self, cdata: &CollisionData, model: &Model) -> Result<()> {
        let n = self.geometries.len() + self.obstacles.len();
        if cdata.poses.len() != n || cdata.results.len() != self.pairs.len() || cdata.nv != model.nv() {
            return Err(Error::invalid(
                "collision data",
                format!(
                    "this CollisionData was made for {} geometries and {} pairs, not {n} and {} (obstacles added \
                     since?); make it again with collision.data(&model)",
                    cdata.poses.len(),
                    cdata.results.len(),
                    self.pairs.len()
                ),
            ));
        }
        Ok(())
    }
}
