//! Conversions between numpy / Python objects and the library's types.

use numpy::{
    AllowTypeChange, Element, PyArray1, PyArrayLikeDyn, PyArrayMethods, PyUntypedArrayMethods,
};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use serde::de::DeserializeOwned;
use serde::Serialize;
use swarmcast_core::world::Vec3;

use crate::errors::value_error;

/// True when a string argument names a TOML file rather than holding TOML text: one line ending
/// in `.toml`.
pub fn is_toml_path(text: &str) -> bool {
    text.trim_end().ends_with(".toml") && !text.contains('\n')
}

/// A numpy array of `shape` holding `data` (row-major).
pub fn array<'py, T: Element>(
    py: Python<'py>,
    shape: &[usize],
    data: Vec<T>,
) -> PyResult<Bound<'py, PyAny>> {
    Ok(PyArray1::from_vec(py, data).reshape(shape)?.into_any())
}

/// An (k, 3) numpy array of points.
pub fn points_array<'py>(py: Python<'py>, points: &[Vec3]) -> PyResult<Bound<'py, PyAny>> {
    array(
        py,
        &[points.len(), 3],
        points.iter().flatten().copied().collect(),
    )
}

/// Reads an array-like of float64s (any numeric dtype, nested lists too) as (shape, data).
pub fn floats(obj: &Bound<'_, PyAny>, what: &str) -> PyResult<(Vec<usize>, Vec<f64>)> {
    let array: PyArrayLikeDyn<'_, f64, AllowTypeChange> = obj
        .extract()
        .map_err(|_| value_error(format!("{what}: expected an array of numbers")))?;
    let shape = array.shape().to_vec();
    let data = array.as_array().iter().copied().collect();
    Ok((shape, data))
}

/// Reads a (k, 3) array of points (`None`, or an empty array, is no point).
pub fn points(obj: Option<&Bound<'_, PyAny>>, what: &str) -> PyResult<Vec<Vec3>> {
    let Some(obj) = obj.filter(|o| !o.is_none()) else {
        return Ok(Vec::new());
    };
    let (shape, data) = floats(obj, what)?;
    if data.is_empty() {
        return Ok(Vec::new());
    }
    if shape.len() != 2 || shape[1] != 3 {
        return Err(value_error(format!(
            "{what}: expected shape (k, 3), got {shape:?}"
        )));
    }
    Ok(data.chunks_exact(3).map(|c| [c[0], c[1], c[2]]).collect())
}

/// Reads one 3-vector (a sequence or array of three numbers).
pub fn vec3(obj: &Bound<'_, PyAny>, what: &str) -> PyResult<Vec3> {
    let (shape, data) = floats(obj, what)?;
    if shape != [3] {
        return Err(value_error(format!(
            "{what}: expected 3 numbers, got shape {shape:?}"
        )));
    }
    Ok([data[0], data[1], data[2]])
}

/// Reads ids (a sequence of non-negative integers); `None` numbers `0..count`.
pub fn ids(obj: Option<&Bound<'_, PyAny>>, count: usize, what: &str) -> PyResult<Vec<u64>> {
    let Some(obj) = obj.filter(|o| !o.is_none()) else {
        return Ok((0..count as u64).collect());
    };
    let ids: Vec<u64> = obj.extract().map_err(|_| {
        value_error(format!(
            "{what}: expected a sequence of non-negative integers"
        ))
    })?;
    if ids.len() != count {
        return Err(value_error(format!(
            "{what}: {} ids for {count} bodies",
            ids.len()
        )));
    }
    Ok(ids)
}

/// One optional number per body (`None`: no numbers, every body takes its default); the count
/// must match. The values are checked where they are used.
pub fn per_body(
    obj: Option<&Bound<'_, PyAny>>,
    count: usize,
    what: &str,
) -> PyResult<Vec<Option<f64>>> {
    let Some(obj) = obj.filter(|o| !o.is_none()) else {
        return Ok(vec![None; count]);
    };
    let values: Vec<f64> = obj
        .extract()
        .map_err(|_| value_error(format!("{what}: expected a sequence of numbers")))?;
    if values.len() != count {
        return Err(value_error(format!(
            "{what}: {} values for {count} bodies",
            values.len()
        )));
    }
    Ok(values.into_iter().map(Some).collect())
}

/// Deserializes `obj` (a dict of plain values, as the TOML/JSON form of `T` would hold) into `T`
/// directly from the Python objects (`pythonize`): integers stay integers, NaN and infinities
/// reach `T`'s own checks; the error names `what` and the field, as the file loaders do.
pub fn from_python<T: DeserializeOwned>(obj: &Bound<'_, PyAny>, what: &str) -> PyResult<T> {
    let mut input = pythonize::Depythonizer::from_object(obj);
    serde_path_to_error::deserialize(&mut input).map_err(|e| {
        let path = e.path().to_string();
        let reason = e.into_inner();
        if path.is_empty() || path == "." {
            value_error(format!("{what}: {reason}"))
        } else {
            value_error(format!("{what}: field `{path}`: {reason}"))
        }
    })
}

/// `value` as Python objects (dicts, lists, ints, floats — NaN and infinities included — and
/// strings), converted directly (`pythonize`).
pub fn to_python<'py, T: Serialize>(py: Python<'py>, value: &T) -> PyResult<Bound<'py, PyAny>> {
    pythonize::pythonize(py, value).map_err(|e| value_error(e.to_string()))
}

/// A dict from name–object pairs.
pub fn dict<'py>(
    py: Python<'py>,
    items: impl IntoIterator<Item = (&'static str, Bound<'py, PyAny>)>,
) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    for (k, v) in items {
        d.set_item(k, v)?;
    }
    Ok(d)
}
