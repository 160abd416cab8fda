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
from .kernels import check_kernel_name

#: The largest glass relaxed directly per dimension; larger ones tile a copy of a smaller one
#: (a periodic glass tiles seamlessly, and its density scatter stays that of the tile).
TILE = {1: 4096, 2: 128, 3: 32}

#: Relaxation iterations per dimension.
ITERATIONS = {1: 200, 2: 300, 3: 150}

#: Iterations, step and damping of the settling into force equilibrium (``kernel=`` given).
SETTLE = {"iterations": 400, "step": 0.03, "damping": 0.95}

#: Relaxation towards a target density (``density=`` given): rounds (times n // 64 for more
#: than 64 per side), iterations, step and damping of each, and the background pressure,
#: falling geometrically over the rounds (the target and its gradient are evaluated afresh
#: where the particles are before each round); then, with ``kernel=``, rounds of settling.
UNEVEN = {
    "rounds": 12,
    "iterations": 40,
    "step": 0.15,
    "damping": 0.9,
    "p_start": 0.3,
    "p_end": 0.003,
    "settle_rounds": 4,
    "settle_iterations": 40,
}


def glass(
    n: int,
    dim: int,
    boxsize: float = 1.0,
    seed: int = 0,
    kernel: str | None = None,
    eta: float = 2.4,
    density=None,
) -> np.ndarray:
    """``n**dim`` equal-mass particle positions in ``[0, boxsize)**dim`` arranged as a glass.

    Without ``kernel``: a glass of uniform density. The relaxation uses the cubic spline with
    ``eta = 2.4`` (the simulation default); with the simulation's own density estimate (h-rho
    iteration, ``eta = 2.4``, cubic spline) the density scatters by about 1e-4 rms in 2D and
    4e-4 rms in 3D (see ``tests/test_glass.py`` for the measured values).

    With ``kernel`` (and ``eta``): the uniform glass then settled into the static equilibrium
    of the simulation's own pressure forces with that kernel and ``eta``
    (`sphkit_core::glass::settle`), the start for a gas at rest or in pressure balance. A
    uniform density is not force-free: on the uniform glass a gas at rest with the cubic spline
    and eta = 2.4 moves at 2 % of the sound speed by t = 0.3 (64^2; the settled glass: 0.3 %).
    The equilibrium's density is not quite uniform: 3e-3 rms with the cubic spline at eta = 2.4
    (2D and 3D), 4e-4 with the quintic at eta = 3.0 in 2D.

    With ``density`` (a function of positions, shape (m, dim), returning the target density at
    each, any scale; periodic in the box): the uniform glass relaxed towards that density
    (`sphkit_core::glass::relax_towards`, the uniform relaxation with each particle's h and
    excess from its target and a background pressure that falls over the :data:`UNEVEN`
    rounds; the target and its gradient re-evaluated where the particles are before each
    round). In 1D the lattice is mapped through the target's cumulative mass instead (exact).
    For ``1 + 0.5 sin(2 pi x)`` the SPH density (h-rho, eta = 2.4) over the target scatters
    about its mean by 3.2e-4 rms at 32^2, 2.5e-4 at 64^2 and 5.7e-4 at 16^3, 4.1e-3 at worst
    (see ``tests/test_glass.py``); the cost grows with the rounds (64^2: 4 s, 16^3: 13 s on
    2 cores). With ``kernel`` the result is then settled, in rounds, into the force
    equilibrium of a gas at uniform pressure (isothermal sound speeds ``c2 = 1 / density``).
    Contrasts of a few are reached this way; for larger ones start from a stretched set-up and
    :func:`settle`.

    Glasses larger than :data:`TILE` particles per side are tiled from the largest glass up to
    that size whose side divides ``n`` (so ``glass(64, 3)`` is 2 x 2 x 2 copies of
    ``glass(32, 3)``), and each glass is computed once per process.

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
    kernel : str, optional
        Settle the glass into the force equilibrium of this kernel (any of
        :func:`sphkit.kernel_names` but ``top_hat``).
    eta : float
        The ``eta`` of that equilibrium (``h = eta (m / rho)^(1/dim)``, h the support radius).
    density : callable, optional
        Target density profile ``density(pos) -> (m,)``, positive and finite.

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
    if kernel is not None:
        eta = _check_settling(kernel, eta)
    side = _tile_side(n, dim)
    unit = _unit_glass(side, dim, int(seed))
    if kernel is not None:
        unit = _settled_glass(side, dim, int(seed), kernel, eta)
    copies = n // side
    if copies > 1:
        offsets = np.stack(np.meshgrid(*[np.arange(copies)] * dim, indexing="ij"), axis=-1).reshape(
            -1, dim
        )
        unit = ((unit[None, :, :] + offsets[:, None, :]) / copies).reshape(-1, dim)
    if density is not None:
        return _towards(unit * boxsize, density, kernel, eta, boxsize)
    return unit * boxsize


def _towards(
    pos: np.ndarray, density, kernel: str | None, eta: float, boxsize: float
) -> np.ndarray:
    """``pos`` relaxed (then, with ``kernel``, settled) towards the target ``density`` (see
    :func:`glass`)."""
    if not callable(density):
        raise TypeError(f"density must be a function of positions, got {type(density).__name__}")
    n, dim = pos.shape
    side = round(n ** (1.0 / dim))
    if dim == 1:
        unit = _stretched_line(density, n, boxsize)
    else:
        unit = np.ascontiguousarray(pos / boxsize)
        rounds = UNEVEN["rounds"] * max(1, side // 64)
        ratio = UNEVEN["p_end"] / UNEVEN["p_start"]
        for r in range(rounds):
            rho, grad = _target(density, unit, boxsize)
            p0 = UNEVEN["p_start"] * ratio ** (r / max(rounds - 1, 1))
            unit, _ = _core.relax_glass(
                unit, [1.0] * dim, "cubic_spline", 2.4, UNEVEN["iterations"], UNEVEN["step"],
                0.0, UNEVEN["damping"], p0, p0, rho, grad,
            )  # fmt: skip
    pos = unit * boxsize
    if kernel is None:
        return pos
    for _ in range(UNEVEN["settle_rounds"]):
        rho, _ = _target(density, pos / boxsize, boxsize, gradient=False)
        pos = settle(
            pos, kernel, eta, boxsize, c2=rho.mean() / rho, iterations=UNEVEN["settle_iterations"]
        )
    return pos


def _stretched_line(density, n: int, boxsize: float) -> np.ndarray:
    """In 1D, the lattice mapped through the inverse of the target's cumulative mass (on a grid
    of 64 points per particle): equal masses at exactly the target's density."""
    grid = (np.arange(64 * n) + 0.5) / (64 * n)
    rho, _ = _target(density, grid[:, None], boxsize, gradient=False)
    cdf = np.concatenate([[0.0], np.cumsum(rho)])
    cdf /= cdf[-1]
    edges = np.arange(64 * n + 1) / (64 * n)
    x = np.interp((np.arange(n) + 0.5) / n, cdf, edges)
    return np.ascontiguousarray(np.minimum(x, np.nextafter(1.0, 0.0))[:, None])


