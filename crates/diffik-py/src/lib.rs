//! Python bindings of diffik: conversion, GIL release and error mapping
//! only; all kinematics lives in the `diffik` crate.

mod analysis;
mod clones;
mod collision;
mod constructors;
mod control;
mod control_nullspace;
mod control_result;
mod convert;
mod errors;
mod exclusive;
mod ik;
mod ik_options;
mod ik_targets;
mod linalg;
mod model;
mod orientation;
mod qp;
mod qp_wholebody;
mod spatial;
mod statics;
mod track;
mod trajectory;
mod whole;

use pyo3::prelude::*;

#[pymodule]
fn _diffik(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    m.add_class::<model::PyModel>()?;
    m.add_class::<constructors::PyBuilder>()?;
    m.add_function(wrap_pyfunction!(constructors::from_dh, m)?)?;
    m.add_function(wrap_pyfunction!(constructors::from_screws, m)?)?;
    m.add_function(wrap_pyfunction!(constructors::robot, m)?)?;
    m.add_function(wrap_pyfunction!(constructors::robot_names, m)?)?;
    m.add_class::<ik_options::PyIkOptions>()?;
    m.add_class::<ik::PyIkResult>()?;
    m.add_class::<ik::PyIkBatchResult>()?;
    m.add_class::<ik::PyIkSolver>()?;
    m.add_class::<ik_targets::PyMultiIkResult>()?;
    m.add_function(wrap_pyfunction!(ik::ik, m)?)?;
    m.add_function(wrap_pyfunction!(ik::ik_all, m)?)?;
    linalg::register(m)?;
    analysis::register(m)?;
    statics::register(m)?;
    collision::register(m)?;
    spatial::register(m)?;
    m.add_class::<trajectory::PyTrajectory>()?;
    m.add_function(wrap_pyfunction!(orientation::orientation_error, m)?)?;
    control::register(m)?;
    qp_wholebody::register(m)?;
    Ok(())
}
