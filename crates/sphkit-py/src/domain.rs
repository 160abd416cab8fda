//! `_core.domain_*`: the passes of one domain of a decomposed run (see `sphkit.mpi`), on dicts
//! of numpy arrays (positions and vectors flat, `n * dim`).

use crate::errors::run;
use crate::sim::options;
use crate::tree::boxsize_array;
use numpy::{IntoPyArray, PyReadonlyArray1};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::PyDict;
use sphkit_core::domain::{self, BinFields, Domain, ForceFields};
use sphkit_core::hydro::pressure_energy::Smoothed;
use sphkit_core::integrate::blocks::{DriftRates, Predicted};
use sphkit_core::integrate::leapfrog::KickRates;
use sphkit_core::space::as_points;
use sphkit_core::{with_dim, KernelKind};

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(domain_density, m)?)?;
    m.add_function(wrap_pyfunction!(domain_forces, m)?)?;
    m.add_function(wrap_pyfunction!(domain_kick, m)?)?;
    m.add_function(wrap_pyfunction!(domain_drift, m)?)?;
    m.add_function(wrap_pyfunction!(domain_timesteps, m)?)?;
    m.add_function(wrap_pyfunction!(domain_limit, m)?)?;
    m.add_function(wrap_pyfunction!(domain_kick_each, m)?)?;
    m.add_function(wrap_pyfunction!(domain_drift_blocks, m)?)?;
    m.add_function(wrap_pyfunction!(domain_involved, m)?)?;
    m.add_function(wrap_pyfunction!(domain_bounds, m)?)?;
    m.add_function(wrap_pyfunction!(domain_near_box, m)?)?;
    m.add_function(wrap_pyfunction!(domain_eos, m)?)
}

/// The array `name` of `d` (float64, contiguous).
fn array<'py, T: numpy::Element>(
    d: &Bound<'py, PyDict>,
    name: &str,
) -> PyResult<PyReadonlyArray1<'py, T>> {
    let v = d
        .get_item(name)?
        .ok_or_else(|| PyValueError::new_err(format!("domain: missing array {name:?}")))?;
    v.extract().map_err(|e| PyValueError::new_err(format!("domain: {name}: {e}")))
}

fn slice<'a, T: numpy::Element>(a: &'a PyReadonlyArray1<'_, T>, name: &str) -> PyResult<&'a [T]> {
    a.as_slice().map_err(|e| PyValueError::new_err(format!("domain: {name}: {e}")))
}

macro_rules! arrays {
    ($d:expr; $($name:ident : $t:ty),* $(,)?) => {
        $(let $name = array::<$t>($d, stringify!($name))?;)*
        $(let $name = slice(&$name, stringify!($name))?;)*
    };
}

fn flat<const D: usize>(v: Vec<[f64; D]>) -> Vec<f64> {
    v.into_iter().flatten().collect()
}

/// The density pass: `h, rho, omega, div_v, curl_v, neighbours, energy, correction, alpha,
/// searched` of the owned particles (`since`: each one's time since its last evaluation, for
/// the viscosity switch).
#[pyfunction]
#[pyo3(signature = (dim, kernel, opts, boxsize, fields))]
fn domain_density<'py>(
    py: Python<'py>,
    dim: usize,
    kernel: &str,
    opts: Option<&Bound<'py, PyDict>>,
    boxsize: Option<Vec<f64>>,
    fields: &Bound<'py, PyDict>,
) -> PyResult<Bound<'py, PyDict>> {
    let kernel = KernelKind::from_name(kernel).map_err(crate::errors::to_py)?;
    let o = options(opts)?;
    arrays!(fields; pos: f64, mass: f64, id: u32, owned: bool, vel: f64, u: f64, h: f64, alpha: f64, div_v: f64, since: f64);
    let out = run(py, || {
        with_dim!(dim, D => {
            let d = Domain { pos: as_points::<D>(pos)?, mass, id, owned, boxsize: boxsize_array(&boxsize)? };
            domain::density_pass::<D>(kernel, &o, &d, as_points::<D>(vel)?, u, h, alpha, div_v, since)
        })
    })?;
    let r = PyDict::new(py);
    r.set_item(
        "energy",
        out.smoothed.iter().map(|s| s.energy).collect::<Vec<f64>>().into_pyarray(py),
    )?;
    r.set_item(
        "correction",
        out.smoothed.iter().map(|s| s.correction).collect::<Vec<f64>>().into_pyarray(py),
    )?;
    r.set_item("h", out.h.into_pyarray(py))?;
    r.set_item("rho", out.rho.into_pyarray(py))?;
    r.set_item("omega", out.omega.into_pyarray(py))?;
    r.set_item("div_v", out.div_v.into_pyarray(py))?;
    r.set_item("curl_v", out.curl_v.into_pyarray(py))?;
    r.set_item("neighbours", out.neighbours.into_pyarray(py))?;
    r.set_item("alpha", out.alpha.into_pyarray(py))?;
    r.set_item("searched", out.searched.into_pyarray(py))?;
    Ok(r)
}

