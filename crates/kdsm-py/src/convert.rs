//! numpy ⇄ Rust conversions for every binding file, so that all arguments are checked the same
//! way and a bad one raises the same kind of ValueError, naming the argument and the shape it
//! should have: "points: expected an (N,3) float32 array, got (10,2)".
//!
//! The bindings take arrays in two ways, and both are kept because they differ in what Python
//! sees for a wrong dtype:
//! - typed parameters (`PyReadonlyArray1/2/Dyn<T>`): pyo3 itself rejects a wrong dtype with a
//!   TypeError. `rows`, `flat` and `contiguous` view them without copying and refuse strided
//!   input; `rows_or_copy` and `flat_or_copy` copy strided input instead.
//! - `&Bound<PyAny>` parameters: `rows_of` and `flat_of` check the dtype themselves, so that a
//!   wrong one is a ValueError saying what was passed ("got a float64 array of shape (10,3)").
//!   They view contiguous input and copy only strided input.
//!
//! Output goes the other way without copying: `to_numpy_rows` hands a `Vec` to numpy, and
//! `OutArray` lets Rust write straight into a numpy array, new or passed in (`out=`). The
//! latter is for big per-frame outputs: numpy's allocator asks the kernel for huge pages for
//! large arrays, so a fresh 500 MB output is written in about a fifth of the time a `Vec`
//! spends in 4 KiB page faults, and a buffer passed back every frame skips even that.
use std::borrow::Cow;
use std::ops::Deref;

use numpy::ndarray::Dimension;
use numpy::{Element, PyArray1, PyArray2, PyArrayMethods, PyReadonlyArray, PyReadonlyArrayDyn, PyReadwriteArray, PyReadwriteArray1, PyReadwriteArray2, PyUntypedArrayMethods};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use rayon::prelude::*;

/// A shape in numpy's own notation, "(10,3)" or "(4,)", so messages read like `a.shape` does.
pub fn shape_text(shape: &[usize]) -> String {
    match shape {
        [n] => format!("({n},)"),
        _ => format!("({})", shape.iter().map(|s| s.to_string()).collect::<Vec<_>>().join(",")),
    }
}

/// What a rejected object was, for the "got …" part: dtype and shape for an array (the usual
/// mistake is numpy's float64 default), else its Python type ("a list").
fn describe(obj: &Bound<'_, PyAny>) -> String {
    let dtype = obj.getattr("dtype").and_then(|d| d.str()).map(|s| s.to_string());
    let shape = obj.getattr("shape").and_then(|s| s.extract::<Vec<usize>>());
    match (dtype, shape) {
        (Ok(d), Ok(s)) => format!("a {d} array of shape {}", shape_text(&s)),
        _ => obj.get_type().name().map_or_else(|_| "an object".to_string(), |n| format!("a {n}")),
    }
}

/// The array's dtype as numpy names it ("float32"). Read from the array rather than passed in,
/// so a message cannot name a dtype other than T's; only called once a check has failed.
fn dtype_name<T: Element, D: Dimension>(arr: &PyReadonlyArray<'_, T, D>) -> String {
    arr.dtype().to_string()
}

/// Checks that `shape` is (N, K). `dtype` is a closure so the common, passing case makes no
/// Python call to name the dtype.
fn check_rows_shape(shape: &[usize], k: usize, name: &str, dtype: &dyn Fn() -> String) -> PyResult<()> {
    if shape.len() != 2 || shape[1] != k {
        return Err(PyValueError::new_err(format!(
            "{name}: expected an (N,{k}) {} array, got {}",
            dtype(),
            shape_text(shape)
        )));
    }
    Ok(())
}

/// Checks that `shape` is (N,) and, when `len` is given, that N is `len`.
fn check_flat_shape(shape: &[usize], len: Option<usize>, name: &str, dtype: &dyn Fn() -> String) -> PyResult<()> {
    if shape.len() != 1 {
        return Err(PyValueError::new_err(format!(
            "{name}: expected an (N,) {} array, got {}",
            dtype(),
            shape_text(shape)
        )));
    }
    if let Some(n) = len {
        if shape[0] != n {
            return Err(PyValueError::new_err(format!(
                "{name}: expected an (N,) {} array with N = {n}, got {}",
                dtype(),
                shape_text(shape)
            )));
        }
    }
    Ok(())
}

