"""MPI overhead on this machine: the 3D Sedov blast (``sphkit.problems.sedov``) for ``--steps``
steps (global steps, or with ``--scheme default`` sub-steps of the default individual steps),
serial (``sphkit.Simulation``, 2 threads and 1) beside ``sphkit.mpi`` on 1 rank x 2 threads and
2 ranks x 1 thread, each in its own process, the same steps from the same state.

Run it (from the repository root)::

    ./dev bench mpi --n 64 --steps 10
    .venv/bin/python benches/mpi.py --n 32 48 64 --steps 10
    .venv/bin/python benches/mpi.py --n 64 --steps 40 --scheme default

Prints one JSON line per n: wall seconds per step of each run, the CPU seconds per step
(all ranks), the MPI run's split (exchange / density / force / rest, rank 0), the halo
fractions (halo copies per owned particle and step, density and force pass), the
overhead of 2 ranks x 1 thread over 1 rank x 2 threads and over the serial run on 2 threads,
and the load average.
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

WORKER = r"""
import json, sys, time
import sphkit
n, steps, mode, scheme = int(sys.argv[1]), int(sys.argv[2]), sys.argv[3], sys.argv[4]
# global steps (the scheme these figures were first measured with) or the default
chosen = sphkit.problems.GLOBAL_SCHEME if scheme == "global" else {}
setup = sphkit.problems.sedov(dim=3, n=n, **chosen)
for _ in range(2):
    setup.step()  # past the start, where the blast's first steps are tiny
if mode == "serial":
    sim, rank, size = setup, 0, 1
else:
    from sphkit import mpi
    sim = mpi.Simulation.from_serial(setup)
    rank, size = sim.comm.rank, sim.comm.size
    sim.step()  # warm-up: the first decomposition moves every particle
    sim.timing = dict.fromkeys(sim.timing, 0.0)
    sim.halo_copies = sim.halo_density = 0
t0, c0, u0 = time.perf_counter(), time.process_time(), sim.updates
for _ in range(steps):
    sim.step()
wall, cpu = time.perf_counter() - t0, time.process_time() - c0
out = {"wall": wall, "cpu": cpu, "updates": sim.updates - u0, "time": sim.time}
if mode != "serial":
    out["cpu"] = sim.comm.allreduce(cpu)
    out["timing"] = {k: v for k, v in sim.timing.items()}
    out["halo"] = sim.comm.allreduce(sim.halo_copies)
    out["halo_density"] = sim.comm.allreduce(sim.halo_density)
    owned = sim.comm.allreduce(len(sim.f["mass"]))
    out["owned"] = owned
if rank == 0:
    print(json.dumps(out))
"""


def launch(n: int, steps: int, mode: str, ranks: int, threads: int, scheme: str) -> dict:
    env = dict(os.environ, RAYON_NUM_THREADS=str(threads))
    cmd = [sys.executable, "-c", WORKER, str(n), str(steps), mode, scheme]
    if mode != "serial":
        mpiexec = shutil.which("mpiexec") or str(Path(sys.executable).with_name("mpiexec"))
        cmd = [mpiexec, "-n", str(ranks), sys.executable, "-m", "mpi4py", "-c", WORKER]
        cmd += [str(n), str(steps), mode, scheme]
    done = subprocess.run(cmd, capture_output=True, text=True, env=env, check=True)
    return json.loads(done.stdout.strip().splitlines()[-1])


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, nargs="+", default=[64])
    ap.add_argument("--steps", type=int, default=10)
    ap.add_argument(
        "--ranks",
        type=int,
        nargs="+",
        default=[2, 4],
        help="rank counts of 1 thread each (beyond 2 this machine's 2 cores are oversubscribed: "
        "their halo fractions hold, their times do not)",
    )
    ap.add_argument("--scheme", choices=("global", "default"), default="global")
    args = ap.parse_args(argv)
    for n in args.n:
        load0 = os.getloadavg()[0]
        sch = args.scheme
        runs = {
            "serial_2threads": launch(n, args.steps, "serial", 1, 2, sch),
            "serial_1thread": launch(n, args.steps, "serial", 1, 1, sch),
            "mpi_1rank_2threads": launch(n, args.steps, "mpi", 1, 2, sch),
        }
        for k in sorted(set(args.ranks) | {2}):
            runs[f"mpi_{k}ranks_1thread"] = launch(n, args.steps, "mpi", k, 1, sch)
        per_step = {k: round(v["wall"] / args.steps, 4) for k, v in runs.items()}
        cpu_step = {k: round(v["cpu"] / args.steps, 4) for k, v in runs.items()}
        two = runs["mpi_2ranks_1thread"]
        per_rank = {}
        for k in sorted(set(args.ranks) | {2}):
            r = runs[f"mpi_{k}ranks_1thread"]
            per_rank[k] = {
                "particles_per_rank": n**3 // k,
                "halo_density": round(r["halo_density"] / (args.steps * n**3), 4),
                "halo_force": round(r["halo"] / (args.steps * n**3), 4),
                "exchange_s_per_step": round(r["timing"]["exchange"] / args.steps, 4),
            }
        line = {
            "bench": "mpi-sedov3d",
            "scheme": sch,
            "n": n,
            "particles": n**3,
            "steps": args.steps,
            # particle updates over the steps (the same in every run: the same sub-steps)
            "updates": {k: v["updates"] for k, v in runs.items()},
            "wall_s_per_step": per_step,
            "cpu_s_per_step": cpu_step,
            "split_s_per_step_rank0": {
                k: round(v / args.steps, 4) for k, v in two["timing"].items()
            },
            # halo copies per owned particle and step, of each pass, and rank 0's exchange time
            "halo_by_ranks": per_rank,
            "overhead_2ranks_vs_1rank_2threads": round(
                per_step["mpi_2ranks_1thread"] / per_step["mpi_1rank_2threads"] - 1, 3
            ),
            "overhead_2ranks_vs_serial_2threads": round(
                per_step["mpi_2ranks_1thread"] / per_step["serial_2threads"] - 1, 3
            ),
            "load_avg": [round(load0, 2), round(os.getloadavg()[0], 2)],
        }
        print(json.dumps(line), flush=True)


if __name__ == "__main__":
    main()
