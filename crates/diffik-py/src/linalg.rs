//! `diffik.linalg`: pseudo-inverses, damped least squares, closed forms,
//! weighted inverses and null-space projection on one matrix `(m, n)` or a
//! batch `(N, m, n)`. The Python wrappers with the documentation are in
//! `python/diffik/linalg.py`; these functions convert, release the GIL for
//! batches and map errors.

use diffik::linalg_batch as lb;
use numpy::PyReadonlyArrayDyn;
use pyo3::prelude::*;

use crate::convert::{f64_array, shape_of, shape_str, slice, to_numpy, zeros};
use crate::errors::{raise, IntoPyResult};

/// Matrices given as `(m, n)` or `(N, m, n)`.
struct Mats<'py> {
    array: PyReadonlyArrayDyn<'py, f64>,
    batch: Option<usize>,
    m: usize,
    n: usize,
}

impl Mats<'_> {
    fn count(&self) -> usize {
        self.batch.unwrap_or(1)
    }

    /// The output shape: `(a, b)` or `(N, a, b)` (`b = None` for a vector per matrix).
    fn shape(&self, a: usize, b: Option<usize>) -> Vec<usize> {
        let mut s = Vec::with_capacity(3);
        if let Some(n) = self.batch {
            s.push(n);
        }
        s.push(a);
        if let Some(b) = b {
            s.push(b);
        }
        s
    }
}

fn matrices<'py>(obj: &Bound<'py, PyAny>) -> PyResult<Mats<'py>> {
    let py = obj.py();
    let array = f64_array(obj, "J")?;
    let shape = shape_of(&array);
    let (batch, m, n) = match shape.as_slice() {
        [m, n] => (None, *m, *n),
        [b, m, n] => (Some(*b), *m, *n),
        _ => {
            return Err(raise(
                py,
                "ShapeError",
                format!("expected J of shape (m, n) or (N, m, n), got shape {}", shape_str(&shape)),
            ))
        }
    };
    if m == 0 || n == 0 {
        return Err(raise(
            py,
            "ShapeError",
            format!("expected J with at least one row and one column, got shape {}", shape_str(&shape)),
        ));
    }
    Ok(Mats { array, batch, m, n })
}

/// A vector per matrix: `(size,)`, shared, or `(N, size)` for a batch of N.
fn vectors<'py>(
    obj: &Bound<'py, PyAny>,
    what: &str,
    size: usize,
    meaning: &str,
    mats: &Mats<'_>,
) -> PyResult<PyReadonlyArrayDyn<'py, f64>> {
    let py = obj.py();
    let array = f64_array(obj, what)?;
    let shape = shape_of(&array);
    let ok = match (shape.as_slice(), mats.batch) {
        ([k], _) => *k == size,
        ([b, k], Some(n)) => *b == n && *k == size,
        _ => false,
    };
    if ok {
        return Ok(array);
    }
    let expected = match mats.batch {
        Some(n) => format!("({size},) or ({n}, {size})"),
        None => format!("({size},)"),
    };
    Err(raise(
        py,
        "ShapeError",
        format!("expected {what} of shape {expected} ({meaning}), got shape {}", shape_str(&shape)),
    ))
}

/// Runs `f(values, m, n, batch, out)` and wraps `out` (`per_item` values per
/// matrix) as an array of `shape`; the GIL is released for batches.
fn run<'py, F>(
    py: Python<'py>,
    mats: &Mats<'_>,
    per_item: usize,
    shape: Vec<usize>,
    f: F,
) -> PyResult<Bound<'py, PyAny>>
where
    F: FnOnce(&[f64], usize, usize, bool, &mut [f64]) -> diffik::Result<()> + Send,
{
    let values = slice(&mats.array)?;
    let (m, n) = (mats.m, mats.n);
    let mut out = zeros(mats.count() * per_item)?;
    match mats.batch {
        None => f(values, m, n, false, &mut out).py(py)?,
        Some(_) => py.detach(|| f(values, m, n, true, &mut out)).py(py)?,
    }
    to_numpy(py, &shape, out)
}

#[pyfunction]
pub(crate) fn _linalg_pinv<'py>(j: &Bound<'py, PyAny>, rcond: f64) -> PyResult<Bound<'py, PyAny>> {
    let mats = matrices(j)?;
    let (m, n) = (mats.m, mats.n);
    run(j.py(), &mats, n * m, mats.shape(n, Some(m)), |v, m, n, b, o| lb::pinv(v, m, n, rcond, b, o))
}

#[pyfunction]
pub(crate) fn _linalg_singular_values<'py>(j: &Bound<'py, PyAny>) -> PyResult<Bound<'py, PyAny>> {
    let mats = matrices(j)?;
    let k = mats.m.min(mats.n);
    run(j.py(), &mats, k, mats.shape(k, None), lb::singular_values)
}

