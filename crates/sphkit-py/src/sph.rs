//! SPH estimates: density, smoothing lengths, interpolation and gradients.

use crate::errors::run;
use crate::tree::{boxsize_array, points_shape};
use numpy::{IntoPyArray, PyArray1, PyReadonlyArray1, PyReadonlyArray2, PyUntypedArrayMethods};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use sphkit_core::density::GradientForm;
use sphkit_core::parallel::with_workers;
use sphkit_core::particles::Mass;
use sphkit_core::smoothing::HRhoOptions;
use sphkit_core::space::as_points;
use sphkit_core::sph::{self, Estimate, Smoothing};
use sphkit_core::{with_dim, KernelKind};

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(density, m)?)?;
    m.add_function(wrap_pyfunction!(smoothing_length_knn, m)?)?;
    m.add_function(wrap_pyfunction!(smoothing_length_iterate, m)?)?;
    m.add_function(wrap_pyfunction!(estimate, m)?)?;
    m.add_function(wrap_pyfunction!(drop_cached_tree, m)?)?;
    Ok(())
}

/// Drop the tree kept from the last call (`sphkit_core::tree::reuse`).
#[pyfunction]
fn drop_cached_tree() {
    sphkit_core::tree::reuse::forget();
}

/// One mass for all (array of length 1) or one per particle.
fn mass_of<'a>(m: &'a [f64]) -> Mass<'a> {
    if m.len() == 1 {
        Mass::Equal(m[0])
    } else {
        Mass::Each(m)
    }
}

fn smoothing_of<'a>(h: &'a Option<&'a [f64]>, k: usize) -> Smoothing<'a> {
    match h {
        Some(h) => Smoothing::Given(h),
        None => Smoothing::Nearest(k),
    }
}

fn workers_opt(workers: i64) -> Option<usize> {
    (workers > 0).then_some(workers as usize)
}

/// `(rho, h)` arrays.
type RhoH<'py> = (Bound<'py, PyArray1<f64>>, Bound<'py, PyArray1<f64>>);

/// `(rho, h)`.
#[pyfunction]
#[pyo3(signature = (pos, mass, h, kernel, k, boxsize, workers))]
#[allow(clippy::too_many_arguments)]
fn density<'py>(
    py: Python<'py>,
    pos: PyReadonlyArray2<'py, f64>,
    mass: PyReadonlyArray1<'py, f64>,
    h: Option<PyReadonlyArray1<'py, f64>>,
    kernel: &str,
    k: usize,
    boxsize: Option<Vec<f64>>,
    workers: i64,
) -> PyResult<RhoH<'py>> {
    let kernel = KernelKind::from_name(kernel).map_err(crate::errors::to_py)?;
    let (_, dim) = points_shape(&pos, "pos")?;
    let (flat, m) = (pos.as_slice()?, mass.as_slice()?);
    let h = h.as_ref().map(|h| h.as_slice()).transpose()?;
    let out = run(py, || {
        with_workers(workers_opt(workers), || {
            with_dim!(dim, D => sph::density::<D>(
                as_points(flat)?, mass_of(m), smoothing_of(&h, k), kernel, boxsize_array(&boxsize)?))
        })?
    })?;
    Ok((out.rho.into_pyarray(py), out.h.into_pyarray(py)))
}

/// h from the k-th nearest neighbour.
#[pyfunction]
#[pyo3(signature = (pos, k, boxsize, workers))]
fn smoothing_length_knn<'py>(
    py: Python<'py>,
    pos: PyReadonlyArray2<'py, f64>,
    k: usize,
    boxsize: Option<Vec<f64>>,
    workers: i64,
) -> PyResult<Bound<'py, PyArray1<f64>>> {
    let (_, dim) = points_shape(&pos, "pos")?;
    let flat = pos.as_slice()?;
    let h = run(py, || {
        with_workers(
            workers_opt(workers),
            || with_dim!(dim, D => sph::smoothing_length_knn::<D>(as_points(flat)?, k, boxsize_array(&boxsize)?)),
        )?
    })?;
    Ok(h.into_pyarray(py))
}