/// The data of a C-contiguous array of any shape as one slice, without copying; for arrays
/// whose shape the caller checks itself ((V,J) weights, (J,4,4) matrices, (nz,ny,nx) grids).
pub fn contiguous<'a, T: Element>(arr: &'a PyReadonlyArray<'_, T, impl Dimension>, name: &str) -> PyResult<&'a [T]> {
    // Strided views (a[:, ::2], a.T) are the only way a right-shaped array fails here; say
    // how to fix it rather than just that it failed.
    arr.as_slice().map_err(|_| {
        PyValueError::new_err(format!("{name}: expected a C-contiguous array; pass np.ascontiguousarray({name})"))
    })
}

/// Views an (N, K) C-contiguous array as N rows of K elements, without copying.
/// `dtype` names T in the message ("float32"). Accepts `PyReadonlyArray2` and
/// `PyReadonlyArrayDyn` alike (the latter's dimension count is checked here).
pub fn rows<'a, T: Element + Copy, const K: usize>(
    arr: &'a PyReadonlyArray<'_, T, impl Dimension>,
    name: &str,
    dtype: &str,
) -> PyResult<&'a [[T; K]]> {
    check_rows_shape(arr.shape(), K, name, &|| dtype.to_string())?;
    // The shape check makes the length a multiple of K, so no remainder is dropped.
    Ok(contiguous(arr, name)?.as_chunks::<K>().0)
}

/// Views a 1-D contiguous array as a slice, checking its length when `len` is given.
/// Accepts `PyReadonlyArray1` and `PyReadonlyArrayDyn` alike.
pub fn flat<'a, T: Element>(arr: &'a PyReadonlyArray<'_, T, impl Dimension>, name: &str, len: Option<usize>) -> PyResult<&'a [T]> {
    check_flat_shape(arr.shape(), len, name, &|| dtype_name(arr))?;
    contiguous(arr, name)
}

/// Copies any (N, K) array into rows in C order: the slow path for strided input, which
/// has no slice to view.
fn copy_rows<T: Element + Copy, const K: usize>(arr: &PyReadonlyArray<'_, T, impl Dimension>) -> Vec<[T; K]> {
    let values: Vec<T> = arr.as_array().iter().copied().collect();
    values.as_chunks::<K>().0.to_vec()
}

/// An (N, K) array as N rows: a view when it is C-contiguous, else a copy, for callers that
/// accept strided input rather than refuse it.
pub fn rows_or_copy<'a, T: Element + Copy, const K: usize>(
    arr: &'a PyReadonlyArray<'_, T, impl Dimension>,
    name: &str,
) -> PyResult<Cow<'a, [[T; K]]>> {
    check_rows_shape(arr.shape(), K, name, &|| dtype_name(arr))?;
    Ok(match arr.as_slice() {
        Ok(s) => Cow::Borrowed(s.as_chunks::<K>().0),
        Err(_) => Cow::Owned(copy_rows(arr)),
    })
}

/// A 1-D array as a slice, checking its length when `len` is given: a view when it is
/// contiguous, else a copy.
pub fn flat_or_copy<'a, T: Element + Copy>(
    arr: &'a PyReadonlyArray<'_, T, impl Dimension>,
    name: &str,
    len: Option<usize>,
) -> PyResult<Cow<'a, [T]>> {
    check_flat_shape(arr.shape(), len, name, &|| dtype_name(arr))?;
    Ok(match arr.as_slice() {
        Ok(s) => Cow::Borrowed(s),
        Err(_) => Cow::Owned(arr.as_array().iter().copied().collect()),
    })
}

/// A numpy argument taken from any Python object by `rows_of` or `flat_of`, held for the
/// call; it derefs to its checked data as `[R]` (`[T; K]` rows, or `T` values).
///
/// It keeps the read-only borrow of the array, so the view stays valid and no Rust code can
/// write to the array meanwhile. It is not `Send`: take `&*arg` before `py.detach`.
pub struct ArrayArg<'py, T: Element, R> {
    array: PyReadonlyArrayDyn<'py, T>,
    /// The data in C order when the array is strided; `None` means view `array` directly.
    copy: Option<Vec<R>>,
    /// How the flat data reads as `[R]`; a fn pointer so rows and values share this type.
    view: fn(&[T]) -> &[R],
}

/// (N, K) rows from any Python object; see `rows_of`.
pub type RowsArg<'py, T, const K: usize> = ArrayArg<'py, T, [T; K]>;
/// (N,) values from any Python object; see `flat_of`.
pub type FlatArg<'py, T> = ArrayArg<'py, T, T>;