#[pyfunction]
pub(crate) fn _linalg_dls<'py>(j: &Bound<'py, PyAny>, damping: f64) -> PyResult<Bound<'py, PyAny>> {
    let mats = matrices(j)?;
    let (m, n) = (mats.m, mats.n);
    run(j.py(), &mats, n * m, mats.shape(n, Some(m)), |v, m, n, b, o| lb::dls(v, m, n, damping, b, o))
}

#[pyfunction]
pub(crate) fn _linalg_dls_adaptive<'py>(
    j: &Bound<'py, PyAny>,
    threshold: f64,
    lambda_max: f64,
) -> PyResult<(Bound<'py, PyAny>, Bound<'py, PyAny>)> {
    let py = j.py();
    let mats = matrices(j)?;
    let values = slice(&mats.array)?;
    let (m, n, count) = (mats.m, mats.n, mats.count());
    let mut out = zeros(count * n * m)?;
    let mut lambdas = zeros(count)?;
    let batch = mats.batch.is_some();
    let mut f = || lb::dls_adaptive(values, m, n, threshold, lambda_max, batch, &mut out, &mut lambdas);
    if batch {
        py.detach(f).py(py)?;
    } else {
        f().py(py)?;
    }
    let lambda_shape = match mats.batch {
        Some(b) => vec![b],
        None => vec![],
    };
    Ok((to_numpy(py, &mats.shape(n, Some(m)), out)?, to_numpy(py, &lambda_shape, lambdas)?))
}

#[pyfunction]
pub(crate) fn _linalg_right_inverse<'py>(j: &Bound<'py, PyAny>) -> PyResult<Bound<'py, PyAny>> {
    let mats = matrices(j)?;
    let (m, n) = (mats.m, mats.n);
    run(j.py(), &mats, n * m, mats.shape(n, Some(m)), lb::right_inverse)
}

#[pyfunction]
pub(crate) fn _linalg_left_inverse<'py>(j: &Bound<'py, PyAny>) -> PyResult<Bound<'py, PyAny>> {
    let mats = matrices(j)?;
    let (m, n) = (mats.m, mats.n);
    run(j.py(), &mats, n * m, mats.shape(n, Some(m)), lb::left_inverse)
}

#[pyfunction]
pub(crate) fn _linalg_inverse<'py>(j: &Bound<'py, PyAny>) -> PyResult<Bound<'py, PyAny>> {
    let mats = matrices(j)?;
    let (m, n) = (mats.m, mats.n);
    run(j.py(), &mats, n * m, mats.shape(n, Some(m)), lb::inverse)
}

#[pyfunction]
#[pyo3(signature = (j, joint_weights, task_weights, rcond))]
pub(crate) fn _linalg_weighted_pinv<'py>(
    j: &Bound<'py, PyAny>,
    joint_weights: Option<&Bound<'py, PyAny>>,
    task_weights: Option<&Bound<'py, PyAny>>,
    rcond: f64,
) -> PyResult<Bound<'py, PyAny>> {
    let mats = matrices(j)?;
    let (m, n) = (mats.m, mats.n);
    let wq = match joint_weights {
        Some(w) => Some(vectors(w, "joint_weights", n, "one weight > 0 per column of J", &mats)?),
        None => None,
    };
    let wx = match task_weights {
        Some(w) => Some(vectors(w, "task_weights", m, "one weight >= 0 per row of J", &mats)?),
        None => None,
    };
    let ones_q = vec![1.0; n];
    let ones_x = vec![1.0; m];
    let wq = match &wq {
        Some(a) => slice(a)?,
        None => &ones_q[..],
    };
    let wx = match &wx {
        Some(a) => slice(a)?,
        None => &ones_x[..],
    };
    run(j.py(), &mats, n * m, mats.shape(n, Some(m)), |v, m, n, b, o| lb::weighted_pinv(v, m, n, wq, wx, rcond, b, o))
}

#[pyfunction]
pub(crate) fn _linalg_nullspace_projector<'py>(j: &Bound<'py, PyAny>, rcond: f64) -> PyResult<Bound<'py, PyAny>> {
    let mats = matrices(j)?;
    let n = mats.n;
    run(j.py(), &mats, n * n, mats.shape(n, Some(n)), |v, m, n, b, o| lb::nullspace_projector(v, m, n, rcond, b, o))
}

#[pyfunction]
pub(crate) fn _linalg_sdls<'py>(
    j: &Bound<'py, PyAny>,
    x_dot: &Bound<'py, PyAny>,
    gamma_max: f64,
) -> PyResult<Bound<'py, PyAny>> {
    let mats = matrices(j)?;
    let (m, n) = (mats.m, mats.n);
    let x = vectors(x_dot, "x_dot", m, "one value per row of J", &mats)?;
    let xs = slice(&x)?;
    run(j.py(), &mats, n, mats.shape(n, None), |v, m, n, b, o| lb::sdls(v, m, n, xs, gamma_max, b, o))
}

