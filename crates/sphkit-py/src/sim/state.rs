//! The whole simulation state to and from a dict of numpy arrays, for restart files.

use numpy::{IntoPyArray, PyArray2, PyArrayMethods, PyReadonlyArray2, PyUntypedArrayMethods};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::PyDict;
use sphkit_core::integrate::blocks::Blocks;
use sphkit_core::integrate::{Diagnostics, State, Timing};
use sphkit_core::space::as_points;

/// `state` as a dict: per-particle arrays in the core's order, counters, the diagnostics log.
pub fn to_dict<'py, const D: usize>(py: Python<'py>, st: State<D>) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    let n = st.pos.len();
    d.set_item("id", st.id.into_pyarray(py))?;
    for (name, v) in [("pos", st.pos), ("vel", st.vel), ("acc", st.acc)] {
        d.set_item(name, rows(py, v.into_iter().flatten().collect(), n, D)?)?;
    }
    for (name, v) in State::<D>::SCALAR_FIELDS.iter().zip(st.scalars) {
        d.set_item(*name, v.into_pyarray(py))?;
    }
    d.set_item("neighbours", st.neighbours.into_pyarray(py))?;
    d.set_item("time", st.time)?;
    d.set_item("dt", st.dt)?;
    d.set_item("steps", st.steps)?;
    d.set_item("updates", st.updates)?;
    let log = &st.log;
    let col = |f: fn(&Diagnostics) -> f64| log.iter().map(f).collect::<Vec<f64>>();
    d.set_item("log_time", col(|l| l.time).into_pyarray(py))?;
    d.set_item("log_mass", col(|l| l.mass).into_pyarray(py))?;
    d.set_item("log_kinetic", col(|l| l.kinetic).into_pyarray(py))?;
    d.set_item("log_internal", col(|l| l.internal).into_pyarray(py))?;
    let mom = log.iter().flat_map(|l| l.momentum).collect();
    d.set_item("log_momentum", rows(py, mom, log.len(), 3)?)?;
    let t = st.timing;
    d.set_item("timing", vec![t.tree, t.density, t.force, t.integrate].into_pyarray(py))?;
    let b = st.blocks;
    let m = b.vel_pred.len();
    d.set_item("blocks_ti_begin", b.ti_begin.into_pyarray(py))?;
    d.set_item("blocks_ti_end", b.ti_end.into_pyarray(py))?;
    d.set_item("blocks_bin", b.bin.into_pyarray(py))?;
    d.set_item("blocks_vel_pred", rows(py, b.vel_pred.into_iter().flatten().collect(), m, D)?)?;
    d.set_item("blocks_u_pred", b.u_pred.into_pyarray(py))?;
    d.set_item(
        "blocks_segment",
        vec![b.t0, b.t1, b.u_floor, b.tree_volume, b.u_hot].into_pyarray(py),
    )?;
    d.set_item("blocks_ti_now", b.ti_now)?;
    d.set_item("blocks_running", b.running)?;
    Ok(d)
}

/// The inverse of [`to_dict`]; a missing or malformed entry names itself.
pub fn from_dict<const D: usize>(d: &Bound<'_, PyDict>) -> PyResult<State<D>> {
    let n = vector::<f64>(d, "mass")?.len();
    let scalars = State::<D>::SCALAR_FIELDS
        .iter()
        .map(|name| match d.get_item(name)? {
            None if State::<D>::LATER_FIELDS.contains(name) => Ok(vec![0.0; n]),
            _ => vector::<f64>(d, name),
        })
        .collect::<PyResult<Vec<_>>>()?;
    let log_time = vector::<f64>(d, "log_time")?;
    let (mass, kin, int) =
        (vector::<f64>(d, "log_mass")?, vector(d, "log_kinetic")?, vector(d, "log_internal")?);
    let mom = points::<3>(d, "log_momentum")?;
    let m = log_time.len();
    if [mass.len(), kin.len(), int.len(), mom.len()].iter().any(|&l| l != m) {
        return Err(PyValueError::new_err("state: the diagnostics log columns differ in length"));
    }
    let log = (0..m)
        .map(|k| Diagnostics {
            time: log_time[k],
            mass: mass[k],
            momentum: mom[k],
            kinetic: kin[k],
            internal: int[k],
        })
        .collect();
    let t = fixed::<4>(d, "timing")?;
    Ok(State {
        id: vector(d, "id")?,
        pos: points(d, "pos")?,
        vel: points(d, "vel")?,
        acc: points(d, "acc")?,
        scalars,
        neighbours: vector(d, "neighbours")?,
        time: item(d, "time")?,
        dt: item(d, "dt")?,
        steps: item(d, "steps")?,
        updates: item(d, "updates")?,
        log,
        timing: Timing { tree: t[0], density: t[1], force: t[2], integrate: t[3] },
        blocks: blocks(d)?,
    })
}

