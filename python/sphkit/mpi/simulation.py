"""``sphkit.mpi.Simulation``: the SPH solver of :class:`sphkit.Simulation` decomposed over MPI
ranks, the same answer bit for bit on any number of ranks.

Each rank owns the particles of a contiguous range of Morton keys (:mod:`.decompose`) and
computes only those; before each loop it imports halo copies of the other ranks' particles
that its particles' supports reach (:mod:`.exchange`). The Rust core's domain passes sum every
particle's neighbours in the order of their global ids, halo copies carry their owners' exact
coordinates, and the only sum across ranks that steers the run (the mean u of the energy
criterion) is exact (:mod:`.reduce`): so a particle's bits do not depend on the ranks.
Individual time steps decide every bin from integers and per-particle values
(:mod:`.blocks`), so they keep that property.
"""

from __future__ import annotations

import time as _time
from contextlib import contextmanager

import numpy as np
from mpi4py import MPI

from .. import _core
from .._validate import as_boxsize, as_points, per_particle
from ..sim.simulation import (
    SCHEME_DEFAULTS,
    _check_inside,
    _core_options,
    _origin,
    scheme_options,
)
from . import decompose, exchange
from .blocks import BLOCK_FIELDS, BlockSteps, Segment, time_bins
from .involved import Involved
from .reduce import exact_sum

#: Halo reach of the density loop, in units of the largest support of a rank's particles
#: (the loop searches 1.06 supports; a particle whose h grows further makes the halo grow).
DENSITY_MARGIN = 1.3

#: Wall-clock seconds of this rank, by part of the step: exchanges (halo, migration, the
#: decomposition's reductions), the two passes, and the rest (kicks, drift, time step).
TIMERS = ("exchange", "density", "force", "step")

#: The serial core's state arrays (``sphkit.Simulation._core.state()``) and the fields here.
CORE_FIELDS = {
    "pos": "pos",
    "vel": "vel",
    "acc": "acc",
    "mass": "mass",
    "u": "u",
    "h": "h",
    "alpha": "alpha",
    "rho": "rho",
    "omega": "omega",
    "div_v": "div_v",
    "curl_v": "curl_v",
    "dudt": "dudt",
    "dalpha": "dalpha",
    "dedt": "dedt",
    "v_sig": "v_sig",
    "smoothed_energy": "energy",
    "smoothed_correction": "correction",
    "neighbours": "neighbours",
    "pressure": "pressure",
    "sound": "sound",
}


