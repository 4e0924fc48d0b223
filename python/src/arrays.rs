//! NumPy arrays in and out: a 2-D float32 or float64 array becomes rows of
//! the network's precision, and results become arrays of a given shape.

use affcore::gwr::Real;
use numpy::{Element, PyArray1, PyArrayMethods, PyReadonlyArray2, PyUntypedArrayMethods};
use pyo3::exceptions::PyTypeError;
use pyo3::prelude::*;

/// The values of a 2-D array as the engine reads them: row after row.
pub enum Values {
    /// float32 values.
    F32(Vec<f32>),
    /// float64 values.
    F64(Vec<f64>),
}

/// A 2-D array's values and shape.
pub struct Matrix {
    /// Rows (samples).
    pub rows: usize,
    /// Values a row.
    pub dim: usize,
    /// The values, row-major.
    pub values: Values,
}

/// `a`'s shape and values, row after row (a Fortran-ordered or strided
/// array is walked in logical order by its view's iterator).
fn read<T: Element + Copy>(a: &PyReadonlyArray2<'_, T>) -> (usize, usize, Vec<T>) {
    let values = match a.as_slice() {
        Ok(slice) => slice.to_vec(),
        Err(_) => a.as_array().iter().copied().collect(),
    };
    (a.shape()[0], a.shape()[1], values)
}

impl Matrix {
    /// Reads `x`, a 2-D float32 or float64 NumPy array; `name` names the
    /// argument in the error.
    pub fn extract(x: &Bound<'_, PyAny>, name: &str) -> PyResult<Matrix> {
        let (rows, dim, values) = if let Ok(a) = x.extract::<PyReadonlyArray2<'_, f32>>() {
            let (rows, dim, v) = read(&a);
            (rows, dim, Values::F32(v))
        } else if let Ok(a) = x.extract::<PyReadonlyArray2<'_, f64>>() {
            let (rows, dim, v) = read(&a);
            (rows, dim, Values::F64(v))
        } else {
            return Err(PyTypeError::new_err(format!(
                "{name}: expected a 2-D NumPy array of float32 or float64, got {}",
                x.get_type().name()?
            )));
        };
        Ok(Matrix { rows, dim, values })
    }
}

/// A network precision that arrays convert to.
pub trait Precision: Real + Element + Copy + Send + Sync {
    /// `values` in this precision (float64 to float32 rounds to nearest).
    fn take(values: Values) -> Vec<Self>;
}

impl Precision for f32 {
    fn take(values: Values) -> Vec<f32> {
        match values {
            Values::F32(v) => v,
            Values::F64(v) => v.iter().map(|&x| x as f32).collect(),
        }
    }
}

impl Precision for f64 {
    fn take(values: Values) -> Vec<f64> {
        match values {
            Values::F32(v) => v.iter().map(|&x| f64::from(x)).collect(),
            Values::F64(v) => v,
        }
    }
}

/// `values` as a NumPy array of `shape` (whose product is their number).
pub fn array<'py, T: Element, const N: usize>(
    py: Python<'py>,
    values: Vec<T>,
    shape: [usize; N],
) -> PyResult<Bound<'py, PyAny>>
where
    [usize; N]: numpy::ndarray::IntoDimension,
{
    Ok(PyArray1::from_vec(py, values).reshape(shape)?.into_any())
}
