//! `_core.Simulation`: the hydro solver's state, owned in Rust between steps.

use crate::errors::run;
use crate::tree::{boxsize_array, points_shape};
use numpy::{IntoPyArray, PyReadonlyArray1, PyReadonlyArray2};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::PyDict;
use rayon::prelude::*;
use sphkit_core::hydro::{Formulation, HydroOptions, Switch};
use sphkit_core::integrate::{gather, InitialState, Simulation};
use sphkit_core::space::as_points;
use sphkit_core::{with_dim, KernelKind};

mod state;

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<PySimulation>()?;
    m.add_function(wrap_pyfunction!(check_scheme, m)?)
}

/// Check scheme options (names, types, ranges) without building a simulation.
#[pyfunction]
#[pyo3(signature = (opts=None))]
fn check_scheme(opts: Option<&Bound<'_, PyDict>>) -> PyResult<()> {
    options(opts)?.check().map_err(crate::errors::to_py)
}

enum AnySim {
    D1(Simulation<1>),
    D2(Simulation<2>),
    D3(Simulation<3>),
}

macro_rules! with_sim {
    ($any:expr, $s:ident => $body:expr) => {
        match $any {
            AnySim::D1($s) => $body,
            AnySim::D2($s) => $body,
            AnySim::D3($s) => $body,
        }
    };
}

/// Options from a dict of `name: value`; unknown names are an error.
pub(crate) fn options(d: Option<&Bound<'_, PyDict>>) -> PyResult<HydroOptions> {
    let mut o = HydroOptions::default();
    let Some(d) = d else { return Ok(o) };
    for (k, v) in d.iter() {
        let key: String = k.extract()?;
        match key.as_str() {
            "gamma" => o.gamma = v.extract()?,
            "formulation" => {
                let name: String = v.extract()?;
                o.formulation = Formulation::from_name(&name).map_err(crate::errors::to_py)?
            }
            "eta" => o.eta = v.extract()?,
            "h_tol" => o.h_tol = v.extract()?,
            "alpha_min" => o.alpha_min = v.extract()?,
            "alpha_max" => o.alpha_max = v.extract()?,
            "beta" => o.beta = v.extract()?,
            "switch_decay" => o.switch_decay = v.extract()?,
            "switch" => {
                let name: String = v.extract()?;
                o.switch = Switch::from_name(&name).map_err(crate::errors::to_py)?
            }
            "balsara" => o.balsara = v.extract()?,
            "alpha_u" => o.alpha_u = v.extract()?,
            "conduction_limiter" => o.conduction_limiter = v.extract()?,
            "conduction_velocity" => o.conduction_velocity = v.extract()?,
            "courant" => o.courant = v.extract()?,
            "force_factor" => o.force_factor = v.extract()?,
            "energy_factor" => o.energy_factor = v.extract()?,
            "energy_floor" => o.energy_floor = v.extract()?,
            "corrector_tol" => o.corrector_tol = v.extract()?,
            "corrector_iterations" => o.corrector_iterations = v.extract()?,
            "individual" => o.individual = v.extract()?,
            "dt_max" => o.dt_max = v.extract()?,
            "hot_bin_factor" => o.hot_bin_factor = v.extract()?,
            "total_energy" => o.total_energy = v.extract()?,
            "ordered_sums" => o.ordered_sums = v.extract()?,
            other => return Err(PyValueError::new_err(format!("unknown scheme option {other:?}"))),
        }
    }
    Ok(o)
}

/// The SPH simulation (see `sphkit.Simulation`).
#[pyclass(name = "Simulation", module = "sphkit._core")]
pub struct PySimulation {
    sim: AnySim,
    /// Thread pool of the chosen size, or None for the global pool.
    pool: Option<rayon::ThreadPool>,
}

/// A pool of `threads` threads; 0 means the global pool (all cores or `RAYON_NUM_THREADS`).
fn thread_pool(threads: usize) -> PyResult<Option<rayon::ThreadPool>> {
    if threads == 0 {
        return Ok(None);
    }
    rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .map(Some)
        .map_err(|e| PyValueError::new_err(format!("threads: cannot start {threads}: {e}")))
}

/// The kernel, the scheme options and the thread pool of a new simulation.
fn settings(
    kernel: &str,
    opts: Option<&Bound<'_, PyDict>>,
    threads: usize,
) -> PyResult<(KernelKind, HydroOptions, Option<rayon::ThreadPool>)> {
    let kernel = KernelKind::from_name(kernel).map_err(crate::errors::to_py)?;
    Ok((kernel, options(opts)?, thread_pool(threads)?))
}

