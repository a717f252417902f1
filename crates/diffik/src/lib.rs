//! diffik: Jacobian-based robot kinematics and Cartesian control.
//!
//! A [`Model`] is an immutable serial chain loaded from URDF, a DH table,
//! screw axes, code ([`ModelBuilder`]) or a built-in ([`robots`]). Each query
//! gets its own [`Data`] workspace, made once by [`Model::data`]:
//!
//! ```
//! use diffik::{robots, Reference};
//! let robot = robots::panda()?;
//! let mut data = robot.data();
//! let q = robot.neutral();
//! let pose = robot.fk(&mut data, &q)?;                       // tip in the base frame
//! let j = robot.jacobian(&mut data, &q, Reference::World)?;  // 6 x 7, rows [v; w]
//! assert_eq!(j.ncols(), 7);
//! assert!(pose.translation.z > 0.0);
//! # Ok::<(), diffik::Error>(())
//! ```
//!
//! Units are SI (m, rad); twists are `[v; w]` and wrenches `[f; m]`.

pub mod analysis;
pub mod batch;
pub mod collision;
mod com;
pub mod control;
mod data;
mod dense;
pub mod error;
pub mod ik;
pub mod jacobian;
pub mod kinematics;
pub mod linalg;
pub mod model;
mod relative;
pub mod spatial;
pub mod statics;

pub use analysis::{Report, SingularityKind};
pub use collision::{CollisionData, CollisionModel};
pub use data::Data;
/// The dense quadratic-program solver; see [`qp::QpWorkspace`].
pub use dense::qp;
pub use error::{Error, Result};
pub use jacobian::Reference;
/// The [`linalg`] operations on row-major batches; see [`linalg::batch`].
pub use linalg::batch as linalg_batch;
pub use model::{
    robots, DhConvention, DhRow, FloatingBase, Frame, FrameId, Joint, JointKind, Limits, Mimic, Model, ModelBuilder,
    ScrewAxis, UrdfOptions, MAX_URDF_DEPTH,
};
pub use spatial::SE3;