class Simulation(BlockSteps):
    """An SPH simulation decomposed over the ranks of ``comm``; the arguments of
    :class:`sphkit.Simulation` (every rank passes the same initial state) plus ``comm``.

    The scheme options and their defaults are the serial ones: individual time steps with
    total-energy kicks (:mod:`.blocks`), or global steps with either kick and the corrector
    iterations, or internal-energy block steps with their shared hot bin. ``fields()`` and
    ``diagnostics()`` gather to every rank.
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
        comm=None,
        **scheme,
    ):
        self.comm = MPI.COMM_WORLD if comm is None else comm
        pos = as_points(pos, "pos")
        n, dim = pos.shape
        _, self.scheme = scheme_options(kernel, scheme)
        self._opts = _core_options(self.scheme)
        _core.check_scheme(self._opts)
        self.dim, self.kernel = dim, kernel
        self.boxsize = as_boxsize(boxsize, dim)
        self.origin = _origin(origin, dim)
        vel = np.zeros_like(pos) if vel is None else as_points(vel, "vel", dim=dim)
        if vel.shape != pos.shape:
            raise ValueError(f"vel: must have the shape of pos {pos.shape}, got {vel.shape}")
        if self.boxsize is not None:
            _check_inside(pos, self.origin, np.asarray(self.boxsize))
        mass = per_particle(mass, n, "mass")
        u = per_particle(u, n, "u", allow_zero=True)
        if h is None:
            unit = (2.0, np.pi, 4.0 / 3.0 * np.pi)[dim - 1]
            k = int(round(unit * self.scheme["eta"] ** dim))
            h = _core.smoothing_length_knn(
                np.ascontiguousarray(pos - self.origin), min(k, n), self.boxsize, 0
            )
        h = per_particle(h, n, "h")
        self.ids = np.arange(n, dtype=np.int64) if ids is None else np.asarray(ids, np.int64)
        self.n = n
        self.time, self.steps, self.updates = 0.0, 0, 0
        self._edges = None
        self._log = []
        self._reset_counters()
        self._key_lo, self._key_length = self._key_box(pos - self.origin)
        mine = self._destinations(pos - self.origin, np.ones(n, np.int64)) == self.comm.rank
        zero = np.zeros(n)
        every = {
            "pos": np.ascontiguousarray(pos - self.origin),
            "vel": np.array(vel, dtype=np.float64),
            "acc": np.zeros_like(pos),
            "id": np.arange(n, dtype=np.uint32),
            "mass": mass,
            "u": u.copy(),
            "h": h.copy(),
            "alpha": np.full(n, self._alpha0()),
            **{k: zero.copy() for k in ("dudt", "dedt", "dalpha", "div_v", "curl_v", "rho")},
            "omega": zero.copy(),
            **{k: zero.copy() for k in ("energy", "correction", "v_sig", "pressure", "sound")},
            "neighbours": np.zeros(n, np.uint32),
        }
        self.f = exchange.subset(every, np.flatnonzero(mine))
        self._evaluate(self.f["vel"], self.f["u"], 0.0)
        self.dt = self._timestep()
        self._log.append(self._diagnostics())
        self._segment = None
        if self._individual:
            self._init_blocks()

    @classmethod
    def from_serial(cls, sim, comm=None) -> Simulation:
        """The decomposed continuation of a serial :class:`sphkit.Simulation` (e.g. one read
        from a restart file, or a problem's set-up): every per-particle array and counter
        carried over bit for bit, so the run continues as the serial one would with
        ``ordered_sums``."""
        self = cls._settings_of(sim, comm)
        comm = self.comm
        self.ids = np.asarray(sim.ids, dtype=np.int64)
        st = sim._core.state()
        order = np.argsort(st["id"], kind="stable")
        take = {k: np.asarray(st[k])[order] for k in CORE_FIELDS}
        every = {CORE_FIELDS[k]: v for k, v in take.items()}
        every["id"] = np.asarray(st["id"])[order].astype(np.uint32)
        every.update(_blocks_of(st, order, self.dim))
        self.n = len(order)
        self._adopt(st)
        self._key_lo, self._key_length = self._key_box(every["pos"])
        cost = np.maximum(every["neighbours"].astype(np.int64), 1)
        mine = self._destinations(every["pos"], cost) == comm.rank
        self.f = exchange.subset(every, np.flatnonzero(mine))
        if self._individual:
            self._init_blocks()
        self._timestep()  # each particle's own step, for bin_histogram (dt comes from the state)
        return self

    @classmethod
    def from_part(cls, local, global_id, comm=None) -> Simulation:
        """The decomposed continuation of a restart file in parts
        (:func:`sphkit.io.restart.read_restart_part`): ``local`` is the serial simulation of
        this rank's particles, ``global_id`` their ids in the whole run (in ``local``'s caller
        order). Nothing is gathered but every particle's caller id; the particles move to
        their ranks in the first step, and the run continues bit for bit."""
        self = cls._settings_of(local, comm)
        gid = np.asarray(global_id, dtype=np.int64)
        pairs = self.comm.allgather((gid, np.asarray(local.ids, dtype=np.int64)))
        self.n = sum(len(g) for g, _ in pairs)
        self.ids = np.empty(self.n, dtype=np.int64)
        for g, ids in pairs:
            self.ids[g] = ids
        st = local._core.state()
        order = np.argsort(st["id"], kind="stable")
        self.f = {CORE_FIELDS[k]: np.asarray(st[k])[order] for k in CORE_FIELDS}
        self.f["id"] = gid.astype(np.uint32)
        self.f.update(_blocks_of(st, order, self.dim))
        self._adopt(st)
        if self.boxsize is None:  # the particles' extent over every rank
            self._key_lo, self._key_length = self._key_box_global()
        else:
            self._key_lo, self._key_length = self._key_box(self.f["pos"])
        if self._individual:
            self._init_blocks()
        self._timestep()
        return self

    @classmethod
    def _settings_of(cls, sim, comm) -> Simulation:
        """A new decomposed simulation with the settings of the serial ``sim`` (no particles
        yet)."""
        self = cls.__new__(cls)
        self.comm = MPI.COMM_WORLD if comm is None else comm
        self.dim, self.kernel = sim.dim, sim.kernel
        self.scheme = {**SCHEME_DEFAULTS, **sim.scheme}
        self._opts = _core_options(
            {k: v for k, v in self.scheme.items() if k in SCHEME_DEFAULTS and k != "ordered_sums"}
        )
        self.boxsize, self.origin = sim.boxsize, np.asarray(sim.origin, dtype=np.float64)
        return self

    def _adopt(self, st) -> None:
        """Time, counters and the diagnostics log of a core state."""
        self.time, self.dt = float(st["time"]), float(st["dt"])
        self.steps, self.updates = int(st["steps"]), int(st["updates"])
        self._log = [
            {
                "time": float(st["log_time"][i]),
                "mass": float(st["log_mass"][i]),
                "momentum": np.asarray(st["log_momentum"][i], dtype=np.float64),
                "kinetic": float(st["log_kinetic"][i]),
                "internal": float(st["log_internal"][i]),
            }
            for i in range(len(st["log_time"]))
        ]
        self._reset_counters()
        self._edges = None
        self._segment = None
        seg = np.asarray(st["blocks_segment"], dtype=np.float64)
        running = bool(st["blocks_running"])
        if self._individual and (running or seg[1] > seg[0]):  # a segment began
            u_hot = seg[4] if len(seg) > 4 else np.inf
            ti_now = int(st["blocks_ti_now"])
            self._segment = Segment(seg[0], seg[1], ti_now, running, seg[2], u_hot)

    @property
    def _individual(self) -> bool:
        return self.scheme["timesteps"] == "individual"

    def _reset_counters(self) -> None:
        #: Particles this rank received from others: by migration, and as halo copies (of the
        #: force pass; ``halo_density``: of the density pass, repeats included).
        self.migrated, self.halo_copies, self.halo_density = 0, 0, 0
        self.timing = dict.fromkeys(TIMERS, 0.0)

    def state(self) -> dict:
        """The whole state in the serial core's layout (``sphkit.Simulation._core.state()``),
        gathered to every rank (collective): what restart files and snapshots hold."""
        return self._state_of(self._gathered())

    def _state_of(self, every: dict) -> dict:
        """The core's state of the particles `every` (fields sorted by id, so that their caller
        slots are 0, 1, ...)."""
        st = {core: every[ours] for core, ours in CORE_FIELDS.items()}
        st["id"] = np.arange(len(every["id"]), dtype=np.uint32)
        log = self._log
        st.update(
            time=self.time,
            dt=self.dt,
            steps=self.steps,
            updates=self.updates,
            log_time=np.array([r["time"] for r in log]),
            log_mass=np.array([r["mass"] for r in log]),
            log_kinetic=np.array([r["kinetic"] for r in log]),
            log_internal=np.array([r["internal"] for r in log]),
            log_momentum=np.array([r["momentum"] for r in log]).reshape(-1, 3),
            timing=np.zeros(4),
        )
        seg = getattr(self, "_segment", None)
        if seg is None:  # no segment yet: no block arrays (as the serial state)
            st.update(
                blocks_ti_begin=np.zeros(0, np.uint64),
                blocks_ti_end=np.zeros(0, np.uint64),
                blocks_bin=np.zeros(0, np.uint8),
                blocks_vel_pred=np.zeros((0, self.dim)),
                blocks_u_pred=np.zeros(0),
                blocks_segment=np.array([0.0, 0.0, 0.0, 0.0, np.inf]),
                blocks_ti_now=0,
                blocks_running=False,
            )
            return st
        for core, ours in BLOCK_FIELDS.items():
            st[core] = every[ours]
        # t0, t1, u_floor, the serial tree's volume (0: its first sub-step rebuilds), u_hot
        st["blocks_segment"] = np.array([seg.t0, seg.t1, seg.u_floor, 0.0, seg.u_hot])
        st["blocks_ti_now"] = seg.ti_now
        st["blocks_running"] = seg.running
        return st

    def _gathered(self) -> dict:
        """Every rank's particles on every rank, in the order of their ids (collective)."""
        every = exchange.concat(self.comm.allgather(self.f), self.f)
        order = np.argsort(every["id"], kind="stable")
        return {k: v[order] for k, v in every.items()}

    def serial_view(self):
        """A serial :class:`sphkit.Simulation` holding this run's state bit for bit (gathered
        on every rank; collective), for the snapshot and restart writers."""
        return self._serial_of(self._gathered())

    def local_view(self):
        """A serial :class:`sphkit.Simulation` of this rank's particles only (in the order of
        their ids, their values bit for bit; not collective), for the writers of snapshot and
        restart parts."""
        order = np.argsort(self.f["id"], kind="stable")
        return self._serial_of({k: v[order] for k, v in self.f.items()})

    def _serial_of(self, every: dict):
        """The serial simulation of the particles ``every`` (fields sorted by id)."""
        from ..sim.simulation import Simulation as Serial

        scheme = {**self.scheme, "ordered_sums": True}
        ids = self.ids[every["id"]]
        st = self._state_of(every)
        return Serial._restore(st, self.dim, self.kernel, scheme, self.boxsize, self.origin, ids)

    @property
    def _core(self):
        """The interface ``sphkit run`` drives (the serial simulation's core's): this object."""
        return self

    def bin_histogram(self) -> np.ndarray:
        """Particles per time bin if each took its own step (the serial core's
        ``bin_histogram``: bin 0 the longest step, on the ladder of the global step), summed
        over the ranks (collective)."""
        dts = self._dts
        lo = self.comm.allreduce(float(dts.min()) if len(dts) else np.inf, op=MPI.MIN)
        hi = self.comm.allreduce(float(dts.max()) if len(dts) else 0.0, op=MPI.MAX)
        levels = int(time_bins(np.array([lo]), max(hi, lo))[0])
        top = lo * 2.0**levels
        bins = np.minimum(time_bins(dts, top), levels)
        local = np.bincount(bins, minlength=levels + 1).astype(np.int64)
        return _allreduce(self.comm, local, MPI.SUM)

    def last_diagnostics(self):
        """``(time, mass, momentum, kinetic, internal)`` after the last step."""
        r = self._log[-1]
        momentum = [float(m) for m in r["momentum"]]
        return r["time"], r["mass"], momentum, r["kinetic"], r["internal"]

    # -- set-up helpers ------------------------------------------------------------------
    def _alpha0(self) -> float:
        s = self.scheme
        return s["alpha_max"] if s["switch"] == "constant" else s["alpha_min"]

    def _key_box(self, pos):
        """The box the Morton keys span: the periodic box, or the particles' extent grown by
        half (open boundaries; keys outside are clipped to its faces)."""
        if self.boxsize is not None:
            return np.zeros(self.dim), np.asarray(self.boxsize, dtype=np.float64)
        return _padded(pos.min(axis=0), pos.max(axis=0))

    def _destinations(self, pos, cost) -> np.ndarray:
        """The rank of each particle: its key's bin in the (re-)split of the global cost."""
        if self.comm.size == 1:
            return np.zeros(len(pos), dtype=np.int64)
        keys = decompose.morton_keys(pos, self._key_lo, self._key_length)
        bins = decompose.prefix(keys, self.dim)
        hist = cost_histogram(self.comm, bins, cost)
        if self._edges is None or decompose.imbalance(hist, self._edges) > decompose.IMBALANCE:
            self._edges = decompose.split(hist, self.comm.size)
        return decompose.owners(bins, self._edges)

    # -- the step --------------------------------------------------------------------------
    def _boxes(self, reach_local: float, pos: np.ndarray):
        """Every rank's box of the points ``pos`` (its particles computed now) and reach."""
        if len(pos):
            box = (pos.min(axis=0), pos.max(axis=0))
        else:
            box = (np.full(self.dim, np.inf), np.full(self.dim, -np.inf))
        gathered = self.comm.allgather((box, reach_local))
        return [b for b, _ in gathered], np.array([r for _, r in gathered])

    def _density_margin(self) -> float:
        h = self.f["h"]
        return DENSITY_MARGIN * (float(h.max()) if len(h) else 0.0)

    @property
    def _support(self) -> float:
        """The kernel's support in units of h (3 for the Gaussian, else 1)."""
        return float(_core.kernel_info(self.kernel, self.dim)[0])

    def _all_or(self, computed) -> np.ndarray:
        """``computed``, or every owned particle where it is None."""
        return np.ones(len(self.f["mass"]), dtype=bool) if computed is None else computed

    def _evaluate(self, vel, u, since, computed=None, blocks=None, now=None):
        """Densities and forces of the owned particles ``computed`` (all: None) at the current
        positions, with the (predicted) velocities and energies ``vel`` and ``u``, ``since``
        each one's last evaluation. With ``blocks`` (individual steps: every owned particle's
        ``bin``, ``evaluated`` flag and, with total-energy kicks, ``last`` step start; ``now``
        the time; with the hot bin, ``hot`` flags), the limiter and the exchange too: returns
        the owned particles' deepest neighbour bins, requested bins and the flags of the hot
        bin's particles and their neighbours (None without a hot bin)."""
        f, comm = self.f, self.comm
        n_own = len(f["mass"])
        computed = self._all_or(computed)
        where = f["pos"][computed]
        h_computed = f["h"][computed]
        sent = dict(f, vel=vel, u=u, since=np.broadcast_to(since, (n_own,)))
        names = ("pos", "mass", "id", "vel", "u")
        margin = DENSITY_MARGIN * (float(h_computed.max()) if len(h_computed) else 0.0)
        # each computed particle's reach: the loop searches 1.06 supports from its last h
        reach_own = DENSITY_MARGIN * self._support * f["h"]
        while True:
            boxes, reach = self._boxes(margin, where)
            with self._clock("exchange"):
                halo = exchange.halo(
                    comm, {k: sent[k] for k in names}, boxes, reach, boxsize=self.boxsize
                )
            self.halo_density += len(halo["mass"])
            n_halo = len(halo["mass"])
            zero = np.zeros(n_halo)
            halo.update(h=np.ones(n_halo), alpha=zero, div_v=zero, since=zero)
            part = Involved.select(
                self.dim,
                f["pos"],
                halo["pos"],
                computed,
                np.concatenate([reach_own, zero]),
                boxsize=self.boxsize,
            )
            local = part.local(sent, halo, names + ("h", "alpha", "div_v", "since"))
            with self._clock("density"):
                d = _core.domain_density(self.dim, self.kernel, self._opts, self.boxsize, local)
            done = part.of_computed(d["searched"])
            searched = float(done.max()) if len(done) else 0.0
            short_here = bool((done > reach_own[computed]).any())
            short = comm.allreduce(searched > margin or short_here, op=MPI.LOR)
            if not short:
                break
            margin = max(margin, DENSITY_MARGIN * searched)
            margin = comm.allreduce(margin, op=MPI.MAX)
            reach_own = reach_own.copy()
            reach_own[computed] = np.maximum(reach_own[computed], DENSITY_MARGIN * done)
        for k in ("h", "rho", "omega", "div_v", "curl_v", "neighbours", "energy", "correction"):
            f[k] = part.merged(f[k], d[k])
        f["alpha"] = part.merged(f["alpha"], d["alpha"])
        return self._forces(vel, u, computed, blocks, now)

    def _forces(self, vel, u, computed=None, blocks=None, now=None):
        """The force pass of :meth:`_evaluate` alone (the densities as they are): for the
        corrector iterations, and after the density pass."""
        f, comm = self.f, self.comm
        n_own = len(f["mass"])
        computed = self._all_or(computed)
        where = f["pos"][computed]
        h_computed = f["h"][computed]
        support = float(h_computed.max()) if len(h_computed) else 0.0
        boxes, reach = self._boxes(support, where)
        names = ("pos", "mass", "id", "vel", "u", "h", "rho", "omega", "energy", "correction")
        names = names + ("alpha", "div_v", "curl_v")
        f_pred = dict(f, vel=vel, u=u)
        sent = {k: f_pred[k] for k in names}
        if blocks is not None:
            sent.update(blocks, owner=np.full(n_own, comm.rank, dtype=np.int64))
            names = names + tuple(blocks)
        with self._clock("exchange"):
            halo = exchange.halo(
                comm, sent, boxes, reach, own_reach=f_pred["h"], boxsize=self.boxsize
            )
        self.halo_copies += len(halo["mass"])
        # pairs with r < max(H_i, H_j), H the supports
        supports = self._support * np.concatenate([f["h"], halo["h"]])
        part = Involved.select(
            self.dim, f["pos"], halo["pos"], computed, supports, supports, self.boxsize
        )
        local = part.local(sent, halo, names)
        with self._clock("force"):
            out = _core.domain_forces(
                self.dim, self.kernel, self._opts, self.boxsize, local, now=now
            )
        f["acc"] = part.merged(f["acc"], out["acc"].reshape(-1, self.dim))
        for k in ("dudt", "dedt", "v_sig", "dalpha"):
            f[k] = part.merged(f[k], out[k])
        # every particle's pressure and sound speed, from its (predicted) rho and u
        if part.sel is None:
            for k in ("pressure", "sound"):
                f[k] = out[k][:n_own].copy()
        else:
            eos = {"rho": f["rho"], "u": np.ascontiguousarray(u)}
            eos.update(energy=f["energy"], correction=f["correction"])
            f["pressure"], f["sound"] = _core.domain_eos(self._opts, eos)
        if blocks is None:
            return None
        if self.scheme["total_energy"]:
            self._book_exchange(out, halo, part, n_own)
        need = self._requests_home(part.domain(out["need"]), halo, n_own)
        shared = None
        if "hot" in blocks:  # the hot bin's particles and their neighbours
            adjacent = part.domain(out["adjacent"])
            shared = blocks["hot"] | self._flags_home(adjacent, halo, n_own)
        return part.domain(out["deepest"])[:n_own].astype(np.int64), need, shared

    def _kick_fields(self, **extra) -> dict:
        """What the core's kicks read: v, u, alpha and their rates (plus ``extra``)."""
        f = self.f
        return {
            "vel": np.ascontiguousarray(f["vel"]).ravel(),
            "u": f["u"],
            "alpha": f["alpha"],
            "acc": np.ascontiguousarray(f["acc"]).ravel(),
            "dudt": f["dudt"],
            "dalpha": f["dalpha"],
            **extra,
        }

    def _kicked(self, vel, u, alpha) -> None:
        self.f["vel"], self.f["u"], self.f["alpha"] = vel.reshape(-1, self.dim), u, alpha

    def _kick(self, half: float) -> None:
        fields = self._kick_fields(dedt=self.f["dedt"])
        self._kicked(*_core.domain_kick(self.dim, self._opts, fields, half))

    def _mean_u(self) -> float:
        """The mass-weighted mean u over every rank (exact sums, as the serial code's with
        ``ordered_sums``)."""
        f = self.f
        return exact_sum(self.comm, f["mass"] * f["u"]) / exact_sum(self.comm, f["mass"])

    def _energy_floor(self) -> float:
        return self.scheme["energy_floor"] * self._mean_u()

    def _own_timesteps(self, u_floor: float, which=slice(None)) -> np.ndarray:
        """The own time steps of the particles ``which`` (all: every particle)."""
        f = self.f
        fields = {
            "h": f["h"][which],
            "v_sig": f["v_sig"][which],
            "acc": np.ascontiguousarray(f["acc"][which]).ravel(),
            "u": f["u"][which],
            "dudt": f["dudt"][which],
        }
        return _core.domain_timesteps(self.dim, self._opts, fields, u_floor)

    def _timestep(self) -> float:
        dts = self._own_timesteps(self._energy_floor())
        self._dts = dts
        dt = self.comm.allreduce(float(dts.min()) if len(dts) else np.inf, op=MPI.MIN)
        if not (np.isfinite(dt) and dt > 1e-300):
            raise RuntimeError(f"time step {dt} too small at t = {self.time}")
        return dt

    @contextmanager
    def _clock(self, name: str):
        t0 = _time.perf_counter()
        try:
            yield
        finally:
            self.timing[name] += _time.perf_counter() - t0

    def step(self, dt_max: float = np.inf) -> None:
        """One kick-drift-kick step of length ``min(dt, dt_max)``, or with individual time
        steps one sub-step (the serial step)."""
        with self._clock("step"):
            if self._individual:
                self._block_step(dt_max)
            else:
                self._step(dt_max)

    def _step(self, dt_max: float) -> None:
        dt = min(self.dt, float(dt_max))
        half = 0.5 * dt
        self._kick(half)
        f = self.f
        pos = _core.domain_drift(
            self.dim,
            np.ascontiguousarray(f["pos"]).ravel(),
            np.ascontiguousarray(f["vel"]).ravel(),
            dt,
            self.boxsize,
        )
        f["pos"] = pos.reshape(-1, self.dim)
        self._migrate()
        f = self.f
        vel_pred = f["vel"] + half * f["acc"]
        u_pred = f["u"] + half * f["dudt"]
        self._evaluate(vel_pred, u_pred, dt)
        v_half, u_half, alpha_half = f["vel"].copy(), f["u"].copy(), f["alpha"].copy()
        self._kick(half)
        # the serial corrector: forces again with the corrected v, u while the prediction was
        # off by more than corrector_tol (the error a maximum over the ranks: exact)
        for _ in range(self.scheme["corrector_iterations"]):
            if self._prediction_error(vel_pred, u_pred) <= self.scheme["corrector_tol"]:
                break
            vel_pred, u_pred = self.f["vel"].copy(), self.f["u"].copy()
            back = (v_half.copy(), u_half.copy(), alpha_half.copy())
            self.f["vel"], self.f["u"], self.f["alpha"] = back
            self._forces(vel_pred, u_pred)
            self._kick(half)
        self.time += dt
        self.steps += 1
        self.updates += self.n
        self.dt = self._timestep()
        self._log.append(self._diagnostics())

    def _prediction_error(self, vel_pred, u_pred) -> float:
        """The serial ``prediction_error``: ``max(|v - v_pred| / v_sig,max, |u - u_pred| / u)``
        over every particle (maxima over the ranks)."""
        f = self.f
        vs = float(f["v_sig"].max()) if len(f["v_sig"]) else 0.0
        vmax = max(self.comm.allreduce(vs, op=MPI.MAX), 1e-300)
        dv = np.sqrt(((f["vel"] - vel_pred) ** 2).sum(axis=1)) / vmax
        du = np.abs(f["u"] - u_pred) / np.maximum(np.abs(f["u"]), 1e-300)
        local = float(np.maximum(dv, du).max()) if len(du) else 0.0
        return self.comm.allreduce(local, op=MPI.MAX)

    def _migrate(self) -> None:
        """Particles that left this rank's key range to their new owners (collective)."""
        f = self.f
        cost = np.maximum(f["neighbours"].astype(np.int64), 1)
        if self.boxsize is None and self.comm.size > 1:
            self._update_key_box()
        with self._clock("exchange"):
            dest = self._destinations(f["pos"], cost)
            self.migrated += int(np.count_nonzero(dest != self.comm.rank))
            self.f = exchange.migrate(self.comm, f, dest)

    def _update_key_box(self) -> None:
        """Open boundaries: keep the keys' box while every particle stays inside it (so keys
        and the split stay put); once one leaves, a new box and a new split."""
        pos = self.f["pos"]
        outside = bool(
            len(pos)
            and (np.any(pos < self._key_lo) or np.any(pos >= self._key_lo + self._key_length))
        )
        if self.comm.allreduce(outside, op=MPI.LOR):
            self._key_lo, self._key_length = self._key_box_global()
            self._edges = None

    def _key_box_global(self):
        pos = self.f["pos"]
        lo = pos.min(axis=0) if len(pos) else np.full(self.dim, np.inf)
        hi = pos.max(axis=0) if len(pos) else np.full(self.dim, -np.inf)
        return _padded(_allreduce(self.comm, lo, MPI.MIN), _allreduce(self.comm, hi, MPI.MAX))

    def advance_to(self, t_end: float, max_steps: int = 10**9) -> int:
        """Advance to ``t_end`` as the serial ``advance_to`` does (no sliver of a last step;
        individual steps: segments that end there)."""
        if self._individual:
            with self._clock("step"):
                return self._advance_to_blocks(float(t_end), max_steps)
        taken = 0
        while self.time < t_end and taken < max_steps:
            remaining = t_end - self.time
            dt_max = 0.5 * remaining if self.dt < remaining < 1.5 * self.dt else remaining
            self.step(dt_max)
            if t_end - self.time < 1e-12 * max(abs(t_end), 1.0):
                self.time = t_end
            taken += 1
        return taken

    def run(self, t_end: float, max_steps: int = 10**9) -> None:
        """Advance to ``t_end``."""
        t_end = float(t_end)
        if not np.isfinite(t_end) or t_end < self.time:
            raise ValueError(f"t_end: must be finite and >= the current time {self.time}")
        self.advance_to(t_end, max_steps)

    # -- output ------------------------------------------------------------------------------
    def _diagnostics(self, vel=None, internal=None) -> dict:
        """Mass, momentum and energies summed over the ranks, from the velocities ``vel`` and
        the internal energies ``internal`` (m u) of the particles (default: their own)."""
        f = self.f
        m = f["mass"]
        vel = f["vel"] if vel is None else vel
        internal = m * f["u"] if internal is None else internal
        # (einsum: numpy's reductions over a particle's few components are slow, and matmul
        # would start BLAS threads that compete with the other ranks for the cores)
        v2 = np.einsum("ij,ij->i", vel, vel)
        local = np.concatenate(
            [
                [m.sum()],
                np.einsum("i,ij->j", m, vel),
                [0.5 * np.einsum("i,i->", m, v2), internal.sum()],
            ]
        )
        total = self.comm.allreduce(local, op=MPI.SUM)
        d = self.dim
        mom = np.zeros(3)
        mom[:d] = total[1 : 1 + d]
        return {
            "time": float(self.time),
            "mass": float(total[0]),
            "momentum": mom,
            "kinetic": float(total[1 + d]),
            "internal": float(total[2 + d]),
        }

    def diagnostics(self) -> dict:
        """Conserved quantities after every step (sums over ranks, for diagnostics only)."""
        keys = ("time", "mass", "momentum", "kinetic", "internal")
        out = {k: np.array([row[k] for row in self._log]) for k in keys}
        out["total"] = out["kinetic"] + out["internal"]
        return out

    def fields(self) -> dict:
        """Every particle's fields in the caller's order, gathered to every rank (``pos`` in
        the caller's frame)."""
        out = self._gathered()
        for k in BLOCK_FIELDS.values():
            out.pop(k, None)
        out["pos"] = out["pos"] + self.origin
        out["P"], out["cs"] = out.pop("pressure"), out.pop("sound")
        return out


