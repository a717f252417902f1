//! numpy <-> Rust conversion: any array-like in, C-contiguous float64 out.

use numpy::ndarray::{Array, IxDyn};
use numpy::{IntoPyArray, PyArrayDyn, PyArrayMethods, PyReadonlyArrayDyn, PyReadwriteArrayDyn, PyUntypedArrayMethods};
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::errors::{raise, to_py};

/// A copy of `obj`'s values when it is a C-contiguous float64 array of
/// `shape`; `None` for anything else (then [`f64_array`] converts or
/// explains). A copy skips numpy's borrow tracking, which costs more than
/// copying the few values of one pose or one configuration.
pub(crate) fn small_f64(obj: &Bound<'_, PyAny>, shape: &[usize]) -> Option<Vec<f64>> {
    let a = obj.cast::<PyArrayDyn<f64>>().ok()?;
    if a.shape() != shape || !a.is_c_contiguous() {
        return None;
    }
    a.to_vec().ok()
}

/// Views `obj` as a C-contiguous float64 array, converting (lists, ints,
/// float32, strided or read-only views) only when it is not one already.
pub(crate) fn f64_array<'py>(obj: &Bound<'py, PyAny>, what: &str) -> PyResult<PyReadonlyArrayDyn<'py, f64>> {
    if let Ok(a) = obj.cast::<PyArrayDyn<f64>>() {
        if a.is_c_contiguous() {
            if let Ok(r) = a.try_readonly() {
                return Ok(r);
            }
        }
    }
    let py = obj.py();
    let numpy = py.import("numpy")?;
    let not_numbers =
        |e: PyErr| raise(py, "InvalidParameterError", format!("{what} must be an array of numbers: {}", e.value(py)));
    // Only real numbers: numpy would parse strings ("0.5") and drop the
    // imaginary part of complex values with a mere warning.
    let raw = numpy.call_method1("asarray", (obj,)).map_err(not_numbers)?;
    let kind: String = raw.getattr("dtype")?.getattr("kind")?.extract()?;
    if !matches!(kind.as_str(), "b" | "i" | "u" | "f") {
        let got = match kind.as_str() {
            "c" => "complex values (pass the real part, e.g. np.real(x), if that is what you mean)".to_string(),
            "U" | "S" => "text; convert strings to numbers first".to_string(),
            _ => format!("values of dtype {}", raw.getattr("dtype")?.str()?),
        };
        return Err(raise(py, "InvalidParameterError", format!("{what} must be an array of real numbers, got {got}")));
    }
    let kwargs = PyDict::new(py);
    kwargs.set_item("dtype", numpy.getattr("float64")?)?;
    let converted = numpy.call_method("ascontiguousarray", (raw,), Some(&kwargs)).map_err(not_numbers)?;
    let array = converted.cast_into::<PyArrayDyn<f64>>()?;
    Ok(array.try_readonly()?)
}

/// The contiguous data of a readonly array (always available after `f64_array`).
pub(crate) fn slice<'a>(a: &'a PyReadonlyArrayDyn<'_, f64>) -> PyResult<&'a [f64]> {
    a.as_slice().map_err(|e| pyo3::exceptions::PyValueError::new_err(e.to_string()))
}

/// The contiguous data of an array made by this crate.
pub(crate) fn mut_slice<'a>(a: &'a mut PyReadwriteArrayDyn<'_, f64>) -> PyResult<&'a mut [f64]> {
    a.as_slice_mut().map_err(|e| pyo3::exceptions::PyValueError::new_err(e.to_string()))
}

/// A new numpy array of `shape`, filled by `fill` with the GIL released.
///
/// The buffer comes from numpy's allocator, which asks the kernel for huge
/// pages on large arrays: for a batch of 100,000 Jacobians that saves
/// thousands of page faults over a `Vec` handed to numpy afterwards.
pub(crate) fn filled_array<'py, E, F>(
    py: Python<'py>,
    shape: &[usize],
    fill: F,
) -> PyResult<Result<Bound<'py, PyAny>, E>>
where
    E: Send,
    F: FnOnce(&mut [f64]) -> Result<(), E> + Send,
{
    let array = numpy_zeros(py, shape)?;
    let outcome = {
        let mut rw = array.try_readwrite()?;
        let out = mut_slice(&mut rw)?;
        py.detach(|| fill(out))
    };
    Ok(outcome.map(|()| array.into_any()))
}

/// A new zero-filled numpy array of `shape`. Large ones are made by
/// `numpy.zeros`, which raises `MemoryError` when they do not fit (numpy's C
/// allocator behind rust-numpy's `zeros` would give a null pointer, a panic).
pub(crate) fn numpy_zeros<'py>(py: Python<'py>, shape: &[usize]) -> PyResult<Bound<'py, PyArrayDyn<f64>>> {
    const SMALL_BYTES: usize = 1 << 16;
    let len = shape.iter().try_fold(1usize, |a, &d| a.checked_mul(d));
    match len {
        Some(l) if l <= SMALL_BYTES / 8 => Ok(PyArrayDyn::<f64>::zeros(py, IxDyn(shape), false)),
        Some(_) => {
            let numpy = py.import("numpy")?;
            let shape = pyo3::types::PyTuple::new(py, shape)?;
            Ok(numpy.call_method1("zeros", (shape,))?.cast_into::<PyArrayDyn<f64>>()?)
        }
        None => Err(pyo3::exceptions::PyMemoryError::new_err(format!(
            "cannot allocate an array of shape {}: its size overflows",
            shape_str(shape)
        ))),
    }
}