/// The force pass: `acc` (flat), `dudt`, `dedt`, `v_sig`, `dalpha`, `pressure`, `sound` of the owned
/// particles. With individual time steps (`bin`, `evaluated` and, with total-energy kicks,
/// `last` among the fields; `now` the time), also `deepest`, `need` (every particle's
/// requested bin, halo copies' for their owners), `exchange` and the ledger of energies given
/// to sleeping neighbours: `ledger_j` (domain index), `ledger_i` (the giver's id), `ledger_de`.
#[pyfunction]
#[pyo3(signature = (dim, kernel, opts, boxsize, fields, now=None))]
fn domain_forces<'py>(
    py: Python<'py>,
    dim: usize,
    kernel: &str,
    opts: Option<&Bound<'py, PyDict>>,
    boxsize: Option<Vec<f64>>,
    fields: &Bound<'py, PyDict>,
    now: Option<f64>,
) -> PyResult<Bound<'py, PyDict>> {
    let kernel = KernelKind::from_name(kernel).map_err(crate::errors::to_py)?;
    let o = options(opts)?;
    arrays!(fields; pos: f64, mass: f64, id: u32, owned: bool, vel: f64, u: f64, h: f64, rho: f64,
        omega: f64, energy: f64, correction: f64, alpha: f64, div_v: f64, curl_v: f64);
    let smoothed: Vec<Smoothed> = energy
        .iter()
        .zip(correction)
        .map(|(&e, &c)| Smoothed { energy: e, correction: c })
        .collect();
    let blocks = fields.contains("bin")?;
    let optional = |name: &str| -> PyResult<Option<PyReadonlyArray1<'py, f64>>> {
        if fields.contains(name)? {
            Ok(Some(array::<f64>(fields, name)?))
        } else {
            Ok(None)
        }
    };
    let (bin, evaluated, last) = if blocks {
        let bin = array::<u8>(fields, "bin")?;
        let evaluated = array::<bool>(fields, "evaluated")?;
        (Some(bin), Some(evaluated), optional("last")?)
    } else {
        (None, None, None)
    };
    let hot = if fields.contains("hot")? { Some(array::<bool>(fields, "hot")?) } else { None };
    let bins = match (&bin, &evaluated) {
        (Some(b), Some(e)) => Some(BinFields {
            bins: slice(b, "bin")?,
            evaluated: slice(e, "evaluated")?,
            last: last.as_ref().map(|l| slice(l, "last")).transpose()?,
            now: now.ok_or_else(|| PyValueError::new_err("domain: bins need now"))?,
            hot: hot.as_ref().map(|h| slice(h, "hot")).transpose()?,
        }),
        _ => None,
    };
    let out = run(py, || {
        with_dim!(dim, D => {
            let d = Domain { pos: as_points::<D>(pos)?, mass, id, owned, boxsize: boxsize_array(&boxsize)? };
            let f = ForceFields {
                vel: as_points::<D>(vel)?, u, h, rho, omega, smoothed: &smoothed, alpha, div_v, curl_v,
            };
            let out = domain::force_pass::<D>(kernel, &o, &d, &f, bins.as_ref())?;
            let scalars = [out.dudt, out.dedt, out.v_sig, out.dalpha, out.pressure, out.sound];
            let blocks = (out.deepest, out.need, out.exchange, out.ledger, out.adjacent);
            Ok((flat(out.acc), scalars, blocks))
        })
    })?;
    let (acc, scalars, (deepest, need, exchange, ledger, adjacent)) = out;
    let r = PyDict::new(py);
    r.set_item("acc", acc.into_pyarray(py))?;
    let names = ["dudt", "dedt", "v_sig", "dalpha", "pressure", "sound"];
    for (name, v) in names.into_iter().zip(scalars) {
        r.set_item(name, v.into_pyarray(py))?;
    }
    if blocks {
        r.set_item("deepest", deepest.into_pyarray(py))?;
        r.set_item("need", need.into_pyarray(py))?;
        r.set_item("exchange", exchange.into_pyarray(py))?;
        let j: Vec<u32> = ledger.iter().map(|e| e.0).collect();
        let i: Vec<u32> = ledger.iter().map(|e| e.1).collect();
        let de: Vec<f64> = ledger.iter().map(|e| e.2).collect();
        r.set_item("ledger_j", j.into_pyarray(py))?;
        r.set_item("ledger_i", i.into_pyarray(py))?;
        r.set_item("ledger_de", de.into_pyarray(py))?;
        r.set_item("adjacent", adjacent.into_pyarray(py))?;
    }
    Ok(r)
}

