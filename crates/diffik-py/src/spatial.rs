//! `diffik.spatial`: exp/log of SO(3) and SE(3), Rodrigues both ways,
//! adjoints, single and batched. Every function maps items of one fixed
//! shape to items of another; a leading batch axis is kept.

use diffik::spatial::{
    axis_angle, check_pose, exp_se3, exp_so3, hat, log_se3, log_so3, pose_from_row_major, rodrigues, vee, Twist, SE3,
};
use nalgebra::{Matrix3, Vector3};
use pyo3::prelude::*;

use crate::convert::{f64_array, shape_of, shape_str, slice, to_numpy, zeros};
use crate::errors::{raise, IntoPyResult};

/// The maps this module offers: name, item shape in, item shape out.
const MAPS: [(&str, &[usize], &[usize]); 8] = [
    ("exp_so3", &[3], &[3, 3]),
    ("log_so3", &[3, 3], &[3]),
    ("exp_se3", &[6], &[4, 4]),
    ("log_se3", &[4, 4], &[6]),
    ("hat", &[3], &[3, 3]),
    ("vee", &[3, 3], &[3]),
    ("adjoint", &[4, 4], &[6, 6]),
    ("adjoint_dual", &[4, 4], &[6, 6]),
];

fn rotation(v: &[f64], what: &str) -> diffik::Result<Matrix3<f64>> {
    let r = Matrix3::from_row_slice(v);
    Ok(check_pose(&SE3::new(r, Vector3::zeros()), what)?.rotation)
}

fn write_matrix<const R: usize, const C: usize>(m: &nalgebra::SMatrix<f64, R, C>, out: &mut [f64]) {
    for r in 0..R {
        for c in 0..C {
            out[r * C + c] = m[(r, c)];
        }
    }
}

/// One item of map `name`; `what` names it in errors ("R", "T[3]").
fn apply(name: &str, v: &[f64], out: &mut [f64], what: &str) -> diffik::Result<()> {
    match name {
        "exp_so3" => write_matrix(&exp_so3(&Vector3::from_row_slice(v)), out),
        "log_so3" => out.copy_from_slice(log_so3(&rotation(v, what)?).as_slice()),
        "exp_se3" => exp_se3(&Twist::from_slice(v)?).write_row_major(out),
        "log_se3" => out.copy_from_slice(log_se3(&pose_from_row_major(v, what)?).to_vector().as_slice()),
        "hat" => write_matrix(&hat(&Vector3::from_row_slice(v)), out),
        "vee" => out.copy_from_slice(vee(&Matrix3::from_row_slice(v)).as_slice()),
        "adjoint" => write_matrix(&pose_from_row_major(v, what)?.adjoint(), out),
        "adjoint_dual" => write_matrix(&pose_from_row_major(v, what)?.adjoint_dual(), out),
        _ => {
            return Err(diffik::Error::InvalidParameter {
                name: "map".into(),
                reason: format!("unknown spatial map '{name}'"),
            })
        }
    }
    Ok(())
}

/// Applies map `name` to `x` of shape `item` or `(N, *item)`.
#[pyfunction]
#[pyo3(name = "_spatial_map")]
pub(crate) fn map<'py>(py: Python<'py>, name: &str, x: &Bound<'py, PyAny>, what: &str) -> PyResult<Bound<'py, PyAny>> {
    let Some(&(_, item, out_item)) = MAPS.iter().find(|(n, _, _)| *n == name) else {
        return Err(raise(py, "UnknownNameError", format!("unknown spatial map '{name}'")));
    };
    let a = f64_array(x, what)?;
    let shape = shape_of(&a);
    let batch = if shape == item {
        None
    } else if shape.len() == item.len() + 1 && shape[1..] == *item {
        Some(shape[0])
    } else {
        let want = shape_str(item);
        let batched = shape_str(&[&[0usize][..], item].concat()).replacen('0', "N", 1);
        return Err(raise(
            py,
            "ShapeError",
            format!("expected {what} of shape {want} or {batched}, got shape {}", shape_str(&shape)),
        ));
    };
    let values = slice(&a)?;
    if let Some(i) = values.iter().position(|v| !v.is_finite()) {
        return Err(raise(py, "NonFiniteError", format!("{what} must be finite, got {} at index {i}", values[i])));
    }
    let (n_in, n_out) = (item.iter().product::<usize>(), out_item.iter().product::<usize>());
    let count = batch.unwrap_or(1);
    let mut out = zeros(count * n_out)?;
    py.detach(|| {
        for (i, (v, o)) in values.chunks_exact(n_in).zip(out.chunks_exact_mut(n_out)).enumerate() {
            let label = if batch.is_some() { format!("{what}[{i}]") } else { what.to_string() };
            apply(name, v, o, &label)?;
        }
        Ok::<(), diffik::Error>(())
    })
    .py(py)?;
    let shape: Vec<usize> = match batch {
        None => out_item.to_vec(),
        Some(n) => [&[n][..], out_item].concat(),
    };
    to_numpy(py, &shape, out)
}

/// Rodrigues' formula: the rotation by `angle` (rad) about `axis` (any
/// nonzero length), (3, 3).
#[pyfunction]
#[pyo3(name = "_spatial_rodrigues")]
pub(crate) fn rodrigues_py<'py>(py: Python<'py>, axis: [f64; 3], angle: f64) -> PyResult<Bound<'py, PyAny>> {
    let r = rodrigues(&Vector3::from(axis), angle).py(py)?;
    let mut out = vec![0.0; 9];
    write_matrix(&r, &mut out);
    to_numpy(py, &[3, 3], out)
}

/// The unit axis and angle in [0, pi] of a rotation (3, 3).
#[pyfunction]
#[pyo3(name = "_spatial_axis_angle")]
pub(crate) fn axis_angle_py<'py>(py: Python<'py>, r: &Bound<'py, PyAny>) -> PyResult<(Bound<'py, PyAny>, f64)> {
    let a = f64_array(r, "R")?;
    let shape = shape_of(&a);
    if shape != [3, 3] {
        return Err(raise(py, "ShapeError", format!("expected R of shape (3, 3), got shape {}", shape_str(&shape))));
    }
    let (axis, angle) = axis_angle(&rotation(slice(&a)?, "R").py(py)?).py(py)?;
    Ok((to_numpy(py, &[3], axis.as_slice().to_vec())?, angle))
}

/// Adds the spatial functions to the module.
pub(crate) fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(map, m)?)?;
    m.add_function(wrap_pyfunction!(rodrigues_py, m)?)?;
    m.add_function(wrap_pyfunction!(axis_angle_py, m)?)?;
    Ok(())
}
