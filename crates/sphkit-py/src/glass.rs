//! Glass initial conditions: the relaxation of a start distribution in a periodic box.

use crate::errors::run;
use crate::tree::points_shape;
use numpy::{IntoPyArray, PyArray1, PyArray2, PyArrayMethods, PyReadonlyArray1, PyReadonlyArray2};
use pyo3::prelude::*;
use sphkit_core::glass::{relax_with, settle_with, GlassOptions, Settling};
use sphkit_core::hydro::Formulation;
use sphkit_core::space::as_points;
use sphkit_core::{with_dim, KernelKind};

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(relax_glass, m)?)?;
    m.add_function(wrap_pyfunction!(settle_glass, m)?)?;
    Ok(())
}

/// The box lengths as an array of the dimension.
fn box_of<const D: usize>(boxsize: &[f64]) -> sphkit_core::Result<[f64; D]> {
    <[f64; D]>::try_from(boxsize).map_err(|_| {
        sphkit_core::SphError::invalid(
            "boxsize",
            format!("needs {D} lengths, got {}", boxsize.len()),
        )
    })
}

/// `(positions, rms history)`.
type Relaxed<'py> = (Bound<'py, PyArray2<f64>>, Bound<'py, PyArray1<f64>>);

/// Relaxed positions (any order) and the rms relative density deviation per iteration; with
/// `target` and `grad`, towards that density (its values and gradients at `pos`).
#[pyfunction]
#[pyo3(signature = (pos, boxsize, kernel, eta, max_iter, step, tol, damping, p_start, p_end, target=None, grad=None))]
#[allow(clippy::too_many_arguments)]
fn relax_glass<'py>(
    py: Python<'py>,
    pos: PyReadonlyArray2<'py, f64>,
    boxsize: Vec<f64>,
    kernel: &str,
    eta: f64,
    max_iter: usize,
    step: f64,
    tol: f64,
    damping: f64,
    p_start: f64,
    p_end: f64,
    target: Option<PyReadonlyArray1<'py, f64>>,
    grad: Option<PyReadonlyArray2<'py, f64>>,
) -> PyResult<Relaxed<'py>> {
    let kind = KernelKind::from_name(kernel).map_err(crate::errors::to_py)?;
    let (n, dim) = points_shape(&pos, "pos")?;
    let flat = pos.as_slice()?;
    let target = target.as_ref().map(|t| t.as_slice()).transpose()?;
    let grad = grad.as_ref().map(|g| g.as_slice()).transpose()?;
    let opts = GlassOptions { eta, max_iter, step, tol, damping, p_start, p_end };
    let (out, history) = run(py, || {
        with_dim!(dim, D => {
            let target = match (target, grad) {
                (Some(t), Some(g)) => Some((t, as_points::<D>(g)?)),
                (None, None) => None,
                _ => return Err(sphkit_core::SphError::invalid("grad", "goes with target")),
            };
            let g = relax_with::<D>(kind, as_points(flat)?, box_of::<D>(&boxsize)?, target, &opts)?;
            Ok((g.pos.iter().flatten().copied().collect::<Vec<f64>>(), g.history))
        })
    })?;
    let arr = out.into_pyarray(py).reshape([n, dim])?;
    Ok((arr, history.into_pyarray(py)))
}

/// Settled positions (in the order of `pos`) and the rms force residual `|a| h / c^2` per iteration.
#[pyfunction]
#[pyo3(signature = (pos, boxsize, kernel, eta, iterations, step, damping, c2=None, formulation="density_energy"))]
#[allow(clippy::too_many_arguments)]
fn settle_glass<'py>(
    py: Python<'py>,
    pos: PyReadonlyArray2<'py, f64>,
    boxsize: Vec<f64>,
    kernel: &str,
    eta: f64,
    iterations: usize,
    step: f64,
    damping: f64,
    c2: Option<PyReadonlyArray1<'py, f64>>,
    formulation: &str,
) -> PyResult<Relaxed<'py>> {
    let formulation = Formulation::from_name(formulation).map_err(crate::errors::to_py)?;
    let kind = KernelKind::from_name(kernel).map_err(crate::errors::to_py)?;
    let (n, dim) = points_shape(&pos, "pos")?;
    let flat = pos.as_slice()?;
    let c2 = c2.as_ref().map(|c| c.as_slice()).transpose()?;
    let settling = Settling { eta, iterations, step, damping, formulation };
    let (out, history) = run(py, || {
        with_dim!(dim, D => {
            let b = box_of::<D>(&boxsize)?;
            let g = settle_with::<D>(kind, as_points(flat)?, b, c2, &settling)?;
            Ok((g.pos.iter().flatten().copied().collect::<Vec<f64>>(), g.history))
        })
    })?;
    let arr = out.into_pyarray(py).reshape([n, dim])?;
    Ok((arr, history.into_pyarray(py)))
}
