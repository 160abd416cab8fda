"""``sphkit.Simulation``: density-energy SPH (or pressure-energy SPH, Hopkins 2013, as an option)
with grad-h terms, artificial viscosity (Monaghan
1997 signal velocity form; Cullen & Dehnen 2010 switch by default, Morris & Monaghan 1997 or
constant as options; Balsara limiter) and conductivity (Price 2008), integrated by a
kick-drift-kick leapfrog with a global time step or individual (block) time steps."""

from __future__ import annotations

import sys

import numpy as np

from .. import _core
from .._validate import as_boxsize, as_points, per_particle
from ..kernels import check_kernel_name

#: Scheme options and their defaults (declared once here). The constructors pass every option
#: to the core, so these act; the Rust core's own defaults (``HydroOptions::default``) are the
#: global-step scheme of :data:`sphkit.problems.GLOBAL_SCHEME`, which its unit tests use.
SCHEME_DEFAULTS = {
    "gamma": 5.0 / 3.0,  # adiabatic index of the ideal gas
    "formulation": "density_energy",  # or "pressure_energy" (Hopkins 2013)
    "eta": 2.4,  # h = eta (m/rho)^(1/d), h the support radius (58 neighbours in 3D)
    "h_tol": 1e-6,  # relative tolerance of the h-rho iteration
    "alpha_min": 0.0,  # viscosity floor of the switch (0.1 with morris_monaghan, see below)
    "alpha_max": 1.0,  # viscosity ceiling of the switch
    "beta": 2.0,  # v_sig = (c_i + c_j)/2 - beta w_ij
    "switch_decay": 0.1,  # decay constant sigma of the switch, tau = h_M / (sigma c)
    "switch": "cullen_dehnen",  # viscosity switch: or "morris_monaghan", "constant" (alpha_max)
    "balsara": True,  # Balsara (1995) shear limiter
    "alpha_u": 1.0,  # artificial conductivity (0 = off)
    "conduction_velocity": True,  # conduction speed sqrt(|dP| / rho) + |v_ij . rhat|
    "conduction_limiter": True,  # conductivity alpha_u (1 - alpha_ij / alpha_max)
    "courant": 0.3,  # dt = C h_M / v_sig, h_M = h/2
    "force_factor": 0.25,  # dt = C_f sqrt(h_M / |a|)
    "energy_factor": 0.0,  # dt = C_u (u + eps u_mean) / |du/dt| (0 = off; 0.1 with global steps)
    "energy_floor": 0.03,  # eps of the energy criterion
    "corrector_tol": 1e-3,  # re-evaluate forces while v, u predictions are off by more
    "corrector_iterations": 0,  # at most this many re-evaluations per step (0 = off)
    "timesteps": "individual",  # block steps (time bins); "global": one step for all
    "dt_max": float("inf"),  # longest individual step (inf: up to the next output time)
    "hot_bin_factor": 0.3,  # internal-energy block steps: u > this * mean u share a bin (0 = off)
    "total_energy": True,  # kick e = u + v^2/2: E conserved to round-off, any steps
    "ordered_sums": False,  # neighbour sums in id order: bitwise sphkit.mpi's on any ranks
}

#: The global time step with internal-energy kicks and the internal-energy criterion: the
#: scheme before individual steps became the default (and ``sphkit.mpi``'s default, which runs
#: no other yet). It conserves linear momentum to round-off; individual steps do not (a pair in
#: two bins exchanges momentum over two different steps: Kelvin-Helmholtz n = 32 to t = 0.2,
#: 1.4e-6 of sum m |v|), as in SWIFT and Gadget.
GLOBAL_SCHEME = {"timesteps": "global", "total_energy": False, "energy_factor": 0.1}

#: Allowed values of the string options.
SCHEME_CHOICES = {
    "timesteps": ("global", "individual"),
    "formulation": ("density_energy", "pressure_energy"),
    "switch": ("cullen_dehnen", "morris_monaghan", "constant"),
}

#: ``alpha_min`` of the Morris & Monaghan switch where none is given: their switch only rises
#: with -div v, so it needs a floor (their paper's 0.1) to damp post-shock noise.
MORRIS_MONAGHAN_ALPHA_MIN = 0.1