/// Outputs of the h-rho iteration: `(h, rho, omega, neighbours, failed)`.
type HRhoArrays<'py> = (
    Bound<'py, PyArray1<f64>>,
    Bound<'py, PyArray1<f64>>,
    Bound<'py, PyArray1<f64>>,
    Bound<'py, PyArray1<u32>>,
    Bound<'py, PyArray1<usize>>,
);

/// The h-rho iteration.
#[pyfunction]
#[pyo3(signature = (pos, mass, kernel, eta, tol, max_iter, h0, boxsize, workers))]
#[allow(clippy::too_many_arguments)]
fn smoothing_length_iterate<'py>(
    py: Python<'py>,
    pos: PyReadonlyArray2<'py, f64>,
    mass: PyReadonlyArray1<'py, f64>,
    kernel: &str,
    eta: f64,
    tol: f64,
    max_iter: usize,
    h0: Option<PyReadonlyArray1<'py, f64>>,
    boxsize: Option<Vec<f64>>,
    workers: i64,
) -> PyResult<HRhoArrays<'py>> {
    let kernel = KernelKind::from_name(kernel).map_err(crate::errors::to_py)?;
    let (_, dim) = points_shape(&pos, "pos")?;
    let (flat, m) = (pos.as_slice()?, mass.as_slice()?);
    let h0 = h0.as_ref().map(|h| h.as_slice()).transpose()?;
    let opts = HRhoOptions { eta, tol, max_iter };
    let r = run(py, || {
        with_workers(workers_opt(workers), || {
            with_dim!(dim, D => sph::smoothing_length_iterate::<D>(
                as_points(flat)?, mass_of(m), kernel, opts, h0, boxsize_array(&boxsize)?))
        })?
    })?;
    Ok((
        r.h.into_pyarray(py),
        r.rho.into_pyarray(py),
        r.omega.into_pyarray(py),
        r.neighbours.into_pyarray(py),
        r.failed.into_pyarray(py),
    ))
}

/// Interpolation (`what = "interpolate"`) or gradient (`"standard"`, `"difference"`,
/// `"corrected"`) of a field of shape (n, c); returns n * c or n * c * dim values, row-major.
#[pyfunction]
#[pyo3(signature = (pos, mass, field, h, k, rho, kernel, what, boxsize, workers))]
#[allow(clippy::too_many_arguments)]
fn estimate<'py>(
    py: Python<'py>,
    pos: PyReadonlyArray2<'py, f64>,
    mass: PyReadonlyArray1<'py, f64>,
    field: PyReadonlyArray2<'py, f64>,
    h: Option<PyReadonlyArray1<'py, f64>>,
    k: usize,
    rho: Option<PyReadonlyArray1<'py, f64>>,
    kernel: &str,
    what: &str,
    boxsize: Option<Vec<f64>>,
    workers: i64,
) -> PyResult<Bound<'py, PyArray1<f64>>> {
    let kernel = KernelKind::from_name(kernel).map_err(crate::errors::to_py)?;
    let what = match what {
        "interpolate" => Estimate::Interpolate,
        "standard" => Estimate::Gradient(GradientForm::Standard),
        "difference" => Estimate::Gradient(GradientForm::Difference),
        "corrected" => Estimate::Gradient(GradientForm::Corrected),
        other => {
            return Err(PyValueError::new_err(format!(
                "form: must be 'standard', 'difference' or 'corrected', got {other:?}"
            )))
        }
    };
    let (_, dim) = points_shape(&pos, "pos")?;
    let c = field.shape()[1];
    let (flat, m, f) = (pos.as_slice()?, mass.as_slice()?, field.as_slice()?);
    let h = h.as_ref().map(|h| h.as_slice()).transpose()?;
    let rho = rho.as_ref().map(|r| r.as_slice()).transpose()?;
    let out = run(py, || {
        with_workers(workers_opt(workers), || {
            with_dim!(dim, D => sph::estimate::<D>(
                as_points(flat)?, mass_of(m), f, c, smoothing_of(&h, k), rho, kernel, what,
                boxsize_array(&boxsize)?))
        })?
    })?;
    Ok(out.into_pyarray(py))
}
