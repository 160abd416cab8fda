"""Sums over ranks that do not depend on how the particles are split: each value is cut to a
fixed-point integer on a grid every rank agrees on, and integers add exactly in any order."""

from __future__ import annotations

import math

import numpy as np
from mpi4py import MPI

#: Fixed-point bits below the largest value's leading bit.
BITS = 52
#: Values summed per int64 partial (each below 2^53, so a chunk stays below 2^63).
CHUNK = 512


def exact_sum(comm, x: np.ndarray) -> float:
    """``sum(x)`` over all ranks, the same bits on any number of ranks: each value rounded down
    to a multiple of ``2^(e - BITS)``, e the exponent of the largest |x| anywhere."""
    x = np.asarray(x, dtype=np.float64).ravel()
    top = float(np.max(np.abs(x))) if len(x) else 0.0
    top = comm.allreduce(top, op=MPI.MAX)
    if top == 0.0:
        return 0.0
    e = math.frexp(top)[1]
    q = np.floor(np.ldexp(x, BITS - e)).astype(np.int64)
    local = sum(int(c) for c in np.add.reduceat(q, np.arange(0, len(q), CHUNK))) if len(q) else 0
    total = comm.allreduce(local, op=MPI.SUM)
    return math.ldexp(float(total), e - BITS)
