"""What individual time steps cost per particle update, against the global step, measured so
that the machine's drift cancels: the global step's run of ``benches/hydro.py`` and repeated
runs with the default scheme (individual steps) go at the same time, one thread each, one on
each core, so both see the same machine for the same minutes.

Run it (from the repository root; about 2.5 minutes at n = 32)::

    ./dev bench step_overhead
    .venv/bin/python benches/step_overhead.py --n 24

One JSON line: ``global_us`` (CPU microseconds per particle update of the global step),
``default_us`` (mean over the default scheme's runs, with ``default_us_min`` and
``default_us_max``), ``ratio`` = default_us / global_us (issue 10's bar: 1.3),
``ratio_min`` (from the fastest default run), ``runs``, the update counts of both and the
1-minute load average before and after. On a quiet machine the two cores slow each other a
little (they may share a physical core); the ratio is what this script is for.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time
from pathlib import Path

HYDRO = Path(__file__).with_name("hydro.py")


def start(n: int, timesteps: str) -> subprocess.Popen:
    """`hydro.py` at n^3 on one thread, its JSON line on stdout."""
    env = dict(os.environ, RAYON_NUM_THREADS="1")
    cmd = [sys.executable, str(HYDRO), "--n", str(n), "--quiet", "--timesteps", timesteps]
    return subprocess.Popen(cmd, stdout=subprocess.PIPE, text=True, env=env)


def result(proc: subprocess.Popen) -> dict:
    out, _ = proc.communicate()
    if proc.returncode != 0:
        raise SystemExit(f"hydro.py failed with status {proc.returncode}")
    return json.loads(out.strip().splitlines()[-1])


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--n", type=int, default=32, help="particles per side (default 32)")
    parser.add_argument(
        "--min-runs", type=int, default=3, help="default-scheme runs at least (default 3)"
    )
    args = parser.parse_args(argv)
    load_before = os.getloadavg()[0]
    glob = start(args.n, "global")
    runs = []
    while glob.poll() is None or len(runs) < args.min_runs:
        runs.append(result(start(args.n, "individual")))
    g = result(glob)
    us = [r["cpu_us_per_update"] for r in runs]
    mean = sum(us) / len(us)
    line = {
        "n": args.n,
        "global_us": round(g["cpu_us_per_update"], 3),
        "default_us": round(mean, 3),
        "default_us_min": round(min(us), 3),
        "default_us_max": round(max(us), 3),
        "ratio": round(mean / g["cpu_us_per_update"], 3),
        "ratio_min": round(min(us) / g["cpu_us_per_update"], 3),
        "runs": len(runs),
        "global_updates": g["updates"],
        "default_updates": runs[0]["updates"],
        "load_avg": [round(load_before, 2), round(os.getloadavg()[0], 2)],
        "date": time.strftime("%Y-%m-%d %H:%M"),
    }
    print(json.dumps(line), flush=True)


if __name__ == "__main__":
    main()
