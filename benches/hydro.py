"""Hydro benchmark: the 3D Sedov-Taylor blast (``sphkit.problems.sedov``, E = 1, rho0 = 1,
gamma = 5/3, default scheme, cubic spline) on n^3 lattices, run to ``--t-end``.

Run it (from the repository root)::

    ./dev bench hydro --n 32 64                  # individual steps (the default), 32^3 and 64^3
    ./dev bench hydro --n 32 --timesteps global  # the global step (GLOBAL_SCHEME; 64^3: ~25 min)
    ./dev bench hydro --n 32 --t-end 0.05
    .venv/bin/python benches/hydro.py --n 32 64 --t-end 0.1

One JSON line per n, printed when its run ends:

- ``particles``, ``steps``, ``updates`` (particle updates: particles times steps, the global
  time step updates every particle);
- ``setup_s``: building the simulation (lattice, first h-rho iteration), not in what follows;
- ``wall_s`` and ``cpu_s`` of ``sim.run``: ``time.perf_counter`` and ``time.process_time``
  (the CPU time of the whole process, so every rayon thread counts);
- ``cores``: the CPUs this process may run on; ``threads``: sphkit's rayon pool;
- ``cpu_us_per_update`` = cpu_s / updates (the cost per particle update and core) and
  ``wall_core_us_per_update`` = wall_s * cores / updates (what the machine spends per update,
  idle cores included; the two agree when the threads are busy all the time);
- ``timing_s`` and ``timing_frac``: ``sim.timing()`` (wall seconds in tree builds, density
  loops, force loops and the rest of the step) and their shares of wall_s;
- ``energy_error``: largest |E_total - E_total(0)| / E_total(0) over the steps (with individual
  steps, between synchronisations, from the predicted v and, with total-energy kicks, each
  particle's e less its predicted kinetic energy: -4.7e-12 at 64^3 with ``--timesteps
  individual``; with internal-energy kicks from the predicted u);
  ``energy_error_final`` at t_end;
  ``energy_error_sync``: largest error at the ``--segments`` synchronisation times (t_end split
  evenly; more segments cap the individual steps at the segment length, so the default of 1
  keeps the update count comparable);
  ``momentum_error``: largest |sum m v| over the steps / final sum m |v|;
- ``peak_radius``: the centre of the radial bin (50 bins over r < 0.5) of largest mean
  density, beside ``shock_radius`` = ``sphkit.exact.sedov_shock_radius(t_end)``, and
  ``radius_rel_error``;
- ``load_avg``: the 1-minute load average before and after (other work on the machine slows
  the wall time; CPU time per update is less sensitive to it).
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import sys
import time

import numpy as np

import sphkit

#: ``--timesteps``: "individual" is the library's default, ``sphkit.problems.INDIVIDUAL_SCHEME``
#: (total-energy kicks with the pairwise exchange, no energy criterion, no hot bin); "global"
#: ``sphkit.problems.GLOBAL_SCHEME`` (one step for all, internal-energy kicks, the energy
#: criterion); "individual-internal" block steps with internal-energy kicks, the energy
#: criterion and the hot bin.
SCHEMES = {
    "global": sphkit.problems.GLOBAL_SCHEME,
    "individual": sphkit.problems.INDIVIDUAL_SCHEME,
    "individual-internal": {**sphkit.problems.GLOBAL_SCHEME, "timesteps": "individual"},
}

BINS = 50
R_MAX = 0.5


def cores() -> int:
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # pragma: no cover - not Linux
        return os.cpu_count() or 1


def peak_radius(pos: np.ndarray, rho: np.ndarray) -> float:
    r = np.sqrt((pos**2).sum(1))
    edges = np.linspace(0.0, R_MAX, BINS + 1)
    idx = np.digitize(r, edges) - 1
    ok = (idx >= 0) & (idx < BINS)
    counts = np.bincount(idx[ok], minlength=BINS)
    sums = np.bincount(idx[ok], weights=rho[ok], minlength=BINS)
    mean = np.where(counts > 0, sums / np.maximum(counts, 1), -np.inf)
    return float(0.5 * (edges[:-1] + edges[1:])[np.argmax(mean)])


def run_case(
    n: int, t_end: float, progress: bool, timesteps: str = "individual", segments: int = 1
) -> dict:
    load0 = os.getloadavg()[0]
    t0 = time.perf_counter()
    sim = sphkit.problems.sedov(dim=3, n=n, **SCHEMES[timesteps])
    setup_s = time.perf_counter() - t0
    updates0 = sim.updates
    timing0 = sim.timing()
    wall0, cpu0 = time.perf_counter(), time.process_time()
    e0 = float(sim.diagnostics()["total"][0])
    sync_errors = []
    for k in range(1, segments + 1):
        sim.run(t_end * k / segments, progress=progress)
        sync_errors.append(abs(float(sim.diagnostics()["total"][-1]) - e0) / abs(e0))
    wall_s, cpu_s = time.perf_counter() - wall0, time.process_time() - cpu0
    updates = sim.updates - updates0
    timing = {k: v - timing0.get(k, 0.0) for k, v in sim.timing().items()}
    d, f = sim.diagnostics(), sim.fields()
    total = d["total"]
    scale = float(np.sum(f["mass"] * np.sqrt((f["vel"] ** 2).sum(1))))
    peak = peak_radius(f["pos"], f["rho"])
    shock = float(sphkit.exact.sedov_shock_radius(sim.time, E=1.0, rho0=1.0, dim=3))
    ncores = cores()
    return {
        "bench": "hydro-sedov3d",
        "timesteps": timesteps,
        "n": n,
        "particles": sim.n,
        "t_end": sim.time,
        "steps": sim.steps,
        "updates": updates,
        "setup_s": round(setup_s, 3),
        "wall_s": round(wall_s, 3),
        "cpu_s": round(cpu_s, 3),
        "cores": ncores,
        "threads": int(sphkit.build_info.rsplit(":", 1)[-1].strip(" )")),
        "cpu_us_per_update": round(1e6 * cpu_s / updates, 3),
        "wall_core_us_per_update": round(1e6 * wall_s * ncores / updates, 3),
        "timing_s": {k: round(v, 3) for k, v in timing.items()},
        "timing_frac": {k: round(v / wall_s, 3) for k, v in timing.items()},
        "energy_error": float(np.max(np.abs(total - total[0])) / abs(total[0])),
        "energy_error_final": float((total[-1] - total[0]) / abs(total[0])),
        "energy_error_sync": max(sync_errors),
        "segments": segments,
        "momentum_error": float(np.max(np.sqrt((d["momentum"] ** 2).sum(1))) / scale),
        "peak_radius": peak,
        "shock_radius": round(shock, 5),
        "radius_rel_error": round(peak / shock - 1.0, 4),
        "load_avg": [round(load0, 2), round(os.getloadavg()[0], 2)],
        "sphkit": sphkit.build_info,
        "python": platform.python_version(),
        "machine": platform.machine(),
    }


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--n", type=int, nargs="+", default=[32, 64], help="particles per side")
    parser.add_argument("--t-end", type=float, default=0.1, help="end time")
    parser.add_argument("--quiet", action="store_true", help="no progress bar on stderr")
    parser.add_argument(
        "--timesteps",
        nargs="+",
        choices=list(SCHEMES),
        default=["individual"],
        help="time-step schemes to run (default individual, the library's default)",
    )
    parser.add_argument(
        "--segments",
        type=int,
        default=1,
        help="synchronisation times: t_end split into this many runs (default 1)",
    )
    args = parser.parse_args(argv)
    if args.segments < 1:
        parser.error(f"--segments: must be >= 1, got {args.segments}")
    for n in args.n:
        if n < 4:
            parser.error(f"--n: must be >= 4, got {n}")
        for scheme in args.timesteps:
            line = run_case(
                n, args.t_end, progress=not args.quiet, timesteps=scheme, segments=args.segments
            )
            print(json.dumps(line), flush=True)
    sys.stdout.flush()


if __name__ == "__main__":
    main()
