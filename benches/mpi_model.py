"""A model of sphkit.mpi's weak and strong scaling, from the halo geometry measured by
``benches/mpi.py`` and stated machine assumptions; prints one JSON line per case.

What is measured (this machine, ``./dev bench mpi``): the halo is 3 particle layers deep in the
density pass and 2 in the force pass (a lattice of spacing dx, eta = 2.4: supports of 2.4 dx,
the density halo 1.3 supports); slabs (2 ranks in a periodic box) receive 2 faces, columns (4
ranks) 4; the step costs ``US_PER_UPDATE`` us per particle and core.

What is modelled (not measured): compact domains of N_r particles, cubes of side s = N_r^(1/3)
spacings with a surface factor ``SURFACE`` for the ragged Morton domains, halo fraction
``f = SURFACE ((1 + 2w/s)^3 - 1)`` (w the layer depth); halo bytes per step = N_r (f_d B_d +
f_f B_f) with B_d = 68 and B_f = 132 bytes per particle (the fields each pass sends); exchange
time = bytes / bandwidth + messages x latency (26 neighbour ranks, 4 exchanges a step: migration,
two halos, and the collectives: the cost histogram's Allreduce of 2^16 int64 and the box
Allgather, log2(P) rounds each); all halo bytes cross the network (conservative); one rank per
core, ``RANKS_PER_NODE`` ranks sharing a node's bandwidth.
"""

from __future__ import annotations

import argparse
import json
import math

#: CPU microseconds per particle update and core (./dev bench hydro, 64^3 global steps: 8.9).
US_PER_UPDATE = 8.9
#: Halo depth in particle layers: density pass, force pass (measured, benches/mpi.py).
LAYERS = (3, 2)
#: Bytes per halo particle: density pass (pos, mass, id, v, u), force pass (+ h, rho, Omega,
#: smoothed U, A, alpha, div v, curl v).
BYTES = (68, 132)
#: Ragged Morton domains have more surface than cubes.
SURFACE = 1.5
#: Network: bandwidth per node (100 Gb/s InfiniBand) and latency per message.
BANDWIDTH = 12.5e9
LATENCY = 2e-6
RANKS_PER_NODE = 32
NEIGHBOUR_RANKS = 26
#: Local work of the exchanges per owned particle and step (Morton keys, the cost histogram,
#: halo selection, copies; numpy on one core), measured: benches/mpi.py, 64^3 on 2 ranks.
BOOKKEEPING_US = 0.5
HIST_BYTES = 8 * 2**16


def halo_fraction(n_rank: float, layers: int) -> float:
    s = n_rank ** (1.0 / 3.0)
    return min(SURFACE * ((1.0 + 2.0 * layers / s) ** 3 - 1.0), 26.0)


def step(n_total: float, ranks: int) -> dict:
    n_rank = n_total / ranks
    f_d, f_f = (halo_fraction(n_rank, w) for w in LAYERS)
    halo_bytes = n_rank * (f_d * BYTES[0] + f_f * BYTES[1])
    per_rank_bw = BANDWIDTH / min(ranks, RANKS_PER_NODE)
    rounds = max(1, math.ceil(math.log2(max(ranks, 2))))
    collectives = rounds * (2 * LATENCY + HIST_BYTES / per_rank_bw)
    exchange = halo_bytes / per_rank_bw + 4 * NEIGHBOUR_RANKS * LATENCY + collectives
    # the bookkeeping around the messages (keys, selection, copies), measured per particle
    exchange += n_rank * BOOKKEEPING_US * 1e-6
    if ranks == 1:
        exchange, f_d, f_f, halo_bytes = 0.0, 0.0, 0.0, 0.0
    # halo particles are neighbours, not computed: they add to the tree builds (~5 % of a step)
    compute = n_rank * US_PER_UPDATE * 1e-6 * (1.0 + 0.05 * (f_d + f_f))
    return {
        "particles": n_total,
        "ranks": ranks,
        "particles_per_rank": round(n_rank),
        "halo_fraction": [round(f_d, 3), round(f_f, 3)],
        "halo_MB_per_rank_step": round(halo_bytes / 1e6, 2),
        "compute_s": round(compute, 4),
        "exchange_s": round(exchange, 5),
        "step_s": round(compute + exchange, 4),
    }


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.parse_args(argv)
    # weak scaling: 1e6 particles per rank, 1 to 1000 ranks
    base = step(1e6, 1)["step_s"]
    for ranks in (1, 8, 64, 1000):
        row = step(1e6 * ranks, ranks)
        row["case"] = "weak"
        row["efficiency"] = round(base / row["step_s"], 3)
        print(json.dumps(row))
    # strong scaling: 1e9 particles, 100 to 10000 ranks (efficiency against 100 ranks)
    ref = step(1e9, 100)
    for ranks in (100, 1000, 10000):
        row = step(1e9, ranks)
        row["case"] = "strong"
        row["efficiency"] = round(ref["step_s"] * 100 / (row["step_s"] * ranks), 3)
        print(json.dumps(row))


if __name__ == "__main__":
    main()
