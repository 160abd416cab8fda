"""One decomposed run for tests/test_mpi.py: ``mpiexec -n K python -m mpi4py tests/mpi_case.py
CASE STEPS OUT.npz`` runs CASE for STEPS steps with ``sphkit.mpi.Simulation`` and writes every
field, gathered in the caller's order, to OUT.npz (rank 0). ``python tests/mpi_case.py CASE
STEPS OUT.npz --serial`` runs the same with the serial ``sphkit.Simulation`` and
``ordered_sums=True``, ``--plain`` without (sums in tree order). ``--restart-at K`` (MPI)
saves the state after K steps, restores it into a fresh ``sphkit.mpi.Simulation`` through a
serial one (what a restart file holds) and goes on from there."""

from __future__ import annotations

import sys

import numpy as np

import sphkit

#: the global-step cases' scheme (the serial references run it too); the "_ind" cases run the
#: serial default, individual steps with total-energy kicks, the "_te" cases global steps with
#: total-energy kicks and corrector iterations, the "_hot" cases individual steps with
#: internal-energy kicks and the shared hot bin
GLOBAL = sphkit.problems.GLOBAL_SCHEME

FIELDS = ("pos", "vel", "acc", "mass", "u", "h", "rho", "alpha", "div_v", "dudt")


def initial(case: str):
    """The initial state and scheme of a case (from a problem's serial set-up)."""
    extra = GLOBAL
    if case.endswith("_ind"):
        extra, case = {}, case[: -len("_ind")]
    elif case.endswith("_te"):  # global steps, total-energy kicks and the corrector
        extra = {**GLOBAL, "total_energy": True, "corrector_iterations": 2}
        case = case[: -len("_te")]
    elif case.endswith("_hot"):  # block steps with internal-energy kicks: the shared hot bin
        extra, case = {"total_energy": False}, case[: -len("_hot")]
    if case == "sedov":
        sim = sphkit.problems.sedov(dim=3, n=10, **extra)
    elif case == "sedov_pe":
        sim = sphkit.problems.sedov(
            dim=3, n=10, formulation="pressure_energy", switch="morris_monaghan", **extra
        )
    elif case == "sod":
        sim = sphkit.problems.sod(dim=3, n=24, width=12, eta=2.4, **extra)
    elif case == "open":
        # a hot ball in open space: a 9^3 lattice, the centre's 27 particles 100 times hotter
        axis = np.arange(9) / 9.0
        pos = np.stack(np.meshgrid(axis, axis, axis, indexing="ij"), -1).reshape(-1, 3)
        hot = (np.abs(pos - 4 / 9) < 1.5 / 9).all(axis=1)
        sim = sphkit.Simulation(pos, None, 1.0 / 729, np.where(hot, 100.0, 1.0), **extra)
    else:
        raise SystemExit(f"unknown case {case!r}")
    f = sim.fields()
    ics = {
        "pos": f["pos"],
        "vel": f["vel"],
        "mass": f["mass"],
        "u": f["u"],
        "h": f["h"],
        "boxsize": sim.boxsize,
        "origin": sim.origin,
        "kernel": sim.kernel,
    }
    scheme = dict(sim.scheme)
    scheme.pop("ordered_sums", None)
    return ics, scheme


def main() -> None:
    case, steps, out = sys.argv[1], int(sys.argv[2]), sys.argv[3]
    ics, scheme = initial(case)
    restart_at = (
        int(sys.argv[sys.argv.index("--restart-at") + 1]) if "--restart-at" in sys.argv else None
    )
    if "--serial" in sys.argv or "--plain" in sys.argv:
        sim = sphkit.Simulation(**ics, **scheme, ordered_sums="--serial" in sys.argv)
        rank = 0
    else:
        from sphkit import mpi

        sim = mpi.Simulation(**ics, **scheme)
        rank = sim.comm.rank
    for k in range(steps):
        if k == restart_at:
            sim = mpi.Simulation.from_serial(sim.serial_view(), sim.comm)
        sim.step()
    f = sim.fields()
    # particles that crossed the periodic box's faces (moved by more than half a box length)
    wrapped = 0
    if ics["boxsize"] is not None:
        jump = np.abs(f["pos"] - ics["pos"]) > 0.5 * np.asarray(ics["boxsize"])
        wrapped = int(np.count_nonzero(jump.any(axis=1)))
    moved = [0, 0]
    if rank is not None and hasattr(sim, "comm"):
        moved = sim.comm.allreduce(np.array([sim.migrated, sim.halo_copies]))
    if rank == 0:
        d = sim.diagnostics()
        np.savez(
            out,
            time=sim.time,
            total=d["total"],
            moved=moved,
            wrapped=wrapped,
            **{k: f[k] for k in FIELDS},
        )


if __name__ == "__main__":
    main()
