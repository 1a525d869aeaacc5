//! numpy ⇄ Rust slice conversions shared by the bindings, with errors that name the argument.
use numpy::{PyArray1, PyArrayMethods, PyReadonlyArray1, PyReadonlyArray2, PyUntypedArrayMethods};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;

/// Views an (N, K) C-contiguous array as N rows of K elements, without copying.
pub fn rows<'a, T: numpy::Element + Copy, const K: usize>(
    arr: &'a PyReadonlyArray2<'_, T>,
    name: &str,
    dtype: &str,
) -> PyResult<&'a [[T; K]]> {
    let shape = arr.shape();
    if shape[1] != K {
        return Err(PyValueError::new_err(format!("{name}: expected an (N,{K}) {dtype} array, got shape {shape:?}")));
    }
    let flat = arr
        .as_slice()
        .map_err(|_| PyValueError::new_err(format!("{name}: expected a C-contiguous (N,{K}) {dtype} array")))?;
    // SAFETY: [T; K] has the alignment of T and size K·size_of::<T>(); flat.len() = N·K.
    Ok(unsafe { std::slice::from_raw_parts(flat.as_ptr() as *const [T; K], shape[0]) })
}

/// Views a 1-D contiguous array as a slice, checking its length when `len` is given.
pub fn flat<'a, T: numpy::Element>(arr: &'a PyReadonlyArray1<'_, T>, name: &str, len: Option<usize>) -> PyResult<&'a [T]> {
    let s = arr.as_slice().map_err(|_| PyValueError::new_err(format!("{name}: expected a contiguous 1-D array")))?;
    if let Some(n) = len {
        if s.len() != n {
            return Err(PyValueError::new_err(format!("{name}: expected {n} values, got {}", s.len())));
        }
    }
    Ok(s)
}

/// Checks that every index in `items` is below `bound`.
pub fn check_indices<const K: usize>(items: &[[u32; K]], bound: usize, name: &str) -> PyResult<()> {
    if let Some((i, r)) = items.iter().enumerate().find(|(_, r)| r.iter().any(|&x| x as usize >= bound)) {
        return Err(PyValueError::new_err(format!("{name}: row {i} {r:?} indexes past the {bound} vertices")));
    }
    Ok(())
}

/// Moves rows into a new (N, K) numpy array.
pub fn to_numpy_rows<'py, T: numpy::Element + Copy, const K: usize>(py: Python<'py>, v: Vec<[T; K]>) -> PyResult<Bound<'py, numpy::PyArray2<T>>> {
    let n = v.len();
    let mut v = std::mem::ManuallyDrop::new(v);
    // SAFETY: same allocation reinterpreted with K× the length and capacity, identical layout.
    let flat = unsafe { Vec::from_raw_parts(v.as_mut_ptr() as *mut T, n * K, v.capacity() * K) };
    PyArray1::from_vec(py, flat).reshape([n, K])
}