class Simulation:
    """An SPH simulation of an ideal gas in 1, 2 or 3 dimensions.

    Parameters
    ----------
    pos, vel : array_like, shape (n, dim)
        Positions and velocities (a 1D array is n particles in 1D).
    mass, u : float or array_like, shape (n,)
        Masses and specific internal energies.
    h : array_like, optional
        First guess of the smoothing lengths (support radii); by default from the neighbours.
    boxsize : float or sequence, optional
        Periodic box lengths; None for open boundaries. Particles must lie in
        ``[origin, origin + boxsize)``.
    origin : float or sequence, optional
        Lower corner of the periodic box (default 0).
    kernel : str
        Any kernel but ``top_hat`` (its gradient vanishes, so it exerts no force).
    ids : array_like of int, optional
        Unique particle IDs (written to snapshots as ``ParticleIDs``); default ``0 .. n-1``.
    threads : int
        Threads of the steps (0: all cores, or ``RAYON_NUM_THREADS``); results do not depend
        on it.
    **scheme
        Options of :data:`SCHEME_DEFAULTS` (unknown names are an error).
    """

    def __init__(
        self,
        pos,
        vel=None,
        mass=1.0,
        u=1.0,
        h=None,
        boxsize=None,
        origin=None,
        kernel: str = "cubic_spline",
        ids=None,
        threads: int = 0,
        **scheme,
    ):
        pos = as_points(pos, "pos")
        n, dim = pos.shape
        self.dim = dim
        self.kernel = kernel
        _, self.scheme = scheme_options(kernel, scheme)
        # every option, defaults included: the core runs SCHEME_DEFAULTS, not defaults of its own
        options = _core_options(self.scheme)
        self.boxsize = as_boxsize(boxsize, dim)
        self.origin = _origin(origin, dim)
        vel = np.zeros_like(pos) if vel is None else as_points(vel, "vel", dim=dim)
        if vel.shape != pos.shape:
            raise ValueError(f"vel: must have the shape of pos {pos.shape}, got {vel.shape}")
        if self.boxsize is not None:
            _check_inside(pos, self.origin, np.asarray(self.boxsize))
        self.ids = _ids(ids, n)
        self._threads = _threads(threads)
        self._core = _core.Simulation(
            np.ascontiguousarray(pos - self.origin),
            vel,
            per_particle(mass, n, "mass"),
            per_particle(u, n, "u", allow_zero=True),
            None if h is None else per_particle(h, n, "h"),
            self.boxsize,
            kernel,
            options,
            self._threads,
        )

    @classmethod
    def from_snapshot(cls, path, kernel: str | None = None, threads: int = 0, **scheme):
        """A simulation starting from a snapshot (sphkit's or SWIFT's) or an IC file in the
        SWIFT / GADGET layout (see :func:`sphkit.load`).

        The kernel and scheme default to the snapshot's own where sphkit wrote it (IC files:
        ``cubic_spline`` and :data:`SCHEME_DEFAULTS`); keyword arguments override them. The
        snapshot's time becomes the simulation's start time.
        """
        from ..io.snapshot import load

        snap = load(path, kernel=kernel)
        used = dict(snap.params.get("scheme", {}))
        used.pop("kernel", None)
        used = {k: v for k, v in used.items() if k in SCHEME_DEFAULTS}
        return cls.from_fields(
            snap.fields,
            boxsize=snap.boxsize,
            origin=snap.origin,
            kernel=kernel or snap.kernel or "cubic_spline",
            time=snap.time,
            threads=threads,
            **{**used, **scheme},
        )

    @classmethod
    def from_fields(
        cls, fields: dict, boxsize=None, origin=None, time: float = 0.0, wrap=True, **kwargs
    ):
        """A simulation from a dict of fields (keys as :meth:`fields`, ``ids`` optional); in a
        periodic box positions are wrapped into it first when ``wrap``."""
        pos = as_points(fields["pos"], "pos")
        if boxsize is not None and wrap:
            box = np.asarray(as_boxsize(boxsize, pos.shape[1]))
            lo = _origin(origin, pos.shape[1])
            pos = lo + np.mod(pos - lo, box)
            pos = np.where(pos >= lo + box, lo, pos)  # a rounding of -0 up to the box length
        sim = cls(
            pos,
            fields.get("vel"),
            fields["mass"],
            fields["u"],
            h=fields.get("h"),
            boxsize=boxsize,
            origin=origin,
            ids=fields.get("ids"),
            **kwargs,
        )
        if time:
            sim._core.set_time(float(time))
        return sim

    @classmethod
    def _restore(cls, state, dim, kernel, scheme, boxsize, origin, ids, threads=0):
        """The simulation saved by ``sphkit.io.restart`` (its state bit for bit)."""
        sim = cls.__new__(cls)
        sim.dim, sim.kernel = int(dim), kernel
        sim.scheme = dict(scheme)
        sim.boxsize = None if boxsize is None else [float(b) for b in boxsize]
        sim.origin = np.asarray(origin, dtype=np.float64)
        sim.ids = np.asarray(ids, dtype=np.int64)
        sim._threads = _threads(threads)
        options = _core_options({k: v for k, v in scheme.items() if k in SCHEME_DEFAULTS})
        sim._core = _core.Simulation.from_state(
            state, sim.dim, sim.boxsize, kernel, options, sim._threads
        )
        return sim

    @property
    def threads(self) -> int:
        """Threads of the steps (0: the global pool); results do not depend on it."""
        return self._threads

    @threads.setter
    def threads(self, value: int) -> None:
        self._threads = _threads(value)
        self._core.threads = self._threads

    @property
    def time(self) -> float:
        """Current simulation time."""
        return self._core.time

    @property
    def dt(self) -> float:
        """The time step the next step will take."""
        return self._core.dt

    @property
    def steps(self) -> int:
        """Steps taken so far."""
        return self._core.steps

    @property
    def n(self) -> int:
        """Number of particles."""
        return self._core.n

    def step(self, dt_max: float = np.inf) -> None:
        """One kick-drift-kick step (no longer than ``dt_max``)."""
        dt_max = float(dt_max)
        if not dt_max > 0:
            raise ValueError(f"dt_max: must be > 0, got {dt_max}")
        self._core.step(dt_max)

    def run(self, t_end: float, progress: bool = True, max_steps: int = 10**9) -> None:
        """Advance to ``t_end`` (the last step lands on it), showing a progress bar with time,
        steps, dt and the estimated time left on stderr when ``progress``."""
        from .progress import progress_bar

        t_end = float(t_end)
        if not np.isfinite(t_end) or t_end < self.time:
            raise ValueError(f"t_end: must be finite and >= the current time {self.time}")
        taken = 0
        with progress_bar(self.time, t_end, enabled=progress, file=sys.stderr) as bar:
            while self.time < t_end and taken < max_steps:
                taken += self._core.advance_to(t_end, min(10, max_steps - taken))
                bar.show(self.time, self.steps, self.dt)

    def fields(self) -> dict:
        """Copies of the particle fields in the caller's particle order.

        Keys: ``pos``, ``vel``, ``acc`` (n, dim); ``mass``, ``rho``, ``u``, ``P``, ``h``, ``cs``,
        ``alpha``, ``omega``, ``div_v``, ``dudt``, ``neighbours`` (n,).
        """
        f = self._core.fields()
        f["pos"] = f["pos"] + self.origin
        return f

    def particle_timesteps(self) -> np.ndarray:
        """Each particle's own time step (Courant, force and energy criteria), caller's order;
        the global step is their minimum."""
        return self._core.particle_timesteps()

    def diagnostics(self) -> dict:
        """Conserved quantities after every step: ``time``, ``mass``, ``momentum`` (steps, 3),
        ``kinetic``, ``internal``, ``total`` energy."""
        d = self._core.diagnostics()
        d["total"] = d["kinetic"] + d["internal"]
        return d

    def timing(self) -> dict:
        """Wall-clock seconds spent in tree builds, density loops, force loops and the rest."""
        return self._core.timing()

    @property
    def updates(self) -> int:
        """Particle updates so far (particles times steps)."""
        return self._core.updates


