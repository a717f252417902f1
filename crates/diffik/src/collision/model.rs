//! [`CollisionModel`]: the geometries attached to a [`Model`]'s frames, the
//! world obstacles and the pairs whose distances a query computes.

use nalgebra::Vector3;

use super::query::CollisionData;
use super::shapes::{Shape, ShapeKind};
use crate::error::{short, Error, Result};
use crate::model::FrameId;
use crate::spatial::{check_pose, SE3};
use crate::Model;

/// Pairs of robot geometries closer than this (m) at the neutral
/// configuration are left out of the self-collision pairs (and listed in
/// [`CollisionModel::excluded_pairs`]): they touch by design (a joint
/// housing inside its neighbour) and would always report a collision.
pub const NEUTRAL_EXCLUSION_DISTANCE: f64 = 0.005;

/// Pairs of robot geometries that stay closer than this (m) at every one of
/// [`PROXIMITY_SAMPLES`] configurations drawn within the limits are left
/// out too: the joints between them cannot separate them (the Panda's
/// link 1 and link 3 stay within 26 mm whatever joint 2 does), so a
/// collision limit would hold them at its safety distance and lock the
/// joints. Listed in [`CollisionModel::excluded_pairs`] with their largest
/// sampled distance.
pub const PERMANENT_PROXIMITY_DISTANCE: f64 = 0.05;

/// Configurations drawn (with a fixed seed) to find permanently close pairs.
pub const PROXIMITY_SAMPLES: usize = 64;

/// A shape attached to a frame of the robot.
#[derive(Debug, Clone)]
pub struct Geometry {
    /// A unique name ("panda_link3_0").
    pub name: String,
    /// The frame it moves with.
    pub frame: FrameId,
    /// The shape's frame in `frame` (m).
    pub placement: SE3,
    /// The shape.
    pub shape: Shape,
}

/// A shape fixed in the world (the robot's base frame) at a settable pose.
#[derive(Debug, Clone)]
pub struct Obstacle {
    /// A unique name among the obstacles.
    pub name: String,
    /// The shape.
    pub shape: Shape,
    /// Its pose in the base frame (m).
    pub pose: SE3,
}

/// The second side of a pair.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Side {
    /// A robot geometry, by index in [`CollisionModel::geometries`].
    Robot(usize),
    /// An obstacle, by index in [`CollisionModel::obstacles`].
    Obstacle(usize),
}

/// A pair whose distance a query computes: side `a` is always a robot
/// geometry; the normal of its result points from `a` to `b`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct Pair {
    /// A robot geometry (index in [`CollisionModel::geometries`]).
    pub a: usize,
    /// A robot geometry or an obstacle.
    pub b: Side,
}

/// A self-collision pair left out because its geometries are closer than
/// [`NEUTRAL_EXCLUSION_DISTANCE`] at the neutral configuration, or closer
/// than [`PERMANENT_PROXIMITY_DISTANCE`] at every sampled configuration.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ExcludedPair {
    /// Robot geometry index.
    pub a: usize,
    /// Robot geometry index.
    pub b: usize,
    /// Their signed distance at the neutral configuration (m), or for a
    /// permanently close pair the largest distance sampled.
    pub distance: f64,
}

