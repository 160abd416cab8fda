"""Density benchmark: smoothing lengths and SPH densities (cubic spline, 32 neighbours), sphkit
beside pynbody and a scipy ``cKDTree`` + numpy reference, all in the same run.

Run it with the peers installed (``./dev bench density`` installs them into .venv)::

    ./dev bench density                          # N = 1e5 and 1e6, uniform and plummer
    ./dev bench density --n 1e5 --repeats 3      # choose N, repeats, distributions
    .venv/bin/python benches/density.py --n 1e5 1e6 --dist uniform plummer

Point sets: those of ``benches/knn.py`` (seed 42): ``uniform`` in the unit cube (open
boundaries) and ``plummer`` (a = 1, truncated at 20 a); every particle has mass 1 / N.

What each code computes, from the positions (tree build included; sphkit keeps the tree of its
last call for the next call on the same positions, so the kept tree is dropped before each
sphkit run, and the second call of the two-call workflow uses the first's tree):

- sphkit, given h (the two-call workflow): ``h = sphkit.smoothing_length(pos, k=32)``, then
  ``sphkit.density(pos, mass, h=h)``; each call timed (``time_s``: ``sphkit_smoothing_length``,
  ``sphkit_density_given_h``), ``two_call_speedup_vs_pynbody`` for both together and
  ``given_h_vs_knn_path`` = the given-h density's time / the kNN path's (issue 14: <= 1).
- sphkit: ``sphkit.density(pos, mass, k=32, return_h=True)``: h = distance to the 32nd
  nearest particle (itself counted), the support radius of the cubic spline
  W = 8 / (pi h^3) f(r / h), and rho_i = sum_j m_j W(r_ij, h_i).
- pynbody (``pynbody.new(dm=N)`` with ``pos`` and ``mass``, and
  ``config['sph']['smooth-particles'] = 32``): its source (pynbody 2.x, ``kdtree/smooth.h``,
  ``sph/kernels.hpp``) sets ``smooth = 0.5 * sqrt(largest squared distance in the 32-nearest
  queue)``, the particle itself in the queue, and sums over all particles with
  ``r^2 <= 4 smooth^2`` the M4 cubic spline of support ``2 smooth``,
  ``W = 1 / (pi smooth^3) {1 - 1.5 u^2 + 0.75 u^3 (u < 1), 0.25 (2 - u)^3 (u < 2)}``,
  ``u = r / smooth``. With ``h = 2 smooth`` that is sphkit's kernel exactly (1 - 6 q^2 + 6 q^3,
  2 (1 - q)^3, sigma 8 / pi), so the densities agree to rounding; the benchmark checks it.
- reference: ``cKDTree(pos).query(pos, k=32, workers=-1)`` (the point itself first), h = the
  32nd distance, and the cubic spline summed in numpy (in blocks of 1e5 points).

Timings are wall-clock seconds, the best of ``--repeats`` runs, all threads for every code
(sphkit's rayon pool, pynbody's ``number_of_threads``, cKDTree ``workers=-1``; the reference's
numpy sums are serial). A fresh pynbody snapshot is made for every run, so that nothing is
cached; the snapshot's creation is not timed.

One JSON line per (N, distribution): the times, the speed-ups of sphkit (peer time / sphkit
time; > 1 means sphkit is faster), pynbody's agreement with sphkit (median and max relative
difference of rho, max of h = 2 smooth) and the reference's (max relative difference of rho and
h, ~1e-15).
"""

from __future__ import annotations

import argparse
import json
import platform
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from knn import POINTS, count, threads  # noqa: E402  (the same point sets as the kNN bench)

K = 32
BLOCK = 100_000


def best_time(fn, repeats: int, setup=None):
    """(best wall time in seconds, last result) of ``repeats`` calls of ``fn``, each after
    ``setup()`` (not timed) where given."""
    best, out = float("inf"), None
    for _ in range(repeats):
        if setup is not None:
            setup()
        t0 = time.perf_counter()
        out = fn()
        best = min(best, time.perf_counter() - t0)
    return best, out


def run_sphkit(pos, mass):
    import sphkit

    rho, h = sphkit.density(pos, mass, k=K, return_h=True)
    return rho, h


def run_sphkit_given_h(pos, mass):
    """The two-call workflow of the README and of snapshot analysis: h first, then the
    density with that h given; (seconds of each call, rho)."""
    import sphkit

    sphkit.sph.drop_cached_tree()  # the pair starts from nothing; the second call reuses the tree
    t0 = time.perf_counter()
    h = sphkit.smoothing_length(pos, k=K)
    t1 = time.perf_counter()
    rho = sphkit.density(pos, mass, h=h)
    return (t1 - t0, time.perf_counter() - t1), rho