/// Run `f` on `pool` (or the global pool).
fn on_pool<T: Send>(pool: &Option<rayon::ThreadPool>, f: impl FnOnce() -> T + Send) -> T {
    match pool {
        Some(p) => p.install(f),
        None => f(),
    }
}

#[pymethods]
impl PySimulation {
    #[new]
    #[pyo3(signature = (pos, vel, mass, u, h, boxsize, kernel, opts, threads=0))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        py: Python<'_>,
        pos: PyReadonlyArray2<'_, f64>,
        vel: PyReadonlyArray2<'_, f64>,
        mass: PyReadonlyArray1<'_, f64>,
        u: PyReadonlyArray1<'_, f64>,
        h: Option<PyReadonlyArray1<'_, f64>>,
        boxsize: Option<Vec<f64>>,
        kernel: &str,
        opts: Option<&Bound<'_, PyDict>>,
        threads: usize,
    ) -> PyResult<Self> {
        let (kernel, opts, pool) = settings(kernel, opts, threads)?;
        let (_, dim) = points_shape(&pos, "pos")?;
        let (p, v, m, e) = (pos.as_slice()?, vel.as_slice()?, mass.as_slice()?, u.as_slice()?);
        let h = h.as_ref().map(|h| h.as_slice()).transpose()?;
        let sim = run(py, || {
            on_pool(&pool, || {
                Ok(with_dim!(dim, D => {
                    let init = InitialState::<D> {
                        pos: as_points(p)?,
                        vel: as_points(v)?,
                        mass: m,
                        u: e,
                        h,
                        boxsize: boxsize_array(&boxsize)?,
                    };
                    AnySim::from(Simulation::<D>::new(init, kernel, opts)?)
                }))
            })
        })?;
        Ok(PySimulation { sim, pool })
    }

    /// A simulation continued from a dict made by `state()` (see `sphkit.io.restart`).
    #[staticmethod]
    #[pyo3(signature = (state, dim, boxsize, kernel, opts, threads=0))]
    fn from_state(
        py: Python<'_>,
        state: &Bound<'_, PyDict>,
        dim: usize,
        boxsize: Option<Vec<f64>>,
        kernel: &str,
        opts: Option<&Bound<'_, PyDict>>,
        threads: usize,
    ) -> PyResult<Self> {
        let (kernel, opts, pool) = settings(kernel, opts, threads)?;
        if !(1..=3).contains(&dim) {
            return Err(PyValueError::new_err(format!("dim: must be 1, 2 or 3, got {dim}")));
        }
        let sim = with_dim!(dim, D => {
            let st = state::from_dict::<D>(state)?;
            let bs = boxsize_array::<D>(&boxsize).map_err(crate::errors::to_py)?;
            let s = run(py, || on_pool(&pool, || Simulation::<D>::from_state(st, kernel, opts, bs)))?;
            AnySim::from(s)
        });
        Ok(PySimulation { sim, pool })
    }

    /// The whole state, every array in the core's order (for restart files).
    fn state<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        with_sim!(&self.sim, s => state::to_dict(py, s.state()))
    }

    /// Start the clock at `time` (before the first step).
    fn set_time(&mut self, time: f64) -> PyResult<()> {
        with_sim!(&mut self.sim, s => s.set_start_time(time)).map_err(crate::errors::to_py)
    }

    /// Threads of the steps (0: the global pool).
    #[setter]
    fn set_threads(&mut self, threads: usize) -> PyResult<()> {
        self.pool = thread_pool(threads)?;
        Ok(())
    }

    /// One step, no longer than `dt_max`.
    fn step(&mut self, py: Python<'_>, dt_max: f64) -> PyResult<()> {
        let (sim, pool) = (&mut self.sim, &self.pool);
        run(py, || on_pool(pool, || with_sim!(sim, s => s.step(dt_max))))
    }

    /// Advance to `t_end` in at most `max_steps` steps; returns the steps taken.
    fn advance_to(&mut self, py: Python<'_>, t_end: f64, max_steps: u64) -> PyResult<u64> {
        let (sim, pool) = (&mut self.sim, &self.pool);
        run(py, || on_pool(pool, || with_sim!(sim, s => s.advance_to(t_end, max_steps))))
    }

    #[getter]
    fn time(&self) -> f64 {
        with_sim!(&self.sim, s => s.time)
    }

    #[getter]
    fn dt(&self) -> f64 {
        with_sim!(&self.sim, s => s.dt)
    }

    #[getter]
    fn steps(&self) -> u64 {
        with_sim!(&self.sim, s => s.steps)
    }

    #[getter]
    fn updates(&self) -> u64 {
        with_sim!(&self.sim, s => s.updates)
    }

    #[getter]
    fn n(&self) -> usize {
        with_sim!(&self.sim, s => s.pos.len())
    }

    #[getter]
    fn dim(&self) -> usize {
        match &self.sim {
            AnySim::D1(_) => 1,
            AnySim::D2(_) => 2,
            AnySim::D3(_) => 3,
        }
    }

    /// Copies of the particle fields in the caller's order (gathered in parallel, without the
    /// GIL).
    fn fields<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let d = PyDict::new(py);
        let pool = &self.pool;
        let width = self.dim();
        with_sim!(&self.sim, s => {
            let n = s.pos.len();
            let (vectors, scalars, neighbours) = py.detach(|| on_pool(pool, || {
                let slots = s.caller_slots();
                let vectors = [&s.pos, &s.vel, &s.acc].map(|v| gather_rows(&slots, v, width));
                let scalars = [
                    &s.mass, &s.rho, &s.u, &s.pressure, &s.h, &s.sound, &s.alpha, &s.omega,
                    &s.div_v, &s.dudt,
                ]
                .map(|v| gather(&slots, v));
                (vectors, scalars, gather(&slots, &s.neighbours))
            }));
            for (name, v) in ["pos", "vel", "acc"].into_iter().zip(vectors) {
                d.set_item(name, state::rows(py, v, n, width)?)?;
            }
            let names = ["mass", "rho", "u", "P", "h", "cs", "alpha", "omega", "div_v", "dudt"];
            for (name, v) in names.into_iter().zip(scalars) {
                d.set_item(name, v.into_pyarray(py))?;
            }
            d.set_item("neighbours", neighbours.into_pyarray(py))?;
        });
        Ok(d)
    }

    /// For each particle in the caller's order, its row in the core's order (for `field`).
    fn caller_slots<'py>(&self, py: Python<'py>) -> Bound<'py, numpy::PyArray1<u32>> {
        with_sim!(&self.sim, s => s.caller_slots()).into_pyarray(py)
    }

    /// One field (a key of `fields()`) in the caller's order given `caller_slots()`, gathered
    /// without the GIL (so that a snapshot writer can gather the next field while h5py writes
    /// this one); `width` > dim pads the rows of `pos`, `vel`, `acc` with zeros (SWIFT's
    /// (n, 3) in 1D and 2D), and `h` is multiplied by `h_scale`.
    #[pyo3(signature = (name, slots, width=0, h_scale=1.0))]
    fn field<'py>(
        &self,
        py: Python<'py>,
        name: &str,
        slots: PyReadonlyArray1<'py, u32>,
        width: usize,
        h_scale: f64,
    ) -> PyResult<Bound<'py, PyAny>> {
        let slots = slots.as_slice()?;
        let pool = &self.pool;
        let width = width.max(self.dim());
        with_sim!(&self.sim, s => {
            let n = s.pos.len();
            if slots.len() != n || slots.iter().any(|&i| i as usize >= n) {
                return Err(PyValueError::new_err("slots: not this simulation's caller_slots()"));
            }
            let vector = match name {
                "pos" => Some(&s.pos),
                "vel" => Some(&s.vel),
                "acc" => Some(&s.acc),
                _ => None,
            };
            if let Some(v) = vector {
                let rows = py.detach(|| on_pool(pool, || gather_rows(slots, v, width)));
                return Ok(state::rows(py, rows, n, width)?.into_any());
            }
            if name == "neighbours" {
                let v = py.detach(|| on_pool(pool, || gather(slots, &s.neighbours)));
                return Ok(v.into_pyarray(py).into_any());
            }
            let v = match name {
                "mass" => &s.mass,
                "rho" => &s.rho,
                "u" => &s.u,
                "P" => &s.pressure,
                "h" => &s.h,
                "cs" => &s.sound,
                "alpha" => &s.alpha,
                "omega" => &s.omega,
                "div_v" => &s.div_v,
                "dudt" => &s.dudt,
                other => return Err(PyValueError::new_err(format!("unknown field {other:?}"))),
            };
            let scale = if name == "h" { h_scale } else { 1.0 };
            let out = py.detach(|| on_pool(pool, || {
                let mut g = gather(slots, v);
                if scale != 1.0 {
                    g.par_iter_mut().for_each(|x| *x *= scale);
                }
                g
            }));
            Ok(out.into_pyarray(py).into_any())
        })
    }

    /// Particles per time bin if each took its own step (see `Simulation::bin_histogram` in the
    /// core): bin 0 holds the longest steps, the last bin the global step's.
    fn bin_histogram<'py>(&self, py: Python<'py>) -> Bound<'py, numpy::PyArray1<u64>> {
        let pool = &self.pool;
        let sim = &self.sim;
        py.detach(|| on_pool(pool, || with_sim!(sim, s => s.bin_histogram()))).into_pyarray(py)
    }

    /// Particles per time bin of the current segment of individual time steps (see
    /// `Simulation::bin_counts` in the core): bin k holds the steps of `segment / 2^k`.
    fn bin_counts<'py>(&self, py: Python<'py>) -> Bound<'py, numpy::PyArray1<u64>> {
        let sim = &self.sim;
        with_sim!(sim, s => s.bin_counts()).into_pyarray(py)
    }

    /// Each particle's own time step, in the caller's order.
    fn particle_timesteps<'py>(&self, py: Python<'py>) -> Bound<'py, numpy::PyArray1<f64>> {
        let pool = &self.pool;
        let sim = &self.sim;
        py.detach(|| on_pool(pool, || with_sim!(sim, s => s.caller_order(&s.particle_timesteps()))))
            .into_pyarray(py)
    }

    /// Conserved quantities now: `(time, mass, (px, py, pz), kinetic, internal)`.
    fn last_diagnostics(&self) -> (f64, f64, [f64; 3], f64, f64) {
        with_sim!(&self.sim, s => {
            // the log's last entry: with individual steps it uses the predicted v and u
            let d = s.log.last().copied().unwrap_or_else(|| s.diagnostics());
            (d.time, d.mass, d.momentum, d.kinetic, d.internal)
        })
    }

    /// Conserved quantities per step: dict of arrays `time, mass, momentum (steps, 3), kinetic,
    /// internal`.
    fn diagnostics<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let d = PyDict::new(py);
        with_sim!(&self.sim, s => {
            let log = &s.log;
            d.set_item("time", log.iter().map(|l| l.time).collect::<Vec<_>>().into_pyarray(py))?;
            d.set_item("mass", log.iter().map(|l| l.mass).collect::<Vec<_>>().into_pyarray(py))?;
            d.set_item("kinetic", log.iter().map(|l| l.kinetic).collect::<Vec<_>>().into_pyarray(py))?;
            d.set_item("internal", log.iter().map(|l| l.internal).collect::<Vec<_>>().into_pyarray(py))?;
            let mom: Vec<f64> = log.iter().flat_map(|l| l.momentum).collect();
            d.set_item("momentum", state::rows(py, mom, log.len(), 3)?)?;
        });
        Ok(d)
    }

    /// Wall-clock seconds per part of the steps.
    fn timing<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let d = PyDict::new(py);
        with_sim!(&self.sim, s => {
            d.set_item("tree", s.timing.tree)?;
            d.set_item("density", s.timing.density)?;
            d.set_item("force", s.timing.force)?;
            d.set_item("integrate", s.timing.integrate)?;
        });
        Ok(d)
    }
}

impl<const D: usize> From<Simulation<D>> for AnySim {
    /// The variant of dimension `D`, by a checked downcast through `Any` (no unsafe code).
    fn from(s: Simulation<D>) -> Self {
        let b: Box<dyn std::any::Any> = Box::new(s);
        let b = match b.downcast::<Simulation<1>>() {
            Ok(s) => return AnySim::D1(*s),
            Err(b) => b,
        };
        let b = match b.downcast::<Simulation<2>>() {
            Ok(s) => return AnySim::D2(*s),
            Err(b) => b,
        };
        AnySim::D3(*b.downcast::<Simulation<3>>().expect("dimension is 1, 2 or 3"))
    }
}

/// Rows `v[slots[k]]`, flattened and padded with zeros to `width >= D` columns, in parallel.
fn gather_rows<const D: usize>(slots: &[u32], v: &[[f64; D]], width: usize) -> Vec<f64> {
    let mut out = vec![0.0; slots.len() * width];
    out.par_chunks_mut(width).zip(slots.par_iter()).for_each(|(o, &i)| {
        o[..D].copy_from_slice(&v[i as usize]);
    });
    out
}
