"""Individual (block) time steps on ranks: the serial scheduler of
``crates/sphkit-core/src/integrate/blocks.rs`` (time bins on an integer time line of ``TICKS``
per segment, the Saitoh & Makino 2009 limiter, the Durier & Dalla Vecchia 2012 wake-up, the
total-energy kicks' pairwise exchange) with each rank scheduling its own particles.

Everything that decides a bin is an integer (ticks, bins, requests) or a per-particle float
computed by the serial code's own functions (the domain passes, ``domain_kick_each``,
``domain_drift_blocks``); what crosses ranks is a minimum or maximum of integers, the limiter's
requests (the largest wins, in any order) and the exchange's energies for sleeping halo
particles, which the owner adds in the order of (receiver id, giver id), as the serial code does
with ``ordered_sums``. So a particle's bits do not depend on the number of ranks.
"""

from __future__ import annotations

import numpy as np
from mpi4py import MPI

from .. import _core
from . import exchange
from .involved import Involved

#: Ticks of a segment (the serial ``TICKS``): bins 0 ..= ``MAX_DEPTH``.
MAX_DEPTH = 40
TICKS = 1 << MAX_DEPTH
#: Neighbours' bins differ by at most this much (the serial ``SPREAD``).
SPREAD = 2
#: The deepest bin ``time_bin`` returns (the serial ``MAX_BIN``).
MAX_BIN = 56

#: Sub-steps with at least 1 in this many particles active (and each segment's first) move
#: the particles to their owners.
MIGRATE_SHARE = 8

#: The core state's block arrays and the fields of a rank's particles that hold them.
BLOCK_FIELDS = {
    "blocks_ti_begin": "ti_begin",
    "blocks_ti_end": "ti_end",
    "blocks_bin": "bin",
    "blocks_vel_pred": "vel_pred",
    "blocks_u_pred": "u_pred",
}


def time_bins(dt: np.ndarray, top: float, deepest: int = MAX_BIN) -> np.ndarray:
    """The serial ``time_bin``: the smallest k with ``top / 2^k <= dt`` (at most ``deepest``)."""
    k = np.zeros(len(dt), dtype=np.int64)
    step = np.full(len(dt), float(top))
    while True:
        longer = (step > dt) & (k < deepest)
        if not longer.any():
            return k
        step[longer] *= 0.5
        k[longer] += 1


def ticks_of(bins) -> np.ndarray:
    """Ticks of a step in each bin."""
    return np.right_shift(np.uint64(TICKS), np.asarray(bins, dtype=np.uint64))


class Segment:
    """The scheduler's state shared by every rank (the serial ``Blocks`` less its arrays)."""

    def __init__(self, t0=0.0, t1=0.0, ti_now=0, running=False, u_floor=0.0, u_hot=np.inf):
        self.t0, self.t1 = float(t0), float(t1)
        self.ti_now, self.running, self.u_floor = int(ti_now), bool(running), float(u_floor)
        #: ``hot_bin_factor`` times the mean u at the segment's start: hotter particles share
        #: one bin (infinite: none)
        self.u_hot = float(u_hot)

    def time_of(self, ti):
        """Time of ticks ``ti`` (the serial ``time_of``)."""
        ti = np.asarray(ti, dtype=np.uint64)
        t = self.t0 + (self.t1 - self.t0) * (ti.astype(np.float64) / float(TICKS))
        return np.where(ti == np.uint64(TICKS), self.t1, t)

    def step_length(self, f: dict, which=slice(None)) -> np.ndarray:
        """The current step of the particles ``which`` (all: every particle)."""
        return self.time_of(f["ti_end"][which]) - self.time_of(f["ti_begin"][which])