def scheme_options(kernel: str, scheme: dict) -> tuple[dict, dict]:
    """The options given (checked, with the Morris & Monaghan floor filled in) and the whole
    scheme (defaults included); errors name the unknown option or the unusable kernel."""
    unknown = set(scheme) - set(SCHEME_DEFAULTS)
    if unknown:
        raise ValueError(
            f"unknown scheme option(s) {sorted(unknown)}; valid: {sorted(SCHEME_DEFAULTS)}"
        )
    check_kernel_name(kernel)
    if kernel == "top_hat":
        raise ValueError(
            "kernel: top_hat cannot be used for forces: its gradient is zero inside the "
            "support, so no pressure force acts; use e.g. cubic_spline"
        )
    options = {k: _option_value(k, v) for k, v in scheme.items()}
    if options.get("switch") == "morris_monaghan":
        options.setdefault("alpha_min", MORRIS_MONAGHAN_ALPHA_MIN)
    return options, {**SCHEME_DEFAULTS, **options}


def _core_options(options: dict) -> dict:
    """The options as the core takes them (``timesteps`` as the flag ``individual``)."""
    out = dict(options)
    if isinstance(out.get("switch"), bool):  # restart files written before the named switches
        out["switch"] = "morris_monaghan" if out["switch"] else "constant"
    if "timesteps" in out:
        out["individual"] = out.pop("timesteps") == "individual"
    return out


