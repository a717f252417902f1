//! A controller used by one thread at a time, and batches that stop on
//! Ctrl-C: the borrow of a controller as a clear error, and a batch filled
//! block by block with the GIL released, checking for signals in between.

use std::ops::Range;
use std::time::{Duration, Instant};

use numpy::PyArrayMethods;
use pyo3::prelude::*;
use pyo3::PyClass;

use crate::convert::{mut_slice, numpy_zeros};
use crate::errors::raise;

/// The object borrowed for a change, or a `DiffikError` when another thread
/// holds it (a `track` or a batched `step` running there): a controller has
/// its own workspace and state, so it is single-threaded.
pub(crate) fn exclusive<'py, T: PyClass<Frozen = pyo3::pyclass::boolean_struct::False>>(
    obj: &Bound<'py, T>,
) -> PyResult<PyRefMut<'py, T>> {
    obj.try_borrow_mut().map_err(|_| in_use(obj.py()))
}

/// The object borrowed to be read, or the same error as [`exclusive`]
/// while another thread changes it.
pub(crate) fn shared<'py, T: PyClass>(obj: &Bound<'py, T>) -> PyResult<PyRef<'py, T>> {
    obj.try_borrow().map_err(|_| in_use(obj.py()))
}

fn in_use(py: Python<'_>) -> PyErr {
    raise(
        py,
        "DiffikError",
        "this controller is in use by another thread (a track() or a step() running there); a controller is \
         single-threaded (it keeps its own workspace and state): make one controller per thread, built with the \
         same arguments"
            .into(),
    )
}

/// How long a block of a batch runs between two checks for Ctrl-C.
const BLOCK_TIME: Duration = Duration::from_millis(50);

/// A new `(rows, width)` numpy array filled by `fill(range, out)` over
/// blocks of rows (`out` holds the block's rows), each with the GIL
/// released, in order; between blocks, Ctrl-C (`KeyboardInterrupt`) is
/// checked. The blocks start at one row and grow or shrink toward 50 ms
/// each, so a batch of a million rows, or of rows of a second each, stops
/// within a fraction of a second (or a row).
pub(crate) fn filled_rows<'py, E, F>(
    py: Python<'py>,
    rows: usize,
    width: usize,
    mut fill: F,
) -> PyResult<Result<Bound<'py, PyAny>, E>>
where
    E: Send,
    F: FnMut(Range<usize>, &mut [f64]) -> Result<(), E> + Send,
{
    let array = numpy_zeros(py, &[rows, width])?;
    {
        let mut rw = array.try_readwrite()?;
        let out = mut_slice(&mut rw)?;
        if width == 0 {
            if let Err(e) = py.detach(|| fill(0..rows, out)) {
                return Ok(Err(e));
            }
        } else {
            let mut start = 0;
            let mut block: usize = 1;
            while start < rows {
                let end = rows.min(start.saturating_add(block));
                let chunk = &mut out[start * width..end * width];
                let began = Instant::now();
                if let Err(e) = py.detach(|| fill(start..end, chunk)) {
                    return Ok(Err(e));
                }
                py.check_signals()?;
                let took = began.elapsed();
                if took < BLOCK_TIME / 2 {
                    block = block.saturating_mul(2);
                } else if took > BLOCK_TIME * 2 {
                    block = (block / 2).max(1);
                }
                start = end;
            }
        }
    }
    Ok(Ok(array.into_any()))
}

/// Refuses a NaN or infinite target twist (one `[v; w]` or `N x 6` of them),
/// naming it, before a controller's solver meets it as a cost.
pub(crate) fn finite_twists(py: Python<'_>, twists: &[f64]) -> PyResult<()> {
    match twists.iter().position(|v| !v.is_finite()) {
        None => Ok(()),
        Some(i) => {
            let at = if twists.len() == 6 { format!("index {i}") } else { format!("row {}, index {}", i / 6, i % 6) };
            Err(raise(
                py,
                "NonFiniteError",
                format!("target_twist must be finite ([v; w], m/s and rad/s), got {} at {at}", twists[i]),
            ))
        }
    }
}