impl<T: Element, R> Deref for ArrayArg<'_, T, R> {
    type Target = [R];

    /// The data: the copy when one was made, else a view of the array.
    fn deref(&self) -> &[R] {
        match &self.copy {
            Some(copy) => copy,
            // `copy` is `None` only when `as_slice` succeeded at construction, and the held
            // read-only borrow keeps the array's layout as it was.
            None => (self.view)(self.array.as_slice().expect("checked contiguous when taken")),
        }
    }
}

/// `as_chunks` as a fn pointer for `ArrayArg::view`.
fn as_rows<T, const K: usize>(s: &[T]) -> &[[T; K]] {
    s.as_chunks::<K>().0
}

/// The identity as a fn pointer for `ArrayArg::view`.
fn as_values<T>(s: &[T]) -> &[T] {
    s
}

/// Takes `obj` as an array of exactly dtype T (no casting, as everywhere else), with a
/// ValueError that says what `obj` was; `shape` ("(N,3)") completes the message.
fn extract<'py, T: Element>(obj: &Bound<'py, PyAny>, name: &str, shape: &str) -> PyResult<PyReadonlyArrayDyn<'py, T>> {
    obj.extract().map_err(|_| {
        PyValueError::new_err(format!(
            "{name}: expected an {shape} {} array, got {}",
            T::get_dtype(obj.py()),
            describe(obj)
        ))
    })
}

/// An (N, K) array of dtype T from any Python object, as rows: a view when C-contiguous, else
/// a copy. A wrong dtype or shape is a ValueError naming `name`, T's dtype and what was passed.
pub fn rows_of<'py, T: Element + Copy, const K: usize>(obj: &Bound<'py, PyAny>, name: &str) -> PyResult<RowsArg<'py, T, K>> {
    let array = extract::<T>(obj, name, &format!("(N,{K})"))?;
    let copy = match rows_or_copy::<T, K>(&array, name)? {
        Cow::Borrowed(_) => None,
        Cow::Owned(v) => Some(v),
    };
    Ok(ArrayArg { array, copy, view: as_rows::<T, K> })
}

/// An (N,) array of dtype T from any Python object, with N checked when `len` is given: a view
/// when contiguous, else a copy. Errors as for `rows_of`.
pub fn flat_of<'py, T: Element + Copy>(obj: &Bound<'py, PyAny>, name: &str, len: Option<usize>) -> PyResult<FlatArg<'py, T>> {
    let array = extract::<T>(obj, name, "(N,)")?;
    let copy = match flat_or_copy(&array, name, len)? {
        Cow::Borrowed(_) => None,
        Cow::Owned(v) => Some(v),
    };
    Ok(ArrayArg { array, copy, view: as_values::<T> })
}

/// Checks that `got`, the length of argument `name`, is `want`; `what` says what is counted
/// ("values", "rows, one per strand"). For arguments whose length is set by another one.
pub fn check_count(name: &str, got: usize, want: usize, what: &str) -> PyResult<()> {
    if got != want {
        return Err(PyValueError::new_err(format!("{name}: expected {want} {what}, got {got}")));
    }
    Ok(())
}

/// The first entry of `items` not below `bound`, as (position, value). Shared by both index
/// checks so that they agree on what is in range.
fn first_out_of_range(items: &[u32], bound: usize) -> Option<(usize, u32)> {
    // A maximum vectorizes where a search does not (these run on every frame's style
    // embeddings: tens of millions of indices, so in parallel chunks when that many); search
    // only when something is out of range.
    const CHUNK: usize = 1 << 16;
    let max = if items.len() > 4 * CHUNK {
        items.par_chunks(CHUNK).map(|c| c.iter().copied().max().unwrap_or(0)).max()
    } else {
        items.iter().copied().max()
    };
    if max.is_none_or(|m| (m as usize) < bound) {
        return None;
    }
    items.iter().enumerate().find(|(_, &x)| x as usize >= bound).map(|(at, &x)| (at, x))
}

/// Checks that every vertex index in `items` (triangles, tets) is below `bound`, the vertex
/// count; the message gives the first bad index and its row. Rust would otherwise panic (or
/// worse, in unchecked code) on an index numpy let through.
pub fn check_indices<const K: usize>(items: &[[u32; K]], bound: usize, name: &str) -> PyResult<()> {
    match first_out_of_range(items.as_flattened(), bound) {
        Some((at, bad)) => Err(PyValueError::new_err(format!(
            "{name}: index {bad} in row {} is out of range for {bound} vertices",
            at / K
        ))),
        None => Ok(()),
    }
}

