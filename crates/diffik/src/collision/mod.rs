//! Collision geometry beside a [`crate::Model`], in Pinocchio's
//! GeometryModel / GeometryData split: a [`CollisionModel`] describes shapes
//! attached to the robot's frames, world obstacles and the pairs to check; a
//! [`CollisionData`] holds one query's placements, distances and distance
//! Jacobians and is reused without allocating.
//!
//! ```
//! use diffik::collision::{CollisionModel, Shape};
//! use diffik::{robots, SE3};
//! use nalgebra::Vector3;
//! let robot = robots::panda()?;
//! let mut collision = CollisionModel::builtin(&robot)?;
//! collision.add_obstacle("ball", Shape::sphere(0.1)?, SE3::from_translation(Vector3::new(0.5, 0.0, 0.4)))?;
//! let mut data = robot.data();
//! let mut cdata = collision.data(&robot);
//! robot.forward_kinematics(&mut data, &robot.neutral())?;
//! collision.compute(&robot, &data, &mut cdata, f64::INFINITY)?;
//! collision.compute_jacobians(&robot, &data, &mut cdata, 0.1)?;
//! assert!(!cdata.in_collision());
//! # Ok::<(), diffik::Error>(())
//! ```
//!
//! Units are metres. Distances are signed (negative = penetration depth);
//! witness points are in base coordinates; the normal is the unit vector
//! from side `a` to side `b` of a pair, so `point_b - point_a = distance *
//! normal`, and the distance Jacobian is `n^T (J_b(p_b) - J_a(p_a))`.

mod builtin;
mod closed_form;
mod distance;
mod fit;
mod model;
mod query;
mod shapes;
mod stl;
mod urdf;

#[cfg(test)]
mod tests;

pub use builtin::BUILTIN_CAPSULE_ROBOTS;
pub use closed_form::{segment_segment, Contact};
pub use distance::distance;
pub use fit::fit_capsule;
pub use model::{
    CollisionModel, ExcludedPair, Geometry, Obstacle, Pair, Side, NEUTRAL_EXCLUSION_DISTANCE,
    PERMANENT_PROXIMITY_DISTANCE, PROXIMITY_SAMPLES,
};
pub use query::{CollisionData, PairDistance};
pub use shapes::{ConvexHull, Shape, ShapeKind, MAX_HULL_POINTS};
pub use stl::{read_stl, read_stl_file, MAX_STL_BYTES, MAX_STL_TRIANGLES};
pub use urdf::{CollisionUrdfOptions, MeshMode};

/// The closed forms, public for tests and for callers that place shapes themselves.
pub mod closed_forms {
    pub use super::closed_form::{
        capsule_box, capsule_capsule, capsule_half_space, closest_on_segment, sphere_box, sphere_capsule,
        sphere_half_space, sphere_sphere,
    };
}
