//! numpy and Python values in and out: float64 vectors and matrices, JSON-like values.

use numpy::{PyArray1, PyArray2, PyArrayMethods, PyUntypedArrayMethods};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};

/// Longest vector a call reads (joints, task axes, obstacles): far beyond any robot, small
/// enough that a mistaken size is refused before it allocates.
pub const MAX_ENTRIES: usize = 4096;

/// A float64 vector from a 1-D numpy array or any sequence of numbers; `what` names it in
/// errors. Sizes are checked by the Rust call that reads it.
pub fn vector(obj: &Bound<'_, PyAny>, what: &str) -> PyResult<Vec<f64>> {
    vector_up_to(obj, what, MAX_ENTRIES)
}

/// [`vector`] with at most `max` entries.
pub fn vector_up_to(obj: &Bound<'_, PyAny>, what: &str, max: usize) -> PyResult<Vec<f64>> {
    let values = if let Ok(array) = obj.cast::<PyArray1<f64>>() {
        bounded_by(what, array.len(), max)?;
        array
            .to_vec()
            .map_err(|e| PyValueError::new_err(format!("{what}: {e}")))?
    } else {
        let len = obj.len().map_err(|_| {
            PyValueError::new_err(format!("{what}: expected a sequence of numbers"))
        })?;
        bounded_by(what, len, max)?;
        obj.extract::<Vec<f64>>()
            .map_err(|e| PyValueError::new_err(format!("{what}: expected numbers ({e})")))?
    };
    bounded_by(what, values.len(), max)?;
    Ok(values)
}

/// A number that is not a sequence (a Python or numpy scalar), or None: a 1-element array is a
/// sequence here, not a number.
pub fn scalar(obj: &Bound<'_, PyAny>) -> Option<f64> {
    if obj.len().is_ok() {
        return None;
    }
    obj.extract::<f64>().ok()
}

/// Refuses more than [`MAX_ENTRIES`] entries.
pub fn bounded(what: &str, len: usize) -> PyResult<()> {
    bounded_by(what, len, MAX_ENTRIES)
}

/// Refuses more than `max` entries.
fn bounded_by(what: &str, len: usize, max: usize) -> PyResult<()> {
    if len > max {
        return Err(PyValueError::new_err(format!(
            "{what}: {len} entries, at most {max} are accepted"
        )));
    }
    Ok(())
}

/// A 1-D float64 array.
pub fn array1<'py>(py: Python<'py>, values: &[f64]) -> Bound<'py, PyArray1<f64>> {
    PyArray1::from_slice(py, values)
}

/// A rows × cols float64 array from a row-major closure.
pub fn array2<'py>(
    py: Python<'py>,
    rows: usize,
    cols: usize,
    entry: impl Fn(usize, usize) -> f64,
) -> Bound<'py, PyArray2<f64>> {
    let data: Vec<f64> = (0..rows * cols)
        .map(|k| entry(k / cols, k % cols))
        .collect();
    PyArray1::from_vec(py, data)
        .reshape([rows, cols])
        .expect("rows × cols entries reshape to rows × cols")
}

/// A JSON value as the Python value `json.loads` would give.
pub fn json_to_py<'py>(py: Python<'py>, value: &serde_json::Value) -> PyResult<Bound<'py, PyAny>> {
    use serde_json::Value;
    Ok(match value {
        Value::Null => py.None().into_bound(py),
        Value::Bool(b) => b.into_pyobject(py)?.to_owned().into_any(),
        Value::Number(n) => match n.as_i64() {
            Some(i) if !n.is_f64() => i.into_pyobject(py)?.into_any(),
            _ => n.as_f64().unwrap_or(f64::NAN).into_pyobject(py)?.into_any(),
        },
        Value::String(s) => s.into_pyobject(py)?.into_any(),
        Value::Array(items) => {
            let list = PyList::empty(py);
            for item in items {
                list.append(json_to_py(py, item)?)?;
            }
            list.into_any()
        }
        Value::Object(map) => {
            let dict = PyDict::new(py);
            for (k, v) in map {
                dict.set_item(k, json_to_py(py, v)?)?;
            }
            dict.into_any()
        }
    })
}
