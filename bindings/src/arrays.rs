//! Numeric inputs: Python scalars or array-likes of any shape, broadcast together.
//!
//! Convention of the whole module: when every input is 0-d (a Python float or int, a numpy
//! scalar or a 0-d array) the outputs are Python floats; otherwise they are float64 arrays of
//! the broadcast shape.

use numpy::ndarray::{ArrayD, IxDyn};
use numpy::{PyArrayDyn, PyArrayMethods, PyUntypedArrayMethods};
use pyo3::prelude::*;
use pyo3::sync::PyOnceLock;

use crate::errors::value_error;

static NP_ASARRAY: PyOnceLock<Py<PyAny>> = PyOnceLock::new();

/// Broadcast numeric inputs, flattened in C order.
pub struct Broadcast {
    /// The broadcast shape (empty when every input is 0-d).
    pub shape: Vec<usize>,
    /// One flat vector per input, each of `shape`'s size.
    pub values: Vec<Vec<f64>>,
}

impl Broadcast {
    /// Number of elements.
    pub fn len(&self) -> usize {
        self.shape.iter().product()
    }

    /// Fails with a `ValueError` naming `names[k]` when input `k` holds NaN or ±inf.
    pub fn require_finite(&self, names: &[&str]) -> PyResult<()> {
        for (k, v) in self.values.iter().enumerate() {
            if let Some(i) = v.iter().position(|x| !x.is_finite()) {
                let name = names.get(k).copied().unwrap_or("input");
                return Err(value_error(format!(
                    "{name} must be finite, found {} at flat index {i}",
                    v[i]
                )));
            }
        }
        Ok(())
    }
}

/// `obj` as a float64 ndarray (converted with `numpy.asarray` when needed).
pub fn as_f64_array<'py>(obj: &Bound<'py, PyAny>) -> PyResult<Bound<'py, PyArrayDyn<f64>>> {
    if let Ok(a) = obj.cast::<PyArrayDyn<f64>>() {
        return Ok(a.clone());
    }
    let py = obj.py();
    let asarray = NP_ASARRAY.get_or_try_init(py, || -> PyResult<Py<PyAny>> {
        Ok(py.import("numpy")?.getattr("asarray")?.unbind())
    })?;
    let converted = asarray
        .bind(py)
        .call1((obj, "float64"))
        .map_err(|e| value_error(format!("expected a number or an array of numbers: {e}")))?;
    Ok(converted.cast_into::<PyArrayDyn<f64>>()?)
}

fn broadcast_shape(shapes: &[Vec<usize>], names: &[&str]) -> PyResult<Vec<usize>> {
    let ndim = shapes.iter().map(Vec::len).max().unwrap_or(0);
    let mut out = vec![1usize; ndim];
    for sh in shapes {
        let off = ndim - sh.len();
        for (k, &d) in sh.iter().enumerate() {
            let o = &mut out[off + k];
            if *o == 1 {
                *o = d;
            } else if d != 1 && d != *o {
                let desc: Vec<String> = shapes
                    .iter()
                    .zip(names)
                    .map(|(s, n)| format!("{n}: {s:?}"))
                    .collect();
                return Err(value_error(format!(
                    "shapes cannot be broadcast together ({})",
                    desc.join(", ")
                )));
            }
        }
    }
    Ok(out)
}

/// Converts and broadcasts `objs` (named `names` in errors).
pub fn broadcast(objs: &[&Bound<'_, PyAny>], names: &[&str]) -> PyResult<Broadcast> {
    let arrays = objs
        .iter()
        .map(|o| as_f64_array(o))
        .collect::<PyResult<Vec<_>>>()?;
    let shapes: Vec<Vec<usize>> = arrays.iter().map(|a| a.shape().to_vec()).collect();
    let shape = broadcast_shape(&shapes, names)?;
    let mut values = Vec::with_capacity(arrays.len());
    for a in &arrays {
        let ro = a.readonly();
        let view = ro.as_array();
        let b = view
            .broadcast(IxDyn(&shape))
            .ok_or_else(|| value_error("shapes cannot be broadcast together"))?;
        values.push(match b.as_slice() {
            Some(s) => s.to_vec(),
            None => b.iter().copied().collect(),
        });
    }
    Ok(Broadcast { shape, values })
}

/// A flat vector back as an array of `shape` (zero-copy), or a Python float when `shape` is
/// empty.
pub fn output<'py>(py: Python<'py>, shape: &[usize], v: Vec<f64>) -> PyResult<Bound<'py, PyAny>> {
    if shape.is_empty() {
        return Ok(v[0].into_pyobject(py)?.into_any());
    }
    let arr = ArrayD::from_shape_vec(IxDyn(shape), v)
        .map_err(|e| value_error(format!("internal shape error: {e}")))?;
    Ok(PyArrayDyn::from_owned_array(py, arr).into_any())
}

/// A flat vector as an ndarray of `shape` (always an array, also for an empty shape).
pub fn array<'py>(
    py: Python<'py>,
    shape: &[usize],
    v: Vec<f64>,
) -> PyResult<Bound<'py, PyArrayDyn<f64>>> {
    let arr = ArrayD::from_shape_vec(IxDyn(shape), v)
        .map_err(|e| value_error(format!("internal shape error: {e}")))?;
    Ok(PyArrayDyn::from_owned_array(py, arr))
}