type Kicked<'py> = (
    Bound<'py, numpy::PyArray1<f64>>,
    Bound<'py, numpy::PyArray1<f64>>,
    Bound<'py, numpy::PyArray1<f64>>,
);

/// Half a kick by `dt`: new `(vel, u, alpha)`.
#[pyfunction]
#[pyo3(signature = (dim, opts, fields, dt))]
fn domain_kick<'py>(
    py: Python<'py>,
    dim: usize,
    opts: Option<&Bound<'py, PyDict>>,
    fields: &Bound<'py, PyDict>,
    dt: f64,
) -> PyResult<Kicked<'py>> {
    let o = options(opts)?;
    arrays!(fields; vel: f64, u: f64, alpha: f64, acc: f64, dudt: f64, dedt: f64, dalpha: f64);
    let (mut vel, mut u, mut alpha) = (vel.to_vec(), u.to_vec(), alpha.to_vec());
    run(py, || {
        with_dim!(dim, D => {
            let v = sphkit_core::space::as_points_mut::<D>(&mut vel)?;
            let rates = KickRates { acc: as_points::<D>(acc)?, dudt, dedt, dalpha };
            domain::kick::<D>(&o, v, &mut u, &mut alpha, rates, dt);
            Ok(())
        })
    })?;
    Ok((vel.into_pyarray(py), u.into_pyarray(py), alpha.into_pyarray(py)))
}

/// The drift by `dt`: new positions (flat), wrapped into the periodic box.
#[pyfunction]
#[pyo3(signature = (dim, pos, vel, dt, boxsize))]
fn domain_drift<'py>(
    py: Python<'py>,
    dim: usize,
    pos: PyReadonlyArray1<'py, f64>,
    vel: PyReadonlyArray1<'py, f64>,
    dt: f64,
    boxsize: Option<Vec<f64>>,
) -> PyResult<Bound<'py, numpy::PyArray1<f64>>> {
    let mut p = slice(&pos, "pos")?.to_vec();
    let v = slice(&vel, "vel")?;
    run(py, || {
        with_dim!(dim, D => domain::drift::<D>(
            sphkit_core::space::as_points_mut::<D>(&mut p)?, as_points::<D>(v)?, dt,
            boxsize_array(&boxsize)?))
    })?;
    Ok(p.into_pyarray(py))
}

/// Each particle's own time step.
#[pyfunction]
#[pyo3(signature = (dim, opts, fields, u_floor))]
fn domain_timesteps<'py>(
    py: Python<'py>,
    dim: usize,
    opts: Option<&Bound<'py, PyDict>>,
    fields: &Bound<'py, PyDict>,
    u_floor: f64,
) -> PyResult<Bound<'py, numpy::PyArray1<f64>>> {
    let o = options(opts)?;
    arrays!(fields; h: f64, v_sig: f64, acc: f64, u: f64, dudt: f64);
    let dt = run(
        py,
        || with_dim!(dim, D => Ok(domain::timesteps::<D>(&o, h, v_sig, as_points::<D>(acc)?, u, dudt, u_floor))),
    )?;
    Ok(dt.into_pyarray(py))
}

type Bins<'py> = Bound<'py, numpy::PyArray1<u8>>;