#[pyfunction]
pub(crate) fn _linalg_solve_with_nullspace<'py>(
    j: &Bound<'py, PyAny>,
    x_dot: &Bound<'py, PyAny>,
    q_dot0: &Bound<'py, PyAny>,
    rcond: f64,
) -> PyResult<Bound<'py, PyAny>> {
    let mats = matrices(j)?;
    let (m, n) = (mats.m, mats.n);
    let x = vectors(x_dot, "x_dot", m, "one value per row of J", &mats)?;
    let z = vectors(q_dot0, "q_dot0", n, "one value per column of J", &mats)?;
    let (xs, zs) = (slice(&x)?, slice(&z)?);
    run(j.py(), &mats, n, mats.shape(n, None), |v, m, n, b, o| lb::solve_with_nullspace(v, m, n, xs, zs, rcond, b, o))
}

#[pyfunction]
pub(crate) fn _linalg_solve_pinv<'py>(
    j: &Bound<'py, PyAny>,
    x_dot: &Bound<'py, PyAny>,
    rcond: f64,
) -> PyResult<Bound<'py, PyAny>> {
    let mats = matrices(j)?;
    let (m, n) = (mats.m, mats.n);
    let x = vectors(x_dot, "x_dot", m, "one value per row of J", &mats)?;
    let xs = slice(&x)?;
    run(j.py(), &mats, n, mats.shape(n, None), |v, m, n, b, o| lb::solve_pinv(v, m, n, xs, rcond, b, o))
}

#[pyfunction]
pub(crate) fn _linalg_solve_dls<'py>(
    j: &Bound<'py, PyAny>,
    x_dot: &Bound<'py, PyAny>,
    damping: f64,
) -> PyResult<Bound<'py, PyAny>> {
    let mats = matrices(j)?;
    let (m, n) = (mats.m, mats.n);
    let x = vectors(x_dot, "x_dot", m, "one value per row of J", &mats)?;
    let xs = slice(&x)?;
    run(j.py(), &mats, n, mats.shape(n, None), |v, m, n, b, o| lb::solve_dls(v, m, n, xs, damping, b, o))
}

#[pyfunction]
pub(crate) fn _linalg_solve_dls_adaptive<'py>(
    j: &Bound<'py, PyAny>,
    x_dot: &Bound<'py, PyAny>,
    threshold: f64,
    lambda_max: f64,
) -> PyResult<(Bound<'py, PyAny>, Bound<'py, PyAny>)> {
    let py = j.py();
    let mats = matrices(j)?;
    let (m, n, count) = (mats.m, mats.n, mats.count());
    let x = vectors(x_dot, "x_dot", m, "one value per row of J", &mats)?;
    let (values, xs) = (slice(&mats.array)?, slice(&x)?);
    let mut out = zeros(count * n)?;
    let mut lambdas = zeros(count)?;
    let batch = mats.batch.is_some();
    let mut f = || lb::solve_dls_adaptive(values, m, n, xs, threshold, lambda_max, batch, &mut out, &mut lambdas);
    if batch {
        py.detach(f).py(py)?;
    } else {
        f().py(py)?;
    }
    let lambda_shape = match mats.batch {
        Some(b) => vec![b],
        None => vec![],
    };
    Ok((to_numpy(py, &mats.shape(n, None), out)?, to_numpy(py, &lambda_shape, lambdas)?))
}

/// Registers the functions in the extension module.
pub(crate) fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(_linalg_pinv, m)?)?;
    m.add_function(wrap_pyfunction!(_linalg_singular_values, m)?)?;
    m.add_function(wrap_pyfunction!(_linalg_dls, m)?)?;
    m.add_function(wrap_pyfunction!(_linalg_dls_adaptive, m)?)?;
    m.add_function(wrap_pyfunction!(_linalg_right_inverse, m)?)?;
    m.add_function(wrap_pyfunction!(_linalg_left_inverse, m)?)?;
    m.add_function(wrap_pyfunction!(_linalg_inverse, m)?)?;
    m.add_function(wrap_pyfunction!(_linalg_weighted_pinv, m)?)?;
    m.add_function(wrap_pyfunction!(_linalg_nullspace_projector, m)?)?;
    m.add_function(wrap_pyfunction!(_linalg_sdls, m)?)?;
    m.add_function(wrap_pyfunction!(_linalg_solve_with_nullspace, m)?)?;
    m.add_function(wrap_pyfunction!(_linalg_solve_pinv, m)?)?;
    m.add_function(wrap_pyfunction!(_linalg_solve_dls, m)?)?;
    m.add_function(wrap_pyfunction!(_linalg_solve_dls_adaptive, m)?)?;
    Ok(())
}