def cost_histogram(comm, bins, cost) -> np.ndarray:
    """The global cost per key bin: each rank's, summed as integers."""
    # float64 sums of integers below 2^53 are exact
    local = np.bincount(bins, weights=cost, minlength=2**decompose.HIST_BITS).astype(np.int64)
    return _allreduce(comm, local, MPI.SUM)


def _blocks_of(st: dict, order: np.ndarray, dim: int) -> dict:
    """The block arrays of a core state (in the order ``order``), where it has them."""
    if len(st["blocks_bin"]) != len(st["mass"]):
        return {}
    out = {ours: np.asarray(st[core])[order] for core, ours in BLOCK_FIELDS.items()}
    out["vel_pred"] = out["vel_pred"].reshape(-1, dim)
    return out


def _padded(lo: np.ndarray, hi: np.ndarray):
    """``(lo, length)`` of the extent ``[lo, hi]`` grown by half its size on each side."""
    pad = 0.5 * np.maximum(hi - lo, 1e-300)
    return lo - pad, (hi - lo) + 2 * pad


def _allreduce(comm, x: np.ndarray, op) -> np.ndarray:
    """Element-wise reduction of a numpy array over the ranks (buffer-based)."""
    x = np.ascontiguousarray(x)
    out = np.empty_like(x)
    comm.Allreduce(x, out, op=op)
    return out