/// Checks that every index in the 1-D `items` is below `bound`, the count of `what` it
/// indexes ("tets", "triangles"), for per-particle and per-strand index arrays.
pub fn check_index_list(items: &[u32], bound: usize, name: &str, what: &str) -> PyResult<()> {
    match first_out_of_range(items, bound) {
        Some((at, bad)) => Err(PyValueError::new_err(format!(
            "{name}: index {bad} at position {at} is out of range for {bound} {what}"
        ))),
        None => Ok(()),
    }
}

/// An output array for Rust to fill: a new numpy array of zeros (allocated by numpy), or one
/// the caller passed in to be overwritten (`out=`, a buffer kept from frame to frame, which
/// saves the kernel zeroing fresh pages every frame). Only `out_rows` and `out_flat` make
/// one, so the array is contiguous and, until `into_array`, written through this value alone.
pub enum OutArray<'py, T: Element, D: Dimension> {
    /// Made here.
    New(Bound<'py, numpy::PyArray<T, D>>),
    /// The caller's, mutably borrowed (numpy's borrow checking refuses it if it aliases an input).
    Given(PyReadwriteArray<'py, T, D>),
}

/// The (n, K) output `name`: `given` when passed (checked: float32/uint32 as typed, shape
/// (n, K), C-contiguous, writeable), else a new array of zeros.
pub fn out_rows<'py, T: Element, const K: usize>(
    py: Python<'py>,
    given: Option<PyReadwriteArray2<'py, T>>,
    n: usize,
    name: &str,
) -> PyResult<OutArray<'py, T, numpy::Ix2>> {
    given.map_or_else(|| Ok(OutArray::New(PyArray2::zeros(py, [n, K], false))), |a| checked_out(a, &[n, K], name))
}

/// The (n,) output `name`, as `out_rows`.
pub fn out_flat<'py, T: Element>(
    py: Python<'py>,
    given: Option<PyReadwriteArray1<'py, T>>,
    n: usize,
    name: &str,
) -> PyResult<OutArray<'py, T, numpy::Ix1>> {
    given.map_or_else(|| Ok(OutArray::New(PyArray1::zeros(py, n, false))), |a| checked_out(a, &[n], name))
}

fn checked_out<'py, T: Element, D: Dimension>(
    a: PyReadwriteArray<'py, T, D>,
    shape: &[usize],
    name: &str,
) -> PyResult<OutArray<'py, T, D>> {
    if a.shape() != shape || !a.is_c_contiguous() {
        return Err(PyValueError::new_err(format!(
            "{name}: expected a C-contiguous {} array to write into, got {}{}",
            shape_text(shape), shape_text(a.shape()), if a.is_c_contiguous() { "" } else { " (not contiguous)" })));
    }
    Ok(OutArray::Given(a))
}

impl<'py, T: Element, D: Dimension> OutArray<'py, T, D> {
    /// All elements, in C order.
    pub fn as_mut_slice(&mut self) -> &mut [T] {
        match self {
            // SAFETY: made by `out_rows`/`out_flat` (contiguous) and only this value refers to
            // it; `&mut self` makes the slice the one access.
            OutArray::New(a) => unsafe { a.as_slice_mut() }.expect("a new numpy array is contiguous"),
            OutArray::Given(a) => a.as_slice_mut().expect("checked contiguous"),
        }
    }

    /// The array, for Python (the caller's own object when it was given).
    pub fn into_array(self) -> Bound<'py, numpy::PyArray<T, D>> {
        match self {
            OutArray::New(a) => a,
            given => given.array().clone(),
        }
    }

    /// The numpy array written into.
    fn array(&self) -> &Bound<'py, numpy::PyArray<T, D>> {
        match self {
            OutArray::New(a) => a,
            OutArray::Given(a) => a,
        }
    }
}

impl<'py, T: Element> OutArray<'py, T, numpy::Ix2> {
    /// The rows of an (N, K) array.
    pub fn rows<const K: usize>(&mut self) -> &mut [[T; K]] {
        let width = self.array().shape()[1];
        assert_eq!(width, K, "row width");
        self.as_mut_slice().as_chunks_mut::<K>().0
    }
}

/// Moves rows into a new (N, K) numpy array without copying: numpy takes over the `Vec`'s
/// allocation, flattened to N·K elements.
pub fn to_numpy_rows<'py, T: Element + Copy, const K: usize>(py: Python<'py>, v: Vec<[T; K]>) -> PyResult<Bound<'py, PyArray2<T>>> {
    let n = v.len();
    PyArray1::from_vec(py, v.into_flattened()).reshape([n, K])
}
