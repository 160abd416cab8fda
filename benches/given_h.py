"""Given-h SPH sums against the kNN path, every estimator, open and periodic (issue 14, item 1:
the sums with h given must be at least as fast as the kNN path at the same neighbour count).

Run it (``./dev bench given_h`` installs the benchmark peers into .venv)::

    ./dev bench given_h          # N = 1e6: uniform and plummer open, uniform periodic
    .venv/bin/python benches/given_h.py --n 1e5 --repeats 3

Point sets: those of ``benches/knn.py`` (seed 42), masses 1 / N, cubic spline, k = 32. The
periodic case is the uniform set in the unit box ``[0, 1)^3`` (``boxsize=1.0``); the Plummer
sphere is open only.

For each estimator both paths compute the same thing from the positions, tree build included
(sphkit keeps the tree of its last call for the next call on the same positions: the kept tree
is dropped before each timed call), and the density ``rho`` passed in, so that neither path
re-computes it:

- ``density``: ``density(pos, m, h=h)`` against ``density(pos, m, k=32)``;
- ``interpolate``: ``interpolate(pos, m, f, h=h, rho=rho)`` against ``(..., k=32, rho=rho)``;
- ``gradient``: ``gradient(pos, m, f, h=h, rho=rho)`` (difference form) against ``k=32``;
- ``divergence`` / ``curl``: of a 3-vector field, the same way;

with ``h = smoothing_length(pos, k=32)`` (not timed here: ``benches/density.py`` times it),
``f = x + y^2`` and the vector field ``(y, z, x)``. The two paths agree to round-off, which is
checked (``max_rel_diff``). The peer here is the kNN path itself; pynbody's densities are beside
sphkit's in ``benches/density.py``.

One JSON line per (N, points, periodic): each estimator's best time over ``--repeats`` runs, on
all threads, for both paths, and ``given_h_over_knn`` = given-h time / kNN time (<= 1 is the
bar). Wall-clock seconds, with the process's CPU seconds and the load average beside them.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from knn import POINTS, count, threads  # noqa: E402  (the same point sets as the kNN bench)

K = 32
ESTIMATORS = ("density", "interpolate", "gradient", "divergence", "curl")


def timed(fn, repeats: int):
    """(best wall seconds, CPU seconds of that run, last result) of ``repeats`` calls, each
    from no kept tree (so that each builds its own)."""
    import sphkit

    best, cpu, out = float("inf"), 0.0, None
    for _ in range(repeats):
        sphkit.sph.drop_cached_tree()
        t0, c0 = time.perf_counter(), time.process_time()
        out = fn()
        wall = time.perf_counter() - t0
        if wall < best:
            best, cpu = wall, time.process_time() - c0
    return best, cpu, out


def calls(pos, mass, h, rho, boxsize):
    """estimator -> (given-h call, kNN call)."""
    import sphkit

    f = pos[:, 0] + pos[:, 1] ** 2
    v = np.ascontiguousarray(pos[:, [1, 2, 0]])
    box = {"boxsize": boxsize}

    def both(fn, *args, **kw):
        return (
            lambda: fn(pos, mass, *args, h=h, **kw, **box),
            lambda: fn(pos, mass, *args, k=K, **kw, **box),
        )

    return {
        "density": both(sphkit.density),
        "interpolate": both(sphkit.interpolate, f, rho=rho),
        "gradient": both(sphkit.gradient, f, rho=rho),
        "divergence": both(sphkit.divergence, v, rho=rho),
        "curl": both(sphkit.curl, v, rho=rho),
    }


def run_case(dist: str, n: int, periodic: bool, repeats: int) -> dict:
    import sphkit

    pos = POINTS[dist](n)
    boxsize = 1.0 if periodic else None
    mass = np.full(n, 1.0 / n)
    h = sphkit.smoothing_length(pos, k=K, boxsize=boxsize)
    rho = sphkit.density(pos, mass, h=h, boxsize=boxsize)
    out = {"bench": "given_h", "n": n, "points": dist, "periodic": periodic, "k": K}
    out["threads"] = threads()
    out["load_before"] = round(os.getloadavg()[0], 2)
    for name, (given, knn) in calls(pos, mass, h, rho, boxsize).items():
        tg, cg, a = timed(given, repeats)
        tk, ck, b = timed(knn, repeats)
        scale = np.abs(b).max()
        out[name] = {
            "given_h_s": round(tg, 4),
            "given_h_cpu_s": round(cg, 4),
            "knn_s": round(tk, 4),
            "knn_cpu_s": round(ck, 4),
            "given_h_over_knn": round(tg / tk, 3),
            "max_rel_diff": float(np.abs(a - b).max() / scale) if scale > 0 else 0.0,
        }
    out["load_after"] = round(os.getloadavg()[0], 2)
    return out


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--n", type=count, nargs="+", default=[1_000_000])
    parser.add_argument("--repeats", type=int, default=2)
    args = parser.parse_args(argv)
    cases = [("uniform", False), ("plummer", False), ("uniform", True)]
    for n in args.n:
        for dist, periodic in cases:
            print(json.dumps(run_case(dist, n, periodic, args.repeats)), flush=True)


if __name__ == "__main__":
    main()
