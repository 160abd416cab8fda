//! Images: projections, slices and the SPH interpolant at points (`sphkit.render`).

use crate::errors::run;
use crate::tree::{boxsize_array, points_shape};
use numpy::{IntoPyArray, PyArray1, PyReadonlyArray1, PyReadonlyArray2, PyUntypedArrayMethods};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use sphkit_core::parallel::with_workers;
use sphkit_core::render::{self, points, Grid};
use sphkit_core::space::as_points;
use sphkit_core::{with_dim, KernelKind};

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(render_projection, m)?)?;
    m.add_function(wrap_pyfunction!(render_slice, m)?)?;
    m.add_function(wrap_pyfunction!(interpolate_at, m)?)?;
    Ok(())
}

fn workers_opt(workers: i64) -> Option<usize> {
    (workers > 0).then_some(workers as usize)
}

fn kernel_of(name: &str) -> PyResult<KernelKind> {
    KernelKind::from_name(name).map_err(crate::errors::to_py)
}

/// Column density (weights per area) on an `ny x nx` grid, flattened row-major.
#[pyfunction]
#[pyo3(signature = (pos, h, w, axis, region, nx, ny, kernel, boxsize, workers))]
#[allow(clippy::too_many_arguments)]
fn render_projection<'py>(
    py: Python<'py>,
    pos: PyReadonlyArray2<'py, f64>,
    h: PyReadonlyArray1<'py, f64>,
    w: PyReadonlyArray1<'py, f64>,
    axis: usize,
    region: [f64; 4],
    nx: usize,
    ny: usize,
    kernel: &str,
    boxsize: Option<Vec<f64>>,
    workers: i64,
) -> PyResult<Bound<'py, PyArray1<f64>>> {
    let kernel = kernel_of(kernel)?;
    let (_, dim) = points_shape(&pos, "pos")?;
    let (flat, h, w) = (pos.as_slice()?, h.as_slice()?, w.as_slice()?);
    let out = run(py, || {
        let grid = Grid::new(region, nx, ny)?;
        with_workers(workers_opt(workers), || {
            with_dim!(dim, D => render::projection::<D>(
                kernel, as_points(flat)?, h, w, axis, &grid, boxsize_array(&boxsize)?))
        })?
    })?;
    Ok(out.into_pyarray(py))
}

/// The SPH sum of weights on the plane `x[axis] = z`, flattened row-major.
#[pyfunction]
#[pyo3(signature = (pos, h, w, axis, z, region, nx, ny, kernel, boxsize, workers))]
#[allow(clippy::too_many_arguments)]
fn render_slice<'py>(
    py: Python<'py>,
    pos: PyReadonlyArray2<'py, f64>,
    h: PyReadonlyArray1<'py, f64>,
    w: PyReadonlyArray1<'py, f64>,
    axis: usize,
    z: f64,
    region: [f64; 4],
    nx: usize,
    ny: usize,
    kernel: &str,
    boxsize: Option<Vec<f64>>,
    workers: i64,
) -> PyResult<Bound<'py, PyArray1<f64>>> {
    let kernel = kernel_of(kernel)?;
    let (_, dim) = points_shape(&pos, "pos")?;
    if dim != 3 {
        return Err(PyValueError::new_err(format!(
            "pos: slices need 3D data, got {dim}D (image 2D data with projection)"
        )));
    }
    let (flat, h, w) = (pos.as_slice()?, h.as_slice()?, w.as_slice()?);
    let out = run(py, || {
        let grid = Grid::new(region, nx, ny)?;
        with_workers(workers_opt(workers), || {
            render::slice(
                kernel,
                as_points(flat)?,
                h,
                w,
                (axis, z),
                &grid,
                boxsize_array(&boxsize)?,
            )
        })?
    })?;
    Ok(out.into_pyarray(py))
}

/// `sum_j w_j W(|x - x_j|, h_j)` at each query point, `c` columns of weights, flattened.
#[pyfunction]
#[pyo3(signature = (pos, h, weights, queries, kernel, boxsize, workers))]
#[allow(clippy::too_many_arguments)]
fn interpolate_at<'py>(
    py: Python<'py>,
    pos: PyReadonlyArray2<'py, f64>,
    h: PyReadonlyArray1<'py, f64>,
    weights: PyReadonlyArray2<'py, f64>,
    queries: PyReadonlyArray2<'py, f64>,
    kernel: &str,
    boxsize: Option<Vec<f64>>,
    workers: i64,
) -> PyResult<Bound<'py, PyArray1<f64>>> {
    let kernel = kernel_of(kernel)?;
    let (_, dim) = points_shape(&pos, "pos")?;
    let (_, qdim) = points_shape(&queries, "at")?;
    if qdim != dim {
        return Err(PyValueError::new_err(format!(
            "at: points have dimension {qdim}, the particles {dim}"
        )));
    }
    let c = weights.shape()[1];
    let (flat, h, wts, q) =
        (pos.as_slice()?, h.as_slice()?, weights.as_slice()?, queries.as_slice()?);
    let out = run(py, || {
        with_workers(workers_opt(workers), || {
            with_dim!(dim, D => points::interpolate_at::<D>(
                kernel, as_points(flat)?, h, wts, c, as_points(q)?, boxsize_array(&boxsize)?))
        })?
    })?;
    Ok(out.into_pyarray(py))
}