/// The collision description of a robot: geometries on its frames, world
/// obstacles, and the pairs a query computes. Made once per [`Model`]; each
/// query writes into a [`CollisionData`] from [`CollisionModel::data`].
///
/// Self-collision pairs are all pairs of geometries on bodies that are not
/// the same or adjacent in the tree (one hangs from the other; a body is a
/// joint's output with the frames fixed to it), less those closer than
/// [`NEUTRAL_EXCLUSION_DISTANCE`] at [`Model::neutral`]; or the pairs given.
/// Every robot geometry is paired with every obstacle.
#[derive(Debug, Clone)]
pub struct CollisionModel {
    pub(crate) geometries: Vec<Geometry>,
    pub(crate) obstacles: Vec<Obstacle>,
    pub(crate) pairs: Vec<Pair>,
    pub(crate) excluded: Vec<ExcludedPair>,
    /// Bounding sphere of each geometry in its own frame; `None` unbounded.
    pub(crate) robot_bounds: Vec<(Vector3<f64>, f64)>,
    pub(crate) obstacle_bounds: Vec<Option<(Vector3<f64>, f64)>>,
    /// Links of a URDF whose collision elements were skipped (not frames of the model).
    pub(crate) skipped_links: Vec<String>,
    /// The model this was made for: name, nq, number of frames.
    pub(crate) made_for: (String, usize, usize),
}

impl CollisionModel {
    /// A collision model of `geometries` on `model`'s frames. `pairs` names
    /// the self-collision pairs by geometry name; `None` takes every pair of
    /// geometries on non-adjacent bodies that is apart at the neutral pose.
    pub fn new(model: &Model, geometries: Vec<Geometry>, pairs: Option<&[(String, String)]>) -> Result<Self> {
        let mut checked = Vec::with_capacity(geometries.len());
        for g in geometries {
            checked.push(check_geometry(model, g)?);
        }
        for (i, g) in checked.iter().enumerate() {
            if checked[..i].iter().any(|o| o.name == g.name) {
                return Err(Error::invalid(
                    "geometry name",
                    format!("'{}' is used twice; geometry names must be unique", short(&g.name)),
                ));
            }
        }
        let robot_bounds =
            checked.iter().map(|g| g.shape.bounding_sphere().unwrap_or((Vector3::zeros(), f64::MAX))).collect();
        let mut cm = CollisionModel {
            geometries: checked,
            obstacles: Vec::new(),
            pairs: Vec::new(),
            excluded: Vec::new(),
            robot_bounds,
            obstacle_bounds: Vec::new(),
            skipped_links: Vec::new(),
            made_for: (model.name().to_string(), model.nq(), model.frames().len()),
        };
        match pairs {
            Some(names) => {
                for (a, b) in names {
                    let (ia, ib) = (cm.geometry_id(a)?, cm.geometry_id(b)?);
                    if ia == ib {
                        return Err(Error::invalid("pair", format!("('{}', '{}') pairs a geometry with itself", a, b)));
                    }
                    let (ia, ib) = (ia.min(ib), ia.max(ib));
                    let pair = Pair { a: ia, b: Side::Robot(ib) };
                    if !cm.pairs.contains(&pair) {
                        cm.pairs.push(pair);
                    }
                }
            }
            None => cm.default_pairs(model)?,
        }
        Ok(cm)
    }

    /// All pairs of geometries on bodies neither equal nor adjacent, less
    /// those in contact at the neutral configuration and those that stay
    /// close at every sampled configuration.
    fn default_pairs(&mut self, model: &Model) -> Result<()> {
        let body = |g: &Geometry| model.frames()[g.frame.index()].parent_joint;
        let parents = model.parents();
        // Bodies are adjacent when one hangs from the other's joint (the
        // world is the parent of the joints with no parent).
        let adjacent = |a: Option<usize>, b: Option<usize>| {
            a == b || b.is_some_and(|b| parents[b] == a) || a.is_some_and(|a| parents[a] == b)
        };
        let mut data = model.data();
        model.forward_kinematics(&mut data, &model.neutral())?;
        let poses: Vec<SE3> =
            self.geometries.iter().map(|g| model.frame_pose_unchecked(&data, g.frame).mul(&g.placement)).collect();
        for i in 0..self.geometries.len() {
            for j in i + 1..self.geometries.len() {
                let (gi, gj) = (&self.geometries[i], &self.geometries[j]);
                if adjacent(body(gi), body(gj)) {
                    continue;
                }
                let c = super::distance::distance(&gi.shape, &poses[i], &gj.shape, &poses[j])?;
                if c.distance < NEUTRAL_EXCLUSION_DISTANCE {
                    self.excluded.push(ExcludedPair { a: i, b: j, distance: c.distance });
                } else {
                    self.pairs.push(Pair { a: i, b: Side::Robot(j) });
                }
            }
        }
        self.drop_permanently_close(model)
    }

