"""Column-density images: ``sphkit.render.projection`` beside swiftsimio and pynbody, same run.

Data: ``--n`` uniform random points in the periodic unit cube (seed 0), equal masses, h from
sphkit's 32nd neighbour (support radius; mean 0.0194 at 1e6, i.e. a support of 20 pixels at
1024^2). Each code renders the column density of the whole box onto ``--res``^2 pixels:

- sphkit: exact (pixel integrals below 4 pixels, tabulated line-of-sight integral), all threads
  and one thread (``workers=1``), periodic;
- swiftsimio's ``project_gas`` backend at its defaults (``backends["fast"]``, serial, numba; its
  own Wendland-C2 kernel with ``H = 1.897 h_swift``: we pass ``h_swift = h / 1.897`` so the
  supports match) and its parallel variant (``backends_parallel["fast"]``); numba is warmed up on
  a small set first;
- pynbody's ``render_image`` (``quantity="rho"``, ``out_units="Msol kpc^-2"`` so that it
  projects rather than slices; M4 cubic spline with support ``2 * smooth``: we pass
  ``smooth = h / 2``) at its defaults (``approximate_fast`` and ``threaded`` left to pynbody's
  configuration) and exact (``approximate_fast=False``).

Printed: one JSON line with the best-of-``--repeats`` wall times, CPU time of sphkit's runs, the
speed-ups, the load average before and after, and agreement (pixels more than two supports from
the box edges, where the non-periodic peers are complete): median and 99th percentile of
|code / sphkit - 1| for pynbody exact and approximate.
"""

from __future__ import annotations

import argparse
import json
import os
import time

import numpy as np


def best_of(fn, repeats: int):
    best_wall, best_cpu, out = float("inf"), float("inf"), None
    for _ in range(repeats):
        t0, c0 = time.perf_counter(), time.process_time()
        out = fn()
        wall, cpu = time.perf_counter() - t0, time.process_time() - c0
        if wall < best_wall:
            best_wall, best_cpu = wall, cpu
    return best_wall, best_cpu, out


def swiftsimio_runs(pos, m, h, res, repeats):
    from swiftsimio.visualisation.projection_backends import backends, backends_parallel

    hs = (h / 1.897367).astype(np.float32)
    x, y, mf = pos[:, 0], pos[:, 1], m.astype(np.float32)
    small = slice(0, 1000)
    backends["fast"](x[small], y[small], mf[small], hs[small], 64, 1.0, 1.0)  # numba warm-up
    backends_parallel["fast"](x[small], y[small], mf[small], hs[small], 64, 1.0, 1.0)
    serial = best_of(lambda: backends["fast"](x, y, mf, hs, res, 1.0, 1.0), repeats)
    parallel = best_of(lambda: backends_parallel["fast"](x, y, mf, hs, res, 1.0, 1.0), repeats)
    return serial, parallel


def pynbody_runs(pos, m, h, res, repeats):
    import pynbody
    from pynbody.sph import render_image

    snap = pynbody.new(gas=len(pos))
    snap["pos"] = pos - 0.5  # pynbody's image is centred on the origin
    snap["mass"] = m
    snap["smooth"] = h / 2.0
    snap["rho"] = np.ones(len(pos))  # not used by a projected density; avoids a density pass
    # units make pynbody project: without projected out_units its image of rho is a z = 0 slice
    for key, unit in (("pos", "kpc"), ("smooth", "kpc"), ("mass", "Msol"), ("rho", "Msol kpc^-3")):
        snap[key].units = unit

    def image(fast):
        out = render_image(
            snap,
            quantity="rho",
            width=1.0,
            resolution=res,
            approximate_fast=fast,
            out_units="Msol kpc^-2",
        )
        return np.asarray(out, dtype=np.float64)

    default = best_of(lambda: image(None), repeats)
    exact = best_of(lambda: image(False), repeats)
    return default, exact


def agreement(theirs, ours, margin: int):
    inner = (slice(margin, -margin), slice(margin, -margin))
    d = np.abs(theirs[inner] / ours[inner] - 1.0)
    return {"median": float(np.median(d)), "p99": float(np.percentile(d, 99))}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=1_000_000)
    ap.add_argument("--res", type=int, default=1024)
    ap.add_argument("--repeats", type=int, default=2)
    args = ap.parse_args()
    import pynbody
    import swiftsimio

    import sphkit

    rng = np.random.default_rng(0)
    pos = rng.random((args.n, 3))
    m = np.full(args.n, 1.0 / args.n)
    h = sphkit.smoothing_length(pos, 32, boxsize=1.0)
    load0 = os.getloadavg()[0]

    def ours(workers):
        return sphkit.render.projection(
            pos, m, h, boxsize=1.0, resolution=args.res, workers=workers
        )

    t_all, c_all, img = best_of(lambda: ours(None), args.repeats)
    t_one, c_one, img1 = best_of(lambda: ours(1), args.repeats)
    assert np.array_equal(img, img1), "thread count changed the image"
    (t_sw, _, _), (t_swp, _, _) = swiftsimio_runs(pos, m, h, args.res, args.repeats)
    (t_pd, _, img_pd), (t_pe, _, img_pe) = pynbody_runs(pos, m, h, args.res, args.repeats)
    margin = int(np.ceil(2 * h.max() * args.res))
    line = {
        "bench": "render_projection",
        "n": args.n,
        "resolution": args.res,
        "mean_h_pixels": float(h.mean() * args.res),
        "threads": sphkit._core.build_info(),
        "wall_s": {
            "sphkit": t_all,
            "sphkit_1thread": t_one,
            "swiftsimio_fast": t_sw,
            "swiftsimio_fast_parallel": t_swp,
            "pynbody_default": t_pd,
            "pynbody_exact": t_pe,
        },
        "cpu_s": {"sphkit": c_all, "sphkit_1thread": c_one},
        "speedup": {
            "vs_swiftsimio_fast": t_sw / t_all,
            "vs_swiftsimio_parallel": t_swp / t_all,
            "vs_pynbody_default": t_pd / t_all,
            "vs_pynbody_exact": t_pe / t_all,
        },
        "image_mass_error": float(img.sum() / args.res**2 / m.sum() - 1.0),
        "pynbody_vs_sphkit": {
            "exact": agreement(img_pe, img, margin),
            "default": agreement(img_pd, img, margin),
        },
        "versions": {"swiftsimio": swiftsimio.__version__, "pynbody": pynbody.__version__},
        "load_avg": [round(load0, 2), round(os.getloadavg()[0], 2)],
    }
    print(json.dumps(line), flush=True)


if __name__ == "__main__":
    main()