class BlockSteps:
    """The individual time steps of :class:`sphkit.mpi.Simulation` (a mixin: it uses the
    simulation's fields ``f``, its passes and its communicator)."""

    # -- state -------------------------------------------------------------------------------
    def _fresh_blocks(self) -> dict:
        """Block arrays of synchronised particles: bin 0, no step yet, predictions = state."""
        f, n = self.f, len(self.f["mass"])
        return {
            "ti_begin": np.zeros(n, np.uint64),
            "ti_end": np.zeros(n, np.uint64),
            "bin": np.zeros(n, np.uint8),
            "vel_pred": np.array(f["vel"], dtype=np.float64),
            "u_pred": np.array(f["u"], dtype=np.float64),
        }

    def _init_blocks(self) -> None:
        """Block arrays for a state that has none (before the first segment)."""
        for k, v in self._fresh_blocks().items():
            self.f.setdefault(k, v)

    def _global_min_ticks(self) -> int:
        ends = self.f["ti_end"]
        local = int(ends.min()) if len(ends) else TICKS
        return int(self.comm.allreduce(local, op=MPI.MIN))

    def bin_counts(self) -> np.ndarray:
        """Particles per time bin of the current (or last) segment, over every rank; empty
        before the first segment (the serial ``bin_counts``; collective)."""
        if self._segment is None:
            return np.zeros(0, dtype=np.uint64)
        bins = self.f["bin"]
        deepest = self.comm.allreduce(int(bins.max()) if len(bins) else 0, op=MPI.MAX)
        local = np.bincount(bins, minlength=deepest + 1).astype(np.int64)
        out = np.empty_like(local)
        self.comm.Allreduce(local, out, op=MPI.SUM)
        return out.astype(np.uint64)

    # -- driving -----------------------------------------------------------------------------
    def _block_step(self, dt_max: float) -> None:
        """One sub-step (the serial ``step`` with individual steps): a new segment reaches
        ``dt_max`` (or the scheme's ``dt_max``, or the longest own step) ahead."""
        seg = self._segment
        if seg is not None and seg.running:
            reach = seg.t1
        elif np.isfinite(min(dt_max, self.scheme["dt_max"])):
            reach = self.time + min(dt_max, self.scheme["dt_max"])
        else:
            dts = self._dts
            longest = float(dts.max()) if len(dts) else 0.0
            reach = self.time + self.comm.allreduce(longest, op=MPI.MAX)
        self._advance_blocks(reach, 1)

    def _advance_to_blocks(self, t_end: float, max_steps: int) -> int:
        seg = self._segment
        if seg is not None and seg.running and seg.t1 > t_end:
            raise ValueError(
                f"t_end: individual time steps are synchronised at t = {seg.t1} next, not before"
            )
        return self._advance_blocks(t_end, max_steps)

    def _advance_blocks(self, t_end: float, max_steps: int) -> int:
        taken = 0
        while taken < max_steps and (
            (self._segment is not None and self._segment.running) or self.time < t_end
        ):
            if self._segment is None or not self._segment.running:
                self._start_segment(t_end)
            self._block_substep()
            taken += 1
        return taken

    # -- the segment's start -----------------------------------------------------------------
    def _start_segment(self, t_end: float) -> None:
        length = t_end - self.time
        if not (length > 0.0 and np.isfinite(length)):
            raise RuntimeError(f"time step {length} too small at t = {self.time}")
        n = len(self.f["mass"])
        seg = self._segment = Segment(self.time, t_end, 0, True)
        self.f.update(self._fresh_blocks())
        top = self._top_bin(length)
        seg.u_floor = self._energy_floor()
        factor = self.scheme["hot_bin_factor"]
        # the total-energy kicks' pairwise exchange conserves the energy without it
        if factor > 0 and not self.scheme["total_energy"]:
            seg.u_hot = factor * self._mean_u()
        dts = self._own_timesteps(seg.u_floor)
        bins = np.maximum(time_bins(dts, length), top)
        deepest, need, shared = self._limit_walk(bins)
        everyone = np.ones(n, dtype=bool)
        bins = self._apply_limits(everyone, bins, deepest, need, shared)
        self._begin_steps(everyone, bins)

    def _top_bin(self, length: float) -> int:
        dt_max = self.scheme["dt_max"]
        return int(time_bins(np.array([dt_max]), length)[0]) if np.isfinite(dt_max) else 0

    def _limit_walk(self, bins):
        """The limiter's walk over each owned particle's support (the serial ``limit_bins``):
        the deepest neighbour bins and the requests, those for halo copies sent home."""
        f, comm = self.f, self.comm
        n_own = len(f["mass"])
        reach = self._density_margin()
        boxes, reaches = self._boxes(reach, f["pos"])
        sent = {
            "pos": f["pos"],
            "mass": f["mass"],
            "id": f["id"],
            "h": f["h"],
            "bin": bins.astype(np.uint8),
            "owner": np.full(n_own, comm.rank, dtype=np.int64),
        }
        hot = self._hot()
        if hot is not None:
            sent["hot"] = hot
        with self._clock("exchange"):
            halo = exchange.halo(comm, sent, boxes, reaches, boxsize=self.boxsize)
        names = ("pos", "mass", "id", "h", "bin") + (() if hot is None else ("hot",))
        local = Involved.everything(n_own, len(halo["mass"])).local(sent, halo, names)
        deepest, need, adjacent = _core.domain_limit(self.dim, self.kernel, self.boxsize, local)
        need = self._requests_home(need, halo, n_own)
        shared = None if hot is None else hot | self._flags_home(adjacent, halo, n_own)
        return deepest[:n_own].astype(np.int64), need, shared

    def _hot(self):
        """The particles of the hot bin now (``u_pred > u_hot``), or None without one."""
        seg = self._segment
        if seg is None or not np.isfinite(seg.u_hot):
            return None
        return self.f["u_pred"] > seg.u_hot

    def _flags_home(self, flags, halo, n_own) -> np.ndarray:
        """The owned particles' flags: their own domain's, or'ed with those other ranks set on
        their halo copies."""
        mine = flags[:n_own].copy()
        raised = np.flatnonzero(flags[n_own:])
        payload = {"id": halo["id"][raised]}
        with self._clock("exchange"):
            got = exchange.migrate(self.comm, payload, halo["owner"][raised])
        mine[self._local_index(got["id"])] = True
        return mine

    def _requests_home(self, need, halo, n_own) -> np.ndarray:
        """The bins asked for the owned particles: their own domain's requests and the largest
        of those other ranks made for their halo copies."""
        mine = need[:n_own].astype(np.int64)
        theirs = need[n_own:]
        asked = np.flatnonzero(theirs > 0)
        payload = {"id": halo["id"][asked], "need": theirs[asked].astype(np.int64)}
        with self._clock("exchange"):
            got = exchange.migrate(self.comm, payload, halo["owner"][asked])
        if len(got["id"]):
            np.maximum.at(mine, self._local_index(got["id"]), got["need"])
        return mine

    def _local_index(self, ids) -> np.ndarray:
        """Positions in this rank's fields of the particles with global ids ``ids``."""
        own = self.f["id"]
        cached = getattr(self, "_id_order", None)
        if cached is None or cached[0] is not own:  # (the fields' id array changes on migration)
            cached = self._id_order = (own, np.argsort(own, kind="stable"))
        order = cached[1]
        at = np.searchsorted(own[order], ids)
        idx = order[np.minimum(at, len(own) - 1)]
        if len(ids) and not np.array_equal(own[idx], ids):
            raise RuntimeError("sphkit.mpi: a request reached a rank that does not own it")
        return idx

    # -- the scheduler's integer logic (the serial apply_limits, wake_up, begin_steps) ---------
    def _synchronised(self, k: np.ndarray) -> np.ndarray:
        """The shallowest bins from ``k`` down whose steps begin now."""
        seg = self._segment
        k = np.asarray(k, dtype=np.int64).copy()
        while True:
            off = np.uint64(seg.ti_now) % ticks_of(np.minimum(k, MAX_DEPTH)) != 0
            short = (k < MAX_DEPTH) & off
            if not short.any():
                break
            k[short] += 1
        if len(k) and k.max() > MAX_DEPTH:
            dt = (seg.t1 - seg.t0) / 2.0 ** int(k.max())
            raise RuntimeError(f"time step {dt} too small at t = {self.time}")
        return k

    def _apply_limits(self, active, bins, deepest, need, shared=None) -> np.ndarray:
        """``k_i >= max_j k_j - 2`` over the neighbours, ``k_i >= need_i``, no shallower than
        the bins synchronised now; then the particles ``shared`` (the hot bin's and their
        neighbours) in the deepest bin any of them needs, over every rank, the sleeping ones
        woken to it through ``need`` (the serial ``apply_limits``)."""
        bins = np.asarray(bins, dtype=np.int64).copy()
        k = np.maximum(np.maximum(bins, np.maximum(deepest - SPREAD, 0)), need)[active]
        bins[active] = self._synchronised(k)
        if shared is None:
            return bins
        # a sleeping one: its bin, or the one a neighbour wakes it to
        wants = np.where(active, bins, np.maximum(self.f["bin"].astype(np.int64), need))[shared]
        local = int(wants.max()) if len(wants) else -1
        k_hot = int(self.comm.allreduce(local, op=MPI.MAX))
        if k_hot < 0:
            return bins
        k_hot = int(self._synchronised(np.array([k_hot]))[0])
        bins[shared & active] = k_hot
        asleep = shared & ~active
        need[asleep] = np.maximum(need[asleep], k_hot)
        return bins

    def _wake_up(self, active, need) -> None:
        """Cut short the steps of sleeping particles asked for a shorter one (the serial
        ``wake_up``): the step ends at the next end of the bin asked for, and the first half
        kick is corrected."""
        f, seg = self.f, self._segment
        k = np.minimum(need, MAX_DEPTH)
        cand = np.flatnonzero(~active & (k > f["bin"].astype(np.int64)))
        if not len(cand):
            return
        step = ticks_of(k[cand])
        end = (np.uint64(seg.ti_now) // step + np.uint64(1)) * step
        cut = end < f["ti_end"][cand]
        cand, end = cand[cut], end[cut]
        if not len(cand):
            return
        old = seg.step_length(f, cand)
        f["ti_end"][cand] = end
        f["bin"][cand] = k[cand].astype(np.uint8)
        new = seg.step_length(f, cand)
        dt = np.zeros(len(f["mass"]))
        # v^{n+1/2} = v^n + a^n dt_new / 2: take back what the longer step kicked more
        dt[cand] = -(0.5 * (old - new))
        which = np.zeros(len(f["mass"]), dtype=bool)
        which[cand] = True
        self._kick_each(dt, which)

    def _begin_steps(self, active, bins) -> None:
        """First half kicks of the active particles into steps of ``bins``."""
        f, seg = self.f, self._segment
        f["bin"][active] = bins[active].astype(np.uint8)
        f["ti_begin"][active] = np.uint64(seg.ti_now)
        f["ti_end"][active] = np.uint64(seg.ti_now) + ticks_of(bins[active])
        dt = np.zeros(len(f["mass"]))
        dt[active] = 0.5 * seg.step_length(f, active)
        f["vel_pred"][active] = f["vel"][active]
        f["u_pred"][active] = f["u"][active]
        self._kick_each(dt, active)
        self.dt = float(seg.time_of(self._global_min_ticks()) - seg.time_of(seg.ti_now))

    def _kick_each(self, dt, which) -> None:
        """Kick the particles ``which`` by their own ``dt``."""
        fields = self._kick_fields(
            dt=np.ascontiguousarray(dt, dtype=np.float64),
            which=np.ascontiguousarray(which, dtype=bool),
        )
        self._kicked(*_core.domain_kick_each(self.dim, self._opts, fields))

    # -- the sub-step ------------------------------------------------------------------------
    def _drift_blocks(self, dt: float) -> None:
        f = self.f
        out = _core.domain_drift_blocks(
            self.dim,
            {
                "pos": np.ascontiguousarray(f["pos"]).ravel(),
                "vel": np.ascontiguousarray(f["vel"]).ravel(),
                "vel_pred": np.ascontiguousarray(f["vel_pred"]).ravel(),
                "acc": np.ascontiguousarray(f["acc"]).ravel(),
                "u_pred": f["u_pred"],
                "dudt": f["dudt"],
                "rho": f["rho"],
                "h": f["h"],
                "div_v": f["div_v"],
            },
            dt,
            self.boxsize,
        )
        f["pos"] = out["pos"].reshape(-1, self.dim)
        f["vel_pred"] = out["vel_pred"].reshape(-1, self.dim)
        for k in ("u_pred", "rho", "h"):
            f[k] = out[k]

    def _block_substep(self) -> None:
        """Drift all to the next step end, evaluate and kick the active particles, new bins
        for them (the serial ``block_substep``)."""
        seg = self._segment
        ti_next = self._global_min_ticks()
        t_next = float(seg.time_of(ti_next))
        self._drift_blocks(t_next - self.time)
        active = self.f["ti_end"] == np.uint64(ti_next)
        # particles move to their owners where a segment starts or many are active (a particle
        # elsewhere costs halo copies, not bits); the sparse steps between skip the keys
        n_active = int(self.comm.allreduce(int(np.count_nonzero(active)), op=MPI.SUM))
        if seg.ti_now == 0 or MIGRATE_SHARE * n_active >= self.n:
            self._migrate()
            active = self.f["ti_end"] == np.uint64(ti_next)
        f = self.f
        deepest, need, shared = self._evaluate_active(active, ti_next)
        f = self.f
        dt = np.zeros(len(f["mass"]))
        dt[active] = 0.5 * seg.step_length(f, active)
        self._kick_each(dt, active)
        f["vel_pred"][active] = f["vel"][active]
        f["u_pred"][active] = f["u"][active]
        seg.ti_now = ti_next
        self.time = t_next
        self.steps += 1
        self.updates += n_active
        self._log.append(self._predicted_diagnostics())
        if ti_next == TICKS:
            seg.running = False
            self.time = seg.t1
            self.dt = self._timestep()
            return
        length = seg.t1 - seg.t0
        top = self._top_bin(length)
        want = np.maximum(time_bins(self._own_timesteps(seg.u_floor, active), length), top)
        bins = f["bin"].astype(np.int64)
        # longer only one level at a time (and only where synchronised, see _apply_limits)
        bins[active] = np.maximum(want, np.maximum(bins[active] - 1, 0))
        bins = self._apply_limits(active, bins, deepest, need, shared)
        self._wake_up(active, need)
        self._begin_steps(active, bins)

    def _evaluate_active(self, active, ti_next):
        """Densities and forces of the active particles with the limiter and, with
        total-energy kicks, the exchange; returns their deepest neighbour bins and every owned
        particle's requested bin."""
        f, seg = self.f, self._segment
        since = np.zeros(len(f["mass"]))  # (the viscosity switch reads the computed ones')
        since[active] = seg.step_length(f, active)
        blocks = {"bin": f["bin"], "evaluated": active}
        if self.scheme["total_energy"]:
            blocks["last"] = seg.time_of(f["ti_begin"])
        hot = self._hot()
        if hot is not None:
            blocks["hot"] = hot
        now = float(seg.time_of(ti_next))
        return self._evaluate(
            f["vel_pred"], f["u_pred"], since, computed=active, blocks=blocks, now=now
        )

    def _book_exchange(self, out, halo, part, n_own) -> None:
        """The exchange's energies: each computed particle's own, then those given to the
        sleeping ones, here and on other ranks, added in the order of (receiver id, giver id)
        (``part``: the force pass's particles, an :class:`.involved.Involved`)."""
        f = self.f
        f["u"][part.computed] += part.of_computed(out["exchange"])
        j, giver, de = part.domain_index(out["ledger_j"]), out["ledger_i"], out["ledger_de"]
        home = j < n_own
        away = ~home
        payload = {
            "j": halo["id"][j[away] - n_own],
            "i": giver[away],
            "de": de[away],
        }
        with self._clock("exchange"):
            got = exchange.migrate(self.comm, payload, halo["owner"][j[away] - n_own])
        receiver = np.concatenate([f["id"][j[home]], got["j"]]).astype(np.int64)
        giver = np.concatenate([giver[home], got["i"]]).astype(np.int64)
        de = np.concatenate([de[home], got["de"]])
        order = np.lexsort((giver, receiver))
        # ufunc.at adds in the order of its indices: repeated receivers sum in giver order
        np.add.at(f["u"], self._local_index(receiver[order]), de[order])

    def _predicted_diagnostics(self) -> dict:
        """Mass, momentum and energies from the predicted v and u (the serial
        ``predicted_diagnostics``; sums over ranks for diagnostics only)."""
        f = self.f
        m, vp = f["mass"], f["vel_pred"]
        if self.scheme["total_energy"]:
            v2 = np.einsum("ij,ij->i", vp, vp)
            internal = m * (f["u"] + 0.5 * (np.einsum("ij,ij->i", f["vel"], f["vel"]) - v2))
        else:
            internal = m * f["u_pred"]
        return self._diagnostics(vel=vp, internal=internal)