    /// Moves the self pairs closer than [`PERMANENT_PROXIMITY_DISTANCE`] at
    /// every one of [`PROXIMITY_SAMPLES`] seeded configurations to the
    /// excluded list.
    fn drop_permanently_close(&mut self, model: &Model) -> Result<()> {
        let mut widest = vec![f64::NEG_INFINITY; self.pairs.len()];
        let mut draws = model.random_draws(0x5EED_C011);
        let mut data = model.data();
        let mut poses = vec![SE3::identity(); self.geometries.len()];
        for _ in 0..PROXIMITY_SAMPLES {
            model.forward_kinematics(&mut data, draws.next_configuration())?;
            for (pose, g) in poses.iter_mut().zip(&self.geometries) {
                *pose = model.frame_pose_unchecked(&data, g.frame).mul(&g.placement);
            }
            for (w, pair) in widest.iter_mut().zip(&self.pairs) {
                if let Side::Robot(j) = pair.b {
                    let (ga, gb) = (&self.geometries[pair.a], &self.geometries[j]);
                    let c = super::distance::distance(&ga.shape, &poses[pair.a], &gb.shape, &poses[j])?;
                    *w = w.max(c.distance);
                }
            }
        }
        let mut kept = Vec::with_capacity(self.pairs.len());
        for (pair, w) in self.pairs.iter().zip(widest) {
            match pair.b {
                Side::Robot(j) if w < PERMANENT_PROXIMITY_DISTANCE => {
                    self.excluded.push(ExcludedPair { a: pair.a, b: j, distance: w });
                }
                _ => kept.push(*pair),
            }
        }
        self.pairs = kept;
        Ok(())
    }

    /// Adds an obstacle fixed in the base frame at `pose`, paired with every
    /// robot geometry; returns its index. Data made before must be made
    /// again ([`CollisionModel::data`]).
    pub fn add_obstacle(&mut self, name: &str, shape: Shape, pose: SE3) -> Result<usize> {
        if self.obstacles.iter().any(|o| o.name == name) {
            return Err(Error::invalid(
                "obstacle name",
                format!("an obstacle named '{}' exists already; choose another name or set its pose", short(name)),
            ));
        }
        let shape = shape.checked()?;
        let pose = check_pose(&pose, &format!("pose of obstacle '{}'", short(name)))?;
        let k = self.obstacles.len();
        self.obstacle_bounds.push(shape.bounding_sphere());
        self.obstacles.push(Obstacle { name: name.to_string(), shape, pose });
        self.pairs.extend((0..self.geometries.len()).map(|a| Pair { a, b: Side::Obstacle(k) }));
        Ok(k)
    }

    /// Moves the obstacle `name` to `pose` (base frame).
    pub fn set_obstacle_pose(&mut self, name: &str, pose: SE3) -> Result<()> {
        let k = self.obstacle_id(name)?;
        self.set_obstacle_pose_at(k, pose)
    }

    /// Moves obstacle number `index` to `pose` (base frame).
    pub fn set_obstacle_pose_at(&mut self, index: usize, pose: SE3) -> Result<()> {
        let count = self.obstacles.len();
        let o = self.obstacles.get_mut(index).ok_or_else(|| {
            Error::invalid("obstacle index", format!("{index} is out of range; there are {count} obstacles"))
        })?;
        o.pose = check_pose(&pose, &format!("pose of obstacle '{}'", short(&o.name)))?;
        Ok(())
    }