/// A zero-filled vector of `len` values; `MemoryError` when it does not fit.
pub(crate) fn zeros(len: usize) -> PyResult<Vec<f64>> {
    let mut v = Vec::new();
    v.try_reserve_exact(len).map_err(|_| {
        pyo3::exceptions::PyMemoryError::new_err(format!("cannot allocate {len} values ({} MB)", len / 125_000))
    })?;
    v.resize(len, 0.0);
    Ok(v)
}

/// A new numpy array of `shape` holding `values` (moved, not copied).
pub(crate) fn to_numpy<'py>(py: Python<'py>, shape: &[usize], values: Vec<f64>) -> PyResult<Bound<'py, PyAny>> {
    let array = Array::from_shape_vec(IxDyn(shape), values)
        .map_err(|e| pyo3::exceptions::PyValueError::new_err(e.to_string()))?;
    Ok(array.into_pyarray(py).into_any())
}

/// `(a, b, c)` for error messages.
pub(crate) fn shape_str(shape: &[usize]) -> String {
    let parts: Vec<String> = shape.iter().map(|d| d.to_string()).collect();
    if parts.len() == 1 {
        format!("({},)", parts[0])
    } else {
        format!("({})", parts.join(", "))
    }
}

/// The shape of a readonly array.
pub(crate) fn shape_of(a: &PyReadonlyArrayDyn<'_, f64>) -> Vec<usize> {
    a.shape().to_vec()
}

/// Row-major copy of the `6 x nv` Jacobian held in `data`.
pub(crate) fn copy_jacobian(data: &diffik::Data, out: &mut [f64]) {
    let j = data.jacobian();
    let nv = j.ncols();
    for c in 0..nv {
        for r in 0..6 {
            out[r * nv + c] = j[(r, c)];
        }
    }
}

/// Refuses a result that overflowed the double range (finite inputs whose
/// products exceed about 1.8e308), rather than returning inf or NaN.
pub(crate) fn finite_result(py: Python<'_>, values: &[f64], what: &str) -> PyResult<()> {
    if values.iter().all(|v| v.is_finite()) {
        return Ok(());
    }
    Err(raise(
        py,
        "InvalidParameterError",
        format!("{what} overflows double precision (entries beyond 1.8e308); scale the inputs down (e.g. work in other units)"),
    ))
}

/// An integer argument (a count, a seed) as Python gives it: any size of
/// `int` is accepted here and checked by [`integer`], so that a 100-digit
/// seed is an `InvalidParameterError` rather than an `OverflowError`.
pub(crate) struct Int(pub(crate) Option<i128>);

impl<'a, 'py> FromPyObject<'a, 'py> for Int {
    type Error = PyErr;

    fn extract(obj: pyo3::Borrowed<'a, 'py, PyAny>) -> PyResult<Self> {
        match obj.extract::<i128>() {
            Ok(v) => Ok(Int(Some(v))),
            Err(e) if e.is_instance_of::<pyo3::exceptions::PyOverflowError>(obj.py()) => Ok(Int(None)),
            Err(e) => Err(e),
        }
    }
}

/// A non-negative integer argument that fits `T`; the error names it.
pub(crate) fn integer<T: TryFrom<i128>>(py: Python<'_>, name: &str, value: &Int) -> PyResult<T> {
    let reason = match value.0 {
        Some(v) => match T::try_from(v) {
            Ok(t) => return Ok(t),
            Err(_) if v < 0 => format!("got {v}; must be >= 0"),
            Err(_) => format!("got {v}; is too large"),
        },
        None => "got an integer beyond 128 bits; give a smaller one".to_string(),
    };
    Err(to_py(py, diffik::Error::InvalidParameter { name: name.to_string(), reason }))
}

/// Runs `work` on a helper thread with the GIL released and checks for
/// signals every 20 ms meanwhile. On Ctrl-C (or any signal handler that
/// raises) `work`'s `interrupted()` starts answering true, the helper is
/// joined, and the handler's exception (`KeyboardInterrupt`) is raised.
/// For calls that may run long; a short call should not pay the thread.
pub(crate) fn interruptible<T, F>(py: Python<'_>, work: F) -> PyResult<T>
where
    T: Send,
    F: FnOnce(&(dyn Fn() -> bool + Sync)) -> T + Send,
{
    use std::sync::atomic::{AtomicBool, Ordering};
    use std::sync::{Condvar, Mutex};
    use std::time::Duration;

    let stop = AtomicBool::new(false);
    let done = (Mutex::new(false), Condvar::new());
    std::thread::scope(|scope| {
        let (stop, done) = (&stop, &done);
        let handle = scope.spawn(move || {
            let out = work(&|| stop.load(Ordering::Relaxed));
            if let Ok(mut d) = done.0.lock() {
                *d = true;
            }
            done.1.notify_all();
            out
        });
        let mut pending: Option<PyErr> = None;
        loop {
            let finished = py.detach(|| match done.0.lock() {
                Ok(d) if *d => true,
                Ok(d) => done.1.wait_timeout(d, Duration::from_millis(20)).map(|(d, _)| *d).unwrap_or(true),
                Err(_) => true,
            });
            if finished || handle.is_finished() {
                break;
            }
            if pending.is_none() {
                if let Err(e) = py.check_signals() {
                    stop.store(true, Ordering::Relaxed);
                    pending = Some(e);
                }
            }
        }
        let out = handle.join();
        match (pending, out) {
            (Some(e), _) => Err(e),
            (None, Ok(v)) => Ok(v),
            (None, Err(_)) => Err(raise(py, "DiffikError", "internal error: a worker thread failed".into())),
        }
    })
}