/// The limiter's walk at a segment's start: `(deepest, need, adjacent)` (see
/// `domain::blocks::limit_pass`; `adjacent` empty without `hot` among the fields).
#[pyfunction]
#[pyo3(signature = (dim, kernel, boxsize, fields))]
fn domain_limit<'py>(
    py: Python<'py>,
    dim: usize,
    kernel: &str,
    boxsize: Option<Vec<f64>>,
    fields: &Bound<'py, PyDict>,
) -> PyResult<(Bins<'py>, Bins<'py>, Bound<'py, numpy::PyArray1<bool>>)> {
    let kernel = KernelKind::from_name(kernel).map_err(crate::errors::to_py)?;
    arrays!(fields; pos: f64, mass: f64, id: u32, owned: bool, h: f64, bin: u8);
    let hot = if fields.contains("hot")? { Some(array::<bool>(fields, "hot")?) } else { None };
    let hot = hot.as_ref().map(|h| slice(h, "hot")).transpose()?;
    let walk = run(py, || {
        with_dim!(dim, D => {
            let d = Domain { pos: as_points::<D>(pos)?, mass, id, owned, boxsize: boxsize_array(&boxsize)? };
            domain::blocks::limit_pass::<D>(kernel, &d, h, bin, hot)
        })
    })?;
    Ok((walk.deepest.into_pyarray(py), walk.need.into_pyarray(py), walk.adjacent.into_pyarray(py)))
}

/// Kicks of the particles `which` by their own `dt`: new `(vel, u, alpha)`.
#[pyfunction]
#[pyo3(signature = (dim, opts, fields))]
fn domain_kick_each<'py>(
    py: Python<'py>,
    dim: usize,
    opts: Option<&Bound<'py, PyDict>>,
    fields: &Bound<'py, PyDict>,
) -> PyResult<Kicked<'py>> {
    let o = options(opts)?;
    arrays!(fields; vel: f64, u: f64, alpha: f64, acc: f64, dudt: f64, dalpha: f64, dt: f64, which: bool);
    let (mut vel, mut u, mut alpha) = (vel.to_vec(), u.to_vec(), alpha.to_vec());
    run(py, || {
        with_dim!(dim, D => {
            let v = sphkit_core::space::as_points_mut::<D>(&mut vel)?;
            let rates = (as_points::<D>(acc)?, dudt, dalpha);
            domain::blocks::kick_each::<D>(&o, v, &mut u, &mut alpha, rates, dt, which);
            Ok(())
        })
    })?;
    Ok((vel.into_pyarray(py), u.into_pyarray(py), alpha.into_pyarray(py)))
}

/// The drift of individual time steps by `dt`: new `pos`, `vel_pred` (flat), `u_pred`, `rho`,
/// `h`.
#[pyfunction]
#[pyo3(signature = (dim, fields, dt, boxsize))]
fn domain_drift_blocks<'py>(
    py: Python<'py>,
    dim: usize,
    fields: &Bound<'py, PyDict>,
    dt: f64,
    boxsize: Option<Vec<f64>>,
) -> PyResult<Bound<'py, PyDict>> {
    arrays!(fields; pos: f64, vel: f64, vel_pred: f64, acc: f64, u_pred: f64, dudt: f64, rho: f64, h: f64, div_v: f64);
    let (mut p, mut vp, mut up) = (pos.to_vec(), vel_pred.to_vec(), u_pred.to_vec());
    let (mut rho, mut h) = (rho.to_vec(), h.to_vec());
    run(py, || {
        with_dim!(dim, D => {
            let predicted = Predicted {
                vel_pred: sphkit_core::space::as_points_mut::<D>(&mut vp)?,
                u_pred: &mut up,
                rho: &mut rho,
                h: &mut h,
            };
            let rates =
                DriftRates { vel: as_points::<D>(vel)?, acc: as_points::<D>(acc)?, dudt, div_v };
            let pos = sphkit_core::space::as_points_mut::<D>(&mut p)?;
            domain::blocks::drift::<D>(pos, predicted, rates, dt, boxsize_array(&boxsize)?)
        })
    })?;
    let r = PyDict::new(py);
    r.set_item("pos", p.into_pyarray(py))?;
    r.set_item("vel_pred", vp.into_pyarray(py))?;
    r.set_item("u_pred", up.into_pyarray(py))?;
    r.set_item("rho", rho.into_pyarray(py))?;
    r.set_item("h", h.into_pyarray(py))?;
    Ok(r)
}

