"""Snapshot and restart I/O benchmark: writing and reading a SWIFT-layout snapshot of a 3D Sedov
blast (``sphkit.problems.sedov``, n^3 particles) beside plain h5py writing and reading the same
arrays, and the cost of a restart file against a 10-minute restart interval.

Run it (from the repository root)::

    ./dev bench snapshot_io                  # n = 100: 1e6 particles
    .venv/bin/python benches/snapshot_io.py --n 64 --repeats 5

One JSON line per case, best of ``--repeats`` (the files go to ``--dir``, default a temporary
folder on the same disk as the output of a run would be):

- ``write``: ``sphkit.write_snapshot`` (fields copied out of the core into the caller's order,
  SWIFT's unit attributes, atomic rename) against ``h5py_write_s``: ``h5py.File.create_dataset``
  of the same 16 arrays, nothing else; ``ratio`` = sphkit / h5py (target <= 2);
- ``read``: ``sphkit.load`` (every field, support-radius conversion, origin) against
  ``h5py_read_s``: ``dataset[...]`` of the same datasets; swiftsimio reading the same fields
  (``swiftsimio_s``) where installed;
- ``restart``: ``sphkit.io.restart.write_restart`` and ``read_restart``, and
  ``overhead_at_600s`` = write time / 600 s (target < 5 %).

``load_avg`` is the 1-minute load average before and after.
"""

from __future__ import annotations

import argparse
import json
import os
import tempfile
import time
from pathlib import Path

import h5py
import numpy as np

import sphkit
from sphkit.io.restart import read_restart, write_restart
from sphkit.io.swift import DATASETS


def best(fn, repeats: int, fresh: Path | None = None) -> float:
    """Best wall time of ``fn()``; with ``fresh``, ``fn(path)`` writes a new file each time
    (as a run does: every snapshot is a new file), removed after the timing."""
    times = []
    for k in range(repeats):
        path = None if fresh is None else fresh.with_name(f"{fresh.stem}_{k}{fresh.suffix}")
        t = time.perf_counter()
        fn() if path is None else fn(path)
        times.append(time.perf_counter() - t)
        if path is not None and k < repeats - 1:
            path.unlink()
    return min(times)


def interleaved(ours, theirs, path_ours: Path, path_theirs: Path, repeats: int):
    """Best wall times of ``ours(path)`` and ``theirs(path)``, alternating, each writing a new
    file every time (as a run's snapshots are new files): page-cache effects hit both alike."""
    t_ours, t_theirs = [], []
    for _ in range(repeats):
        for fn, path, times in ((ours, path_ours, t_ours), (theirs, path_theirs, t_theirs)):
            path.unlink(missing_ok=True)
            t = time.perf_counter()
            fn(path)
            times.append(time.perf_counter() - t)
    return min(t_ours), min(t_theirs)


def plain_arrays(sim) -> dict:
    """The arrays a snapshot holds, as numpy arrays ready for h5py."""
    f = sim.fields()
    out = {}
    for key, (name, _) in DATASETS.items():
        if key == "ids":
            a = sim.ids
        elif key == "dt":
            a = np.full(sim.n, sim.dt)
        else:
            a = f[key]
        if a.ndim == 2:
            full = np.zeros((sim.n, 3))
            full[:, : sim.dim] = a
            a = full
        out[name] = a
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--n", type=int, default=100, help="particles per side (default 100)")
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--dir", default=None, help="folder for the files (default: a temp dir)")
    args = parser.parse_args()
    load0 = os.getloadavg()[0]
    t = time.perf_counter()
    sim = sphkit.problems.sedov(dim=3, n=args.n)
    setup = time.perf_counter() - t
    base = Path(args.dir or tempfile.mkdtemp(prefix="sphkit-io-"))
    base.mkdir(parents=True, exist_ok=True)
    snap, plain, rst = base / "snap.hdf5", base / "plain.hdf5", base / "restart.h5"
    arrays = plain_arrays(sim)

    def h5_write(path=plain):
        with h5py.File(path, "w") as f:
            g = f.create_group("PartType0")
            for name, a in arrays.items():
                g.create_dataset(name, data=a)

    def h5_read():
        with h5py.File(plain, "r") as f:
            return {name: f["PartType0"][name][...] for name in arrays}

    w_ours, w_plain = interleaved(
        lambda p: sphkit.write_snapshot(p, sim), h5_write, snap, plain, args.repeats
    )
    size = snap.stat().st_size
    common = {"n": sim.n, "file_mb": round(size / 1e6, 1), "setup_s": round(setup, 2)}
    print(
        json.dumps(
            {
                "case": "write",
                **common,
                "sphkit_s": round(w_ours, 4),
                "h5py_write_s": round(w_plain, 4),
                "ratio": round(w_ours / w_plain, 2),
            }
        ),
        flush=True,
    )
    r_ours = best(lambda: sphkit.load(snap), args.repeats)
    r_plain = best(h5_read, args.repeats)
    line = {
        "case": "read",
        **common,
        "sphkit_s": round(r_ours, 4),
        "h5py_read_s": round(r_plain, 4),
        "ratio": round(r_ours / r_plain, 2),
    }
    try:
        import swiftsimio

        def sw_read():
            gas = swiftsimio.load(str(snap)).gas
            for name in ("coordinates", "velocities", "masses", "densities", "smoothing_lengths"):
                getattr(gas, name)

        line["swiftsimio_5_fields_s"] = round(best(sw_read, args.repeats), 4)
    except ImportError:
        pass
    print(json.dumps(line), flush=True)
    w_rst = best(lambda p: write_restart(p, sim, {"bench": True}), args.repeats, fresh=rst)
    rst = rst.with_name(f"restart_{args.repeats - 1}.h5")
    r_rst = best(lambda: read_restart(rst), args.repeats)
    print(
        json.dumps(
            {
                "case": "restart",
                **common,
                "file_mb": round(rst.stat().st_size / 1e6, 1),
                "write_s": round(w_rst, 4),
                "read_s": round(r_rst, 4),
                "overhead_at_600s": f"{w_rst / 600:.2e}",
                "load_avg": [round(load0, 2), round(os.getloadavg()[0], 2)],
            }
        ),
        flush=True,
    )
    for p in (snap, plain, rst):
        p.unlink(missing_ok=True)


if __name__ == "__main__":
    main()
