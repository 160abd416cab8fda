"""Initial conditions: glass particle distributions.

A glass is a disordered but uniform arrangement of equal-mass particles: no lattice directions
(which imprint themselves on shocks and shear flows), and an SPH density far smoother than that
of random points. :func:`glass` relaxes one particle placed at random in each cell of a lattice
(a start with little large-scale noise) in a periodic box by damped displacements driven by the
SPH density excess (`sphkit_core::glass`: Diehl et al. 2015, PASA 32, e048, with a background
pressure that falls during the relaxation so that particles never pair up).
"""

from __future__ import annotations

import functools

import numpy as np

from . import _core

#: The largest glass relaxed directly per dimension; larger ones tile a copy of a smaller one
#: (a periodic glass tiles seamlessly, and its density scatter stays that of the tile).
TILE = {1: 4096, 2: 128, 3: 32}

#: Relaxation iterations per dimension.
ITERATIONS = {1: 200, 2: 300, 3: 150}


def glass(n: int, dim: int, boxsize: float = 1.0, seed: int = 0) -> np.ndarray:
    """``n**dim`` equal-mass particle positions in ``[0, boxsize)**dim`` arranged as a glass.

    The relaxation uses the cubic spline with ``eta = 2.4`` (the simulation default). With the
    simulation's own density estimate (h-rho iteration, ``eta = 2.4``, cubic spline) the density
    scatters by about 1e-4 rms in 2D and 4e-4 rms in 3D (see ``tests/test_glass.py`` for the
    measured values). Glasses larger than :data:`TILE` particles per side are tiled from the
    largest glass up to that size whose side divides ``n`` (so ``glass(64, 3)`` is 2 x 2 x 2
    copies of ``glass(32, 3)``), and each glass is computed once per process.

    Parameters
    ----------
    n : int
        Particles per side (at least 6).
    dim : int
        1, 2 or 3.
    boxsize : float
        Side of the periodic box.
    seed : int
        Seed of the random start; the same seed gives the same glass, bit for bit, on any number
        of threads.

    Returns
    -------
    ndarray, shape (n**dim, dim)
        Positions, a new array (the cached glass is never handed out).
    """
    n, dim = _check_int(n, "n", 6), _check_int(dim, "dim", 1)
    if dim > 3:
        raise ValueError(f"dim must be 1, 2 or 3, got {dim}")
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)):
        raise TypeError(f"seed must be an integer, got {type(seed).__name__}")
    boxsize = float(boxsize)
    if not (np.isfinite(boxsize) and boxsize > 0):
        raise ValueError(f"boxsize must be a finite number > 0, got {boxsize}")
    side = _tile_side(n, dim)
    unit = _unit_glass(side, dim, int(seed))
    copies = n // side
    if copies > 1:
        offsets = np.stack(np.meshgrid(*[np.arange(copies)] * dim, indexing="ij"), axis=-1).reshape(
            -1, dim
        )
        unit = ((unit[None, :, :] + offsets[:, None, :]) / copies).reshape(-1, dim)
    return unit * boxsize


def _check_int(value, name: str, minimum: int) -> int:
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)):
        raise TypeError(f"{name} must be an integer, got {type(value).__name__}")
    if value < minimum:
        raise ValueError(f"{name} must be >= {minimum}, got {value}")
    return int(value)


def _tile_side(n: int, dim: int) -> int:
    """The side of the glass to tile: n itself if small enough, else its largest divisor up to
    the tile size (at least 8), else n (relaxed directly)."""
    limit = TILE[dim]
    if n <= limit:
        return n
    for side in range(limit, 7, -1):
        if n % side == 0:
            return side
    return n


@functools.lru_cache(maxsize=16)
def _unit_glass(n: int, dim: int, seed: int) -> np.ndarray:
    """A glass of n**dim particles in the unit box (cached; read-only)."""
    rng = np.random.default_rng(seed)
    cells = np.stack(np.meshgrid(*[np.arange(n)] * dim, indexing="ij"), axis=-1).reshape(-1, dim)
    start = (cells + rng.random(cells.shape)) / n
    pos, _ = _core.relax_glass(
        np.ascontiguousarray(start),
        [1.0] * dim,
        "cubic_spline",
        2.4,
        ITERATIONS[dim],
        0.2,
        0.0,
        0.9,
        0.1,
        0.001,
    )
    # the relaxation returns particles in tree order: sort them along a lattice for a tidy order
    order = np.lexsort(np.floor(pos * n).T[::-1].astype(np.int64))
    pos = np.ascontiguousarray(pos[order])
    pos.setflags(write=False)
    return pos