def _ids(ids, n: int) -> np.ndarray:
    """Unique integer particle IDs, one per particle (default ``0 .. n-1``)."""
    if ids is None:
        return np.arange(n, dtype=np.int64)
    a = np.asarray(ids)
    if a.dtype.kind not in "iu":
        raise TypeError(f"ids: must be integers, got dtype {a.dtype}")
    if a.shape != (n,):
        raise ValueError(f"ids: needs one ID per particle, shape ({n},), got {a.shape}")
    if len(np.unique(a)) != n:
        raise ValueError("ids: must be unique")
    return a.astype(np.int64)


def _threads(threads) -> int:
    if isinstance(threads, bool) or not isinstance(threads, (int, np.integer)) or threads < 0:
        raise ValueError(f"threads: must be an integer >= 0 (0: all cores), got {threads!r}")
    return int(threads)


def _option_value(name: str, value):
    """A scheme option checked against the type of its default."""
    default = SCHEME_DEFAULTS[name]
    if isinstance(default, str):
        if value not in SCHEME_CHOICES[name]:
            raise ValueError(f"{name}: must be one of {SCHEME_CHOICES[name]}, got {value!r}")
        return value
    if isinstance(default, bool):
        if not isinstance(value, (bool, np.bool_)):
            raise ValueError(f"{name}: must be True or False, got {value!r}")
        return bool(value)
    if isinstance(default, int):
        if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, np.integer)):
            raise ValueError(f"{name}: must be an integer, got {value!r}")
        if value < 0:
            raise ValueError(f"{name}: must be >= 0, got {value}")
        return int(value)
    try:
        return float(value)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{name}: must be a number, got {value!r}") from exc


def _origin(origin, dim: int) -> np.ndarray:
    """Lower corner of the periodic box: a scalar or ``dim`` finite numbers (default 0)."""
    if origin is None:
        return np.zeros(dim)
    o = np.asarray(origin, dtype=np.float64)
    if o.ndim == 0:
        o = np.full(dim, float(o))
    if o.shape != (dim,):
        raise ValueError(f"origin: needs a scalar or {dim} numbers, got shape {o.shape}")
    if not np.isfinite(o).all():
        raise ValueError(f"origin: must be finite, got {o.tolist()}")
    return o


def _check_inside(pos: np.ndarray, origin: np.ndarray, box: np.ndarray) -> None:
    """Every particle in ``[origin, origin + box)``; the error quotes the caller's coordinates."""
    outside = (pos < origin) | (pos >= origin + box)
    if outside.any():
        i, a = np.argwhere(outside)[0]
        raise ValueError(
            f"pos: point {i} lies outside the periodic box: coordinate {a} = {pos[i, a]} is "
            f"not in [{origin[a]}, {origin[a] + box[a]})"
        )