    /// Moves obstacle `index` (in range) to `translation`, its rotation
    /// kept; for predictions along a checked velocity, without the pose check.
    pub(crate) fn place_obstacle_unchecked(&mut self, index: usize, translation: Vector3<f64>) {
        if let Some(o) = self.obstacles.get_mut(index) {
            o.pose.translation = translation;
        }
    }

    /// Index of the obstacle `name`; the error lists the obstacles.
    pub fn obstacle_id(&self, name: &str) -> Result<usize> {
        self.obstacles.iter().position(|o| o.name == name).ok_or_else(|| Error::UnknownName {
            kind: "obstacle",
            name: name.to_string(),
            available: self.obstacles.iter().map(|o| o.name.clone()).collect(),
        })
    }

    /// Index of the robot geometry `name`; the error lists the geometries.
    pub fn geometry_id(&self, name: &str) -> Result<usize> {
        self.geometries.iter().position(|g| g.name == name).ok_or_else(|| Error::UnknownName {
            kind: "geometry",
            name: name.to_string(),
            available: self.geometries.iter().map(|g| g.name.clone()).collect(),
        })
    }

    /// The robot geometries.
    pub fn geometries(&self) -> &[Geometry] {
        &self.geometries
    }

    /// The obstacles.
    pub fn obstacles(&self) -> &[Obstacle] {
        &self.obstacles
    }

    /// The pairs a query computes, in the order of its results.
    pub fn pairs(&self) -> &[Pair] {
        &self.pairs
    }

    /// Self-collision pairs left out at the neutral configuration.
    pub fn excluded_pairs(&self) -> &[ExcludedPair] {
        &self.excluded
    }

    /// URDF links whose `<collision>` elements were skipped because the
    /// model has no frame of that name (links off the loaded chain).
    pub fn skipped_links(&self) -> &[String] {
        &self.skipped_links
    }

    /// The names of the two sides of pair `index`.
    pub fn pair_names(&self, index: usize) -> Option<(&str, &str)> {
        let p = self.pairs.get(index)?;
        Some((self.geometries[p.a].name.as_str(), self.side_name(p.b)))
    }

    pub(crate) fn side_name(&self, side: Side) -> &str {
        match side {
            Side::Robot(i) => &self.geometries[i].name,
            Side::Obstacle(k) => &self.obstacles[k].name,
        }
    }

    /// A fresh query workspace for this collision model and `model`.
    pub fn data(&self, model: &Model) -> CollisionData {
        CollisionData::new(self, model.nv())
    }

    /// Checks that `model` is the one this was made for.
    pub(crate) fn check_model(&self, model: &Model) -> Result<()> {
        let (name, nq, frames) = &self.made_for;
        if model.name() != name || model.nq() != *nq || model.frames().len() != *frames {
            return Err(Error::invalid(
                "model",
                format!(
                    "this CollisionModel was made for '{}' ({nq} joints, {frames} frames), not '{}' ({} joints, \
                     {} frames); pass the model it was made from",
                    short(name),
                    short(model.name()),
                    model.nq(),
                    model.frames().len()
                ),
            ));
        }
        Ok(())
    }
}

/// A geometry with its frame, placement and shape checked.
fn check_geometry(model: &Model, g: Geometry) -> Result<Geometry> {
    model.frame(g.frame)?;
    let shape = g.shape.checked().map_err(|e| match e {
        Error::InvalidParameter { name, reason } => {
            Error::InvalidParameter { name: format!("{name} of geometry '{}'", short(&g.name)), reason }
        }
        other => other,
    })?;
    if shape.kind() == ShapeKind::HalfSpace {
        return Err(Error::invalid(
            "geometry",
            format!(
                "'{}' is a half-space, which is unbounded and cannot move with a link; add it as an obstacle",
                short(&g.name)
            ),
        ));
    }
    let placement = check_pose(&g.placement, &format!("placement of geometry '{}'", short(&g.name)))?;
    Ok(Geometry { name: g.name, frame: g.frame, placement, shape })
}