/// The domain indices (ascending) of the particles a pass over the `computed` ones can touch:
/// within `gather[i]` of a computed particle i, or (with `scatter`) with a computed particle
/// within `scatter[j]` of particle j (see `sphkit_core::domain::select`).
#[pyfunction]
#[pyo3(signature = (dim, pos, computed, gather, scatter=None, boxsize=None))]
fn domain_involved<'py>(
    py: Python<'py>,
    dim: usize,
    pos: PyReadonlyArray1<'py, f64>,
    computed: PyReadonlyArray1<'py, bool>,
    gather: PyReadonlyArray1<'py, f64>,
    scatter: Option<PyReadonlyArray1<'py, f64>>,
    boxsize: Option<Vec<f64>>,
) -> PyResult<Bound<'py, numpy::PyArray1<u32>>> {
    let (pos, computed) = (slice(&pos, "pos")?, slice(&computed, "computed")?);
    let gather = slice(&gather, "gather")?;
    let scatter = scatter.as_ref().map(|s| slice(s, "scatter")).transpose()?;
    let out = run(py, || {
        with_dim!(dim, D => domain::select::involved::<D>(
            as_points::<D>(pos)?, computed, gather, scatter, boxsize_array(&boxsize)?
        ))
    })?;
    Ok(out.into_pyarray(py))
}

/// `(pressure, sound)` of particles from `rho`, `u` and (pressure-energy SPH) the smoothed
/// `energy` and `correction`.
#[pyfunction]
#[pyo3(signature = (opts, fields))]
fn domain_eos<'py>(
    py: Python<'py>,
    opts: Option<&Bound<'py, PyDict>>,
    fields: &Bound<'py, PyDict>,
) -> PyResult<Pair<'py>> {
    let o = options(opts)?;
    arrays!(fields; rho: f64, u: f64, energy: f64, correction: f64);
    let n = rho.len();
    for (name, len) in [("u", u.len()), ("energy", energy.len()), ("correction", correction.len())]
    {
        if len != n {
            return Err(PyValueError::new_err(format!("domain: {name} has {len} entries for {n}")));
        }
    }
    let smoothed: Vec<Smoothed> = energy
        .iter()
        .zip(correction)
        .map(|(&e, &c)| Smoothed { energy: e, correction: c })
        .collect();
    let (p, c) = run(py, || Ok(domain::eos(&o, rho, u, &smoothed)))?;
    Ok((p.into_pyarray(py), c.into_pyarray(py)))
}

type Pair<'py> = (Bound<'py, numpy::PyArray1<f64>>, Bound<'py, numpy::PyArray1<f64>>);

/// The bounding box `(lo, hi)` of the points `pos` (flat), or None for none.
#[pyfunction]
fn domain_bounds(
    py: Python<'_>,
    dim: usize,
    pos: PyReadonlyArray1<'_, f64>,
) -> PyResult<Option<(Vec<f64>, Vec<f64>)>> {
    let pos = slice(&pos, "pos")?;
    run(py, || {
        with_dim!(dim, D => Ok(domain::select::bounds::<D>(as_points::<D>(pos)?)
            .map(|(lo, hi)| (lo.to_vec(), hi.to_vec()))))
    })
}

/// The indices of the points within `reach` (or their own `own_reach`, where longer) of the
/// box `[lo, hi]`, nearest images where periodic.
#[pyfunction]
#[pyo3(signature = (dim, pos, lo, hi, reach, own_reach=None, boxsize=None))]
#[allow(clippy::too_many_arguments)]
fn domain_near_box<'py>(
    py: Python<'py>,
    dim: usize,
    pos: PyReadonlyArray1<'py, f64>,
    lo: Vec<f64>,
    hi: Vec<f64>,
    reach: f64,
    own_reach: Option<PyReadonlyArray1<'py, f64>>,
    boxsize: Option<Vec<f64>>,
) -> PyResult<Bound<'py, numpy::PyArray1<u32>>> {
    let pos = slice(&pos, "pos")?;
    let own = own_reach.as_ref().map(|o| slice(o, "own_reach")).transpose()?;
    let out = run(py, || {
        with_dim!(dim, D => {
            let corner = |v: &[f64], name: &str| -> sphkit_core::Result<[f64; D]> {
                v.try_into().map_err(|_| {
                    sphkit_core::SphError::invalid(name, format!("must have {D} entries"))
                })
            };
            let (lo, hi) = (corner(&lo, "lo")?, corner(&hi, "hi")?);
            domain::select::near_box::<D>(as_points::<D>(pos)?, lo, hi, reach, own, boxsize_array(&boxsize)?)
        })
    })?;
    Ok(out.into_pyarray(py))
}