fn blocks<const D: usize>(d: &Bound<'_, PyDict>) -> PyResult<Blocks<D>> {
    let seg = vector::<f64>(d, "blocks_segment")?;
    // files written before hot_bin_factor have 4 entries: no hot particles until the next segment
    if !(seg.len() == 4 || seg.len() == 5) {
        return Err(PyValueError::new_err("state: blocks_segment needs 5 entries"));
    }
    Ok(Blocks {
        ti_begin: vector(d, "blocks_ti_begin")?,
        ti_end: vector(d, "blocks_ti_end")?,
        bin: vector(d, "blocks_bin")?,
        vel_pred: points(d, "blocks_vel_pred")?,
        u_pred: vector(d, "blocks_u_pred")?,
        t0: seg[0],
        t1: seg[1],
        u_floor: seg[2],
        tree_volume: seg[3],
        u_hot: seg.get(4).copied().unwrap_or(f64::INFINITY),
        ti_now: item(d, "blocks_ti_now")?,
        running: item(d, "blocks_running")?,
    })
}

fn entry<'py>(d: &Bound<'py, PyDict>, name: &str) -> PyResult<Bound<'py, PyAny>> {
    d.get_item(name)?.ok_or_else(|| PyValueError::new_err(format!("state: missing {name:?}")))
}

fn item<'py, T: FromPyObjectOwned<'py>>(d: &Bound<'py, PyDict>, name: &str) -> PyResult<T> {
    entry(d, name)?
        .extract::<T>()
        .map_err(|e| PyValueError::new_err(format!("state: {name:?}: {}", Into::<PyErr>::into(e))))
}

fn vector<T: numpy::Element + Copy + 'static>(
    d: &Bound<'_, PyDict>,
    name: &str,
) -> PyResult<Vec<T>> {
    let e = entry(d, name)?;
    let a = e
        .cast::<numpy::PyArray1<T>>()
        .map_err(|_| PyValueError::new_err(format!("state: {name:?} has the wrong type")))?;
    Ok(a.readonly().as_array().to_vec())
}

fn points<const D: usize>(d: &Bound<'_, PyDict>, name: &str) -> PyResult<Vec<[f64; D]>> {
    let a: PyReadonlyArray2<'_, f64> = item(d, name)?;
    if a.shape()[1] != D {
        return Err(PyValueError::new_err(format!("state: {name:?} needs {D} columns")));
    }
    let flat = a.as_array().iter().copied().collect::<Vec<f64>>();
    Ok(as_points::<D>(&flat).map_err(crate::errors::to_py)?.to_vec())
}

/// A flat row-major vector as an (n, c) array.
pub fn rows(py: Python<'_>, v: Vec<f64>, n: usize, c: usize) -> PyResult<Bound<'_, PyArray2<f64>>> {
    v.into_pyarray(py).reshape([n, c])
}

/// A float vector of exactly `N` entries.
fn fixed<const N: usize>(d: &Bound<'_, PyDict>, key: &str) -> PyResult<[f64; N]> {
    let v = vector::<f64>(d, key)?;
    v.try_into().map_err(|_| PyValueError::new_err(format!("state: {key} needs {N} entries")))
}