def run_pynbody(pos, mass, repeats: int):
    import pynbody

    pynbody.config["sph"]["smooth-particles"] = K
    best, out = float("inf"), None
    for _ in range(repeats):
        snap = pynbody.new(dm=len(pos))
        snap["pos"] = pos
        snap["mass"] = mass
        t0 = time.perf_counter()
        rho = np.asarray(snap["rho"])
        smooth = np.asarray(snap["smooth"])
        best = min(best, time.perf_counter() - t0)
        out = (rho.copy(), 2.0 * smooth)
        del snap
    return best, out


def cubic_spline(q, h):
    """The 3D cubic spline of support h (Monaghan & Lattanzio 1985): 8 / (pi h^3) f(q)."""
    f = np.where(q < 0.5, 1.0 - 6.0 * q**2 + 6.0 * q**3, 2.0 * np.maximum(1.0 - q, 0.0) ** 3)
    return 8.0 / np.pi / h**3 * f


def run_reference(pos, mass):
    from scipy.spatial import cKDTree

    tree = cKDTree(pos)
    rho = np.empty(len(pos))
    h = np.empty(len(pos))
    for start in range(0, len(pos), BLOCK):
        stop = min(start + BLOCK, len(pos))
        d, idx = tree.query(pos[start:stop], k=K, workers=-1)
        hb = d[:, -1]
        h[start:stop] = hb
        rho[start:stop] = (mass[idx] * cubic_spline(d / hb[:, None], hb[:, None])).sum(1)
    return rho, h


def rel_diff(a, b) -> np.ndarray:
    return np.abs(a / b - 1.0)


def versions() -> dict:
    import pynbody
    import scipy

    import sphkit

    return {
        "sphkit": sphkit.__version__,
        "pynbody": pynbody.__version__,
        "scipy": scipy.__version__,
        "numpy": np.__version__,
        "python": platform.python_version(),
    }


def run_case(dist: str, n: int, repeats: int) -> dict:
    pos = POINTS[dist](n)
    mass = np.full(n, 1.0 / n)
    import sphkit

    drop = sphkit.sph.drop_cached_tree
    t_sphkit, (rho_s, h_s) = best_time(lambda: run_sphkit(pos, mass), repeats, setup=drop)
    calls = [run_sphkit_given_h(pos, mass) for _ in range(repeats)]
    t_h, t_given = (min(c[0][k] for c in calls) for k in (0, 1))
    rho_given = calls[-1][1]
    t_pyn, (rho_p, h_p) = run_pynbody(pos, mass, repeats)
    t_ref, (rho_r, h_r) = best_time(lambda: run_reference(pos, mass), repeats)
    d_pyn = rel_diff(rho_p, rho_s)
    return {
        "bench": "density",
        "n": n,
        "distribution": dist,
        "k": K,
        "kernel": "cubic_spline",
        "threads": threads(),
        "repeats": repeats,
        "time_s": {
            "sphkit": t_sphkit,
            "sphkit_smoothing_length": t_h,
            "sphkit_density_given_h": t_given,
            "pynbody": t_pyn,
            "reference": t_ref,
        },
        "speedup_vs_pynbody": t_pyn / t_sphkit,
        "two_call_speedup_vs_pynbody": t_pyn / (t_h + t_given),
        "given_h_vs_knn_path": t_given / t_sphkit,
        "given_h_rho_rel_diff_max": float(rel_diff(rho_given, rho_s).max()),
        "speedup_vs_reference": t_ref / t_sphkit,
        "pynbody_rho_rel_diff": {"median": float(np.median(d_pyn)), "max": float(d_pyn.max())},
        "pynbody_h_rel_diff_max": float(rel_diff(h_p, h_s).max()),
        "reference_rho_rel_diff_max": float(rel_diff(rho_r, rho_s).max()),
        "reference_h_rel_diff_max": float(rel_diff(h_r, h_s).max()),
        "versions": versions(),
    }


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--n", type=count, nargs="+", default=[100_000, 1_000_000])
    parser.add_argument("--dist", nargs="+", choices=sorted(POINTS), default=list(POINTS))
    parser.add_argument("--repeats", type=int, default=2, help="runs per code; best is kept")
    args = parser.parse_args(argv)
    for n in args.n:
        for dist in args.dist:
            print(json.dumps(run_case(dist, n, args.repeats)), flush=True)


if __name__ == "__main__":
    main()