def _target(density, unit: np.ndarray, boxsize: float, gradient: bool = True):
    """The target density at ``unit * boxsize`` (checked) and its gradient there in the unit
    box's coordinates, by central differences over a hundredth of the mean spacing (positions
    wrapped into the box)."""

    def at(x):
        rho = np.asarray(density(x * boxsize), dtype=np.float64)
        if rho.shape != (len(x),):
            raise ValueError(
                f"density: must return one value per position, shape ({len(x)},), got {rho.shape}"
            )
        if not np.all(np.isfinite(rho) & (rho > 0)):
            raise ValueError("density: must return finite values > 0")
        return rho

    rho = at(unit.copy())
    if not gradient:
        return rho, None
    n, dim = unit.shape
    eps = 0.01 * n ** (-1.0 / dim)
    grad = np.empty((n, dim))
    for a in range(dim):
        up, down = unit.copy(), unit.copy()
        up[:, a] = (up[:, a] + eps) % 1.0
        down[:, a] = (down[:, a] - eps) % 1.0
        grad[:, a] = (at(up) - at(down)) / (2 * eps)  # per unit of the unit box
    return rho, grad


def settle(
    pos,
    kernel: str = "cubic_spline",
    eta: float = 2.4,
    boxsize: float = 1.0,
    c2=None,
    iterations: int = SETTLE["iterations"],
    formulation: str = "density_energy",
) -> np.ndarray:
    """Equal-mass positions in the periodic box ``[0, boxsize)^dim`` moved into the static
    equilibrium of the simulation's pressure forces with ``kernel`` and ``eta``, each particle
    with its own isothermal sound speed squared ``c2`` (``P_i = c2_i rho_i``; default all
    equal): for a set-up in pressure balance (a contact discontinuity, a smooth density profile),
    give ``c2 = P / rho_target`` and set ``u = c2 / (gamma - 1)`` afterwards. ``formulation``
    is the simulation's (``"pressure_energy"``: the equilibrium of ``P_i = sum_j m_j c2_j
    W_ij``). Returns the new positions in the order of ``pos``
    (`sphkit_core::glass::settle`)."""
    eta = _check_settling(kernel, eta)
    pos = np.ascontiguousarray(pos, dtype=np.float64)
    if pos.ndim != 2 or not 1 <= pos.shape[1] <= 3:
        raise ValueError(f"pos: must have shape (n, dim) with dim 1..3, got {pos.shape}")
    boxsize = float(boxsize)
    if c2 is not None:
        c2 = np.ascontiguousarray(c2, dtype=np.float64)
        if c2.shape != (len(pos),):
            raise ValueError(
                f"c2: needs one value per particle, shape ({len(pos)},), got {c2.shape}"
            )
    out, _ = _core.settle_glass(
        pos / boxsize,
        [1.0] * pos.shape[1],
        kernel,
        eta,
        int(iterations),
        SETTLE["step"],
        SETTLE["damping"],
        c2,
        formulation,
    )
    return out * boxsize


@functools.lru_cache(maxsize=16)
def _settled_glass(n: int, dim: int, seed: int, kernel: str, eta: float) -> np.ndarray:
    """The uniform glass settled into the force equilibrium of ``kernel``, ``eta`` (cached;
    read-only; in the uniform glass's order)."""
    pos = settle(_unit_glass(n, dim, seed), kernel, eta)
    pos.setflags(write=False)
    return pos


def _check_settling(kernel: str, eta) -> float:
    """The kernel and eta of a settling, checked; returns eta as a float."""
    check_kernel_name(kernel)
    if kernel == "top_hat":
        raise ValueError("kernel: top_hat exerts no force, so nothing can settle with it")
    eta = float(eta)
    if not (np.isfinite(eta) and eta > 0):
        raise ValueError(f"eta must be a finite number > 0, got {eta}")
    return eta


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
