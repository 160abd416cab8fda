"""Standard test problems, each returning a ready :class:`sphkit.Simulation`.

- :func:`sod`: the Sod (1978) shock tube in 1D, as a 2D strip or as a 3D slab;
- :func:`sedov`: the Sedov-Taylor point explosion in 2D or 3D;
- :func:`gresho`: the Gresho-Chan vortex (2D);
- :func:`kelvin_helmholtz`: the McNally, Lyra & Passy (2012) Kelvin-Helmholtz instability (2D);
- :func:`noh`: the Noh (1987) implosion in 1, 2 or 3D;
- :func:`square`: the Saitoh & Makino (2013) square test (2D).

Every problem takes scheme options as keyword overrides, and the returned simulation carries
``origin`` and ``boxsize``.
"""

from __future__ import annotations

import numpy as np

from . import exact, ics
from .kernels import Kernel
from .sim import Simulation
from .sim.simulation import GLOBAL_SCHEME as GLOBAL_SCHEME  # re-exported

#: The 2D problems' kernel and eta (28 neighbours): on a glass settled into this kernel's
#: force equilibrium a gas at rest stays at rest to 1e-3 of its sound speed, and the density
#: scatters by 4e-4 rms (see :func:`sphkit.ics.glass`).
KERNEL_2D = "quintic"
ETA_2D = 3.0

#: Individual time steps as the library runs them by default (:data:`sphkit.sim.SCHEME_DEFAULTS`):
#: total-energy kicks, with which the force loop books each pair's energy exchange once for
#: both neighbours whatever their time bins (so the total energy is conserved to round-off and
#: no shared hot bin is needed), and no internal-energy criterion (Courant and force criteria
#: only). 3D Sedov 64^3 to t = 0.1: 8.0 M particle updates, energy error -4.7e-12
#: (internal-energy kicks with the energy criterion and the hot bin: 32.8 M, 5.8e-5). The
#: global-step scheme is ``GLOBAL_SCHEME`` (``sedov(..., **GLOBAL_SCHEME)``).
INDIVIDUAL_SCHEME = {"timesteps": "individual", "total_energy": True, "energy_factor": 0.0}

#: The formulation of the problems with contact discontinuities (square, Kelvin-Helmholtz):
#: pressure-energy SPH (Hopkins 2013), whose pressure is smooth across a contact, so that no
#: spurious surface tension holds the fluids apart (KH n = 128, M / M_linear at t = 0.6 / 0.8
#: from the lattice start, quintic at eta = 3.0, alpha_u = 1: 0.967 / 0.943 against
#: density-energy's 0.949 / 0.925; from the glass start at t = 0.6: 0.905 against 0.826).
FORMULATION_CONTACTS = "pressure_energy"

#: The Gresho vortex's kernel and eta (113 neighbours in 2D): the vortex is steady, so all its
#: error is the zeroth-order error of the SPH pressure gradient, which falls with the neighbour
#: number (Read et al. 2010; Dehnen & Aly 2012). Measured at n = 64, t = 1: L1(v_phi) = 0.076
#: with the quintic at eta = 3.0, 0.048 with Wendland C4 at eta = 4.5, 0.041 at 5.2, 0.0375 at 6.0.
KERNEL_GRESHO = "wendland_c4"
ETA_GRESHO = 6.0

#: Sod's states: (rho, v, P) left (x < 0) and right, gamma = 1.4.
SOD_LEFT = (1.0, 0.0, 1.0)
SOD_RIGHT = (0.125, 0.0, 0.1)
SOD_GAMMA = 1.4


def _lattice_1d(x0: float, x1: float, spacing: float) -> np.ndarray:
    count = int(round((x1 - x0) / spacing))
    return x0 + (np.arange(count) + 0.5) * spacing


def sod(
    dim: int = 1,
    n: int = 800,
    width: int = 16,
    kernel: str = "cubic_spline",
    start: str = "lattice",
    **scheme,
):
    """The Sod shock tube in the periodic tube ``[-1, 1)``: left (x < 0) rho = 1, P = 1; right
    rho = 0.125, P = 0.1; gamma = 1.4; equal-mass particles, ``n`` per unit length on the
    dense side. The periodic tube has a second, mirrored discontinuity at x = +-1 whose waves
    stay outside ``|x| < 0.4`` until t = 0.2.

    In 1D the tube defaults to ``eta = 2.0`` (4 neighbours): at n = 800, t = 0.2 the viscosity
    switch gives L1(rho) = 0.0030 against 0.0031 for a constant alpha = 1; with the library's
    ``eta = 2.4`` the two give 0.0043 and 0.0042.

    ``dim = 2``: a square lattice (spacing 1/n) on the left and, on the right, the sublattice of
    every eighth of its sites (a square lattice of spacing ``2 sqrt(2) / n`` rotated by 45
    degrees, so that it tiles the strip ``width / n`` wide, ``width`` a multiple of 4), with the
    library's ``eta = 2.4``: L1(rho) = 0.0142 at n = 128, 0.0109 at n = 256 (``width`` 16; 0.0109
    at eta = 3.0 and n = 128, width 32).

    ``dim = 3``: face-centred cubic lattices (four sites per cell, about n^3 per unit volume on
    the left; cells twice as large on the right) in a slab ``width / n`` wide and periodic
    across, at the library's ``eta = 2.4`` (58 neighbours). The rarefaction stretches the gas
    2.3 times along x; a simple cubic lattice's planes across x (1 / n apart) then stand
    farther apart than the kernel resolves, and at eta = 2.4 the plateau behind the
    rarefaction comes out 18 % too dense. The FCC's planes are half a cell (0.7 / n) apart,
    and its cells start squeezed along x to :data:`SOD_FCC_SQUEEZE` of their side across, so
    that the stretched lattice is less anisotropic. Each axis holds an even number of whole
    cells (the cells' sides are rounded to fit, the squeeze kept; the mass per particle makes
    the densities exact): at ``width = 16`` the slab is 10 cells across, and the left holds
    9-12 % more particles per unit volume than n^3 at n = 48 ... 128 (3-4 % per unit length).
    t = 0.2, L1(rho) at n = 48 / 64 / 80 / 128: 0.0138 / 0.0104 / 0.0094 / 0.0074
    (simple cubic lattice at eta = 2.4, n = 48 / 64: 0.030 / 0.0298; at eta = 3.0, 113
    neighbours, n = 48 / 64 / 80: 0.0153 / 0.0127 / 0.0105; glass at eta = 2.4: 0.0214 / 0.0178
    / 0.0153). ``start = "glass"`` (3D) fills each side with copies of a periodic glass cube of
    ``width`` (left) or ``width / 2`` (right) particles per side (``n`` a multiple of
    ``width``).
    """
    if dim not in (1, 2, 3):
        raise ValueError(f"dim: the Sod problem is set up in 1, 2 or 3 dimensions, got {dim}")
    if start not in ("lattice", "glass") or (start == "glass" and dim != 3):
        raise ValueError(f'start: must be "lattice", or "glass" in 3D, got {start!r}')
    # equal-mass particles: the right-hand lattice spacing is 8 (1D) or 2 sqrt(2) (2D, in
    # steps of 2 along x) times the left's; the 3D lattices' cells are fitted to any n
    step = {1: 8, 2: 4, 3: 1}[dim]
    if int(n) < 8 or int(n) % step:
        multiple = f" and a multiple of {step}" if step > 1 else ""
        raise ValueError(f"n: must be >= 8{multiple} in {dim}D, got {n}")
    n = int(n)
    (rho_l, _, p_l), (rho_r, _, p_r) = SOD_LEFT, SOD_RIGHT
    dx = 1.0 / n
    if dim == 1:
        ratio = rho_l / rho_r  # spacing ratio of equal-mass particles
        xl = _lattice_1d(-1.0, 0.0, dx)
        xr = _lattice_1d(0.0, 1.0, dx * ratio)
        pos = np.concatenate([xl, xr])[:, None]
        mass = rho_l * dx
        boxsize, origin = [2.0], [-1.0]
    elif dim == 2:
        pos = _sod_strip(n, width)
        mass = rho_l * dx**2
        boxsize, origin = [2.0, width * dx], [-1.0, 0.0]
    else:
        if start == "glass":
            if width % 2:
                raise ValueError(f"width: must be even in 3D, got {width}")
            side = width * dx
            left, right = _glass_tube(n, width, side)
            mass = rho_l * dx**3
        else:
            left, right, side = _fcc_tube(n, width)
            mass = rho_l * side**2 / len(left)
        pos = np.concatenate([left, right])
        boxsize, origin = [2.0, side, side], [-1.0, 0.0, 0.0]
    # the 1D tube's resolution default (measured at n = 800; see above)
    scheme.setdefault("eta", 2.0 if dim == 1 else 2.4)
    is_left = pos[:, 0] < 0
    gamma = scheme.pop("gamma", SOD_GAMMA)
    u = np.where(is_left, p_l / ((gamma - 1) * rho_l), p_r / ((gamma - 1) * rho_r))
    return Simulation(
        pos, None, mass, u, boxsize=boxsize, origin=origin, kernel=kernel, gamma=gamma, **scheme
    )


def _sod_strip(n: int, width: int) -> np.ndarray:
    """The 2D Sod tube's lattices: left sites ``((i + 1/2) dx, (j + 1/2) dx)`` for ``-n <= i <
    0``; right, the sites with i and j even and ``i + j`` a multiple of 4 (one in eight), moved
    by ``dx / 2`` along x so that the gaps across x = 0 and x = +-1 are 1.5 dx."""
    if width % 4:
        raise ValueError(f"width: must be a multiple of 4 in 2D, got {width}")
    dx = 1.0 / n
    i, j = np.meshgrid(np.arange(-n, 0), np.arange(width), indexing="ij")
    left = np.stack([(i + 0.5) * dx, (j + 0.5) * dx], axis=-1).reshape(-1, 2)
    i, j = np.meshgrid(np.arange(0, n, 2), np.arange(0, width, 2), indexing="ij")
    keep = (i + j) % 4 == 0
    right = np.stack([(i[keep] + 1.0) * dx, (j[keep] + 0.5) * dx], axis=-1)
    return np.concatenate([left, right])


#: The 3D Sod lattice's cells along x as a fraction of their side across: the rarefaction
#: stretches the gas 2.3 times along x, and a lattice squeezed a little along x at the start
#: is less anisotropic behind it. L1(rho) at t = 0.2 and n = 48 / 64 / 80 / 128 with (near)
#: cube cells: 0.0160 / 0.0140 / 0.0131 / 0.0092; with these cells (0.88): 0.0138 / 0.0104 /
#: 0.0094 / 0.0074. At n = 64, squeezed to 0.82: 0.0131; to 0.68: 0.0180; stretched to 1.19:
#: 0.0224.
SOD_FCC_SQUEEZE = 0.88

#: The face-centred cubic cell's four sites, in units of the cell side.
FCC_BASIS = np.array([[0.0, 0.0, 0.0], [0.5, 0.5, 0.0], [0.5, 0.0, 0.5], [0.0, 0.5, 0.5]])


def _fcc_block(cells: tuple[int, int], cell: tuple[float, float], x0: float) -> np.ndarray:
    """FCC sites in ``cells[0]`` cells along x (side ``cell[0]``) from ``x0`` and ``cells[1]``
    cells along y and z (side ``cell[1]``), a quarter cell in from each face."""
    i, j, k = np.meshgrid(*(np.arange(c) for c in (cells[0], cells[1], cells[1])), indexing="ij")
    corners = np.stack([i, j, k], axis=-1).reshape(-1, 1, 3)
    sites = (corners + FCC_BASIS + 0.25).reshape(-1, 3)
    return sites * [cell[0], cell[1], cell[1]] + [x0, 0.0, 0.0]


def _fcc_tube(n: int, width: int) -> tuple[np.ndarray, np.ndarray, float]:
    """The 3D Sod tube's lattices: FCC on the left ([-1, 0)) with about n^3 sites per unit
    volume, its cells squeezed along x to ``SOD_FCC_SQUEEZE`` of their side across, and the
    same lattice with cells twice as large on the right, so that equal masses give the density
    ratio 8. Each axis holds an even number of left cells, so the right's doubled cells fit
    too. Returns the two halves and the slab's side ``width / n``."""
    side = width / n
    across_side = (4.0 / SOD_FCC_SQUEEZE) ** (1 / 3) / n  # a_x a_y^2 = 4 / n^3
    across = 2 * max(1, round(side / across_side / 2))
    along = 2 * max(1, round(1.0 / (SOD_FCC_SQUEEZE * side / across) / 2))
    cell = (1.0 / along, side / across)
    left = _fcc_block((along, across), cell, -1.0)
    right = _fcc_block((along // 2, across // 2), (2 * cell[0], 2 * cell[1]), 0.0)
    return left, right, side


def _glass_tube(n: int, width: int, side: float) -> tuple[np.ndarray, np.ndarray]:
    """The two halves of the 3D Sod tube as copies of periodic glass cubes of side ``side``
    along x: ``width^3`` particles per cube on the left ([-1, 0)), ``(width / 2)^3`` on the
    right ([0, 1))."""
    if n % width:
        raise ValueError(f"n: must be a multiple of width ({width}) with a glass, got {n}")
    offsets = np.arange(n // width)[:, None] * np.array([side, 0.0, 0.0])
    halves = []
    for per_side, x0 in ((width, -1.0), (width // 2, 0.0)):
        cube = ics.glass(per_side, 3) * side
        halves.append((cube[None] + offsets[:, None] + [x0, 0.0, 0.0]).reshape(-1, 3))
    return halves[0], halves[1]


def sedov(
    dim: int = 3,
    n: int = 32,
    energy: float = 1.0,
    p_background: float = 1e-6,
    kernel: str = "cubic_spline",
    start: str = "lattice",
    **scheme,
):
    """The Sedov-Taylor blast wave: uniform rho = 1 on an ``n^dim`` lattice (``start =
    "glass"``: the uniform glass :func:`sphkit.ics.glass`) in the periodic box
    ``[-0.5, 0.5)^dim``, ``energy`` deposited with cubic-spline weights (support radius 2.5
    lattice spacings) in the central particles, background pressure ``p_background``,
    gamma = 5/3 by default.

    The lattice is the default start: the glass is no closer to the similarity solution and
    breaks the blast's symmetry. Measured (2026-12-23, default scheme; refined radius of the
    binned density's peak against the shock radius, L1 of rho over the particles within 1.2
    shock radii, linear momentum ``|sum m v| / sum m |v|``), lattice against glass: 2D
    n = 64, t = 0.05: -2.09 % / 0.415 / 7.8e-16 against -1.18 % / 0.446 / 5.6e-4; n = 128:
    -1.82 % / 0.304 / 4.6e-15 against -1.89 % / 0.291 / 3.5e-4; 3D n = 32, t = 0.1: -1.64 % /
    0.466 / 1.2e-15 against -1.42 % / 0.468 / 8.1e-5.
    """
    if dim not in (2, 3):
        raise ValueError(f"dim: the Sedov problem is set up in 2 or 3 dimensions, got {dim}")
    if int(n) < 4:
        raise ValueError(f"n: must be an integer >= 4, got {n}")
    if start not in ("lattice", "glass"):
        raise ValueError(f'start: must be "lattice" or "glass", got {start!r}')
    n = int(n)
    dx = 1.0 / n
    axis = _lattice_1d(-0.5, 0.5, dx)
    pos = np.stack(np.meshgrid(*([axis] * dim), indexing="ij"), -1).reshape(-1, dim)
    if start == "glass":
        pos = ics.glass(_check_n(n, 6), dim) - 0.5
    mass = dx**dim
    gamma = scheme.pop("gamma", 5.0 / 3.0)
    r = np.sqrt((pos**2).sum(1))
    weights = Kernel("cubic_spline", dim).w(r, 2.5 * dx)
    u = p_background / ((gamma - 1) * 1.0) + energy * weights / (weights.sum() * mass)
    return Simulation(
        pos,
        None,
        mass,
        u,
        boxsize=[1.0] * dim,
        origin=[-0.5] * dim,
        kernel=kernel,
        gamma=gamma,
        **scheme,
    )


def _check_n(n, minimum: int = 8) -> int:
    if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < minimum:
        raise ValueError(f"n: must be an integer >= {minimum}, got {n!r}")
    return int(n)


def gresho(n: int = 64, kernel: str = KERNEL_GRESHO, **scheme):
    """The Gresho-Chan (1990) vortex: rho = 1 in the periodic box ``[0, 1)^2``, centre
    (0.5, 0.5), gamma = 5/3, ``v_phi = 5 r`` (r < 0.2), ``2 - 5 r`` (r < 0.4), 0 outside, and the
    pressure that balances it (:func:`sphkit.exact.gresho`); steady, so the exact solution at any
    time is the initial state.

    Defaults: ``n^2`` particles on a glass settled for Wendland C4 at ``eta = 6.0`` (113
    neighbours; :data:`KERNEL_GRESHO`, :data:`ETA_GRESHO`), the scheme's defaults otherwise
    (Cullen & Dehnen switch).
    """
    n = _check_n(n)
    scheme.setdefault("eta", ETA_GRESHO)
    pos = ics.glass(n, 2, kernel=kernel, eta=scheme["eta"])
    gamma = scheme.pop("gamma", 5.0 / 3.0)
    vel = exact.gresho_velocity(pos)
    u = exact.gresho_pressure(pos) / (gamma - 1.0)
    return Simulation(pos, vel, 1.0 / n**2, u, boxsize=1.0, kernel=kernel, gamma=gamma, **scheme)


def _select(pos: np.ndarray, inside: np.ndarray, keep_inside: bool) -> np.ndarray:
    return pos[inside] if keep_inside else pos[~inside]


def square(n: int = 64, kernel: str = KERNEL_2D, settle: bool | None = None, **scheme):
    """The square test (Saitoh & Makino 2013, ApJ 768, 44): rho = 4 in the central square
    ``[1/4, 3/4)^2`` of the periodic box ``[0, 1)^2``, 1 outside, P = 2.5 everywhere, at rest,
    gamma = 5/3, equal masses (``n`` particles per unit length outside, ``2 n`` inside); the
    exact solution is the initial state.

    Defaults: pressure-energy SPH (:data:`FORMULATION_CONTACTS`) with :data:`SQUARE_SCHEME`
    (a viscosity floor, half the conductivity, no velocity term in the conduction speed), on
    glasses of ``n^2`` (outside) and ``(2 n)^2`` (inside) particles, settled for the quintic
    kernel at ``eta = 3.0`` (:data:`KERNEL_2D`, :data:`ETA_2D`), cut along the square. With
    ``settle`` (the default for density-energy SPH only) the two glasses are then settled
    together into the static equilibrium of the simulation's forces with each particle's u
    fixed (:func:`sphkit.ics.settle` with ``c2 = P / rho``): in density-energy SPH cut glasses
    are not in equilibrium along the cut, while pressure-energy SPH's smoothed pressure is
    uniform across it. u is ``P / ((gamma - 1) rho)`` with the exact density (4 or 1).
    """
    n = _check_n(n)
    scheme.setdefault("eta", ETA_2D)
    gamma = scheme.pop("gamma", 5.0 / 3.0)
    form = scheme.setdefault("formulation", FORMULATION_CONTACTS)
    if form == "pressure_energy":
        scheme = {**SQUARE_SCHEME, **scheme}
    if settle is None:
        settle = form == "density_energy"
    outer = ics.glass(n, 2, kernel=kernel, eta=scheme["eta"])
    inner = ics.glass(2 * n, 2, kernel=kernel, eta=scheme["eta"])

    def in_square(p):
        return np.all((p >= 0.25) & (p < 0.75), axis=1)

    pos = np.concatenate([outer[~in_square(outer)], inner[in_square(inner)]])
    rho = np.where(in_square(pos), 4.0, 1.0)
    if settle:
        pos = ics.settle(pos, kernel, scheme["eta"], c2=SQUARE_PRESSURE / rho, formulation=form)
    mass = np.full(len(pos), 1.0 / n**2)
    u = SQUARE_PRESSURE / ((gamma - 1.0) * rho)
    return Simulation(pos, None, mass, u, boxsize=1.0, kernel=kernel, gamma=gamma, **scheme)


#: The square test's scheme options with pressure-energy SPH (n = 64, t = 4, measured with
#: ``examples/standard/run.py square``): the particle noise of a gas at rest, left undamped by
#: the switch (alpha_min = 0), random-walks the dense particles (rms drift 1.75 inner spacings
#: with alpha_min = 0; 1.45 with 0.2); the conduction's velocity term, driven by that noise,
#: and full conductivity spread the contact (IoU 0.922 with both, 0.934 with neither).
SQUARE_SCHEME = {"alpha_min": 0.2, "alpha_u": 0.5, "conduction_velocity": False}


#: Kelvin-Helmholtz's scheme options with pressure-energy SPH: no conductivity (its pressure is
#: uniform, and pressure-energy SPH's is smooth across the contact). n = 128, lattice start,
#: M / M_linear at t = 0.6 / 0.8 and the ln M slope over 0.6-1.0 against linear theory's:
#: Wendland C4 at eta = 5.0 with alpha_u = 0: 0.987 / 0.978, 0.982; with alpha_u = 0.5: 0.950 /
#: 0.932, 0.969. Quintic at eta = 3.0: alpha_u = 0: 1.005 / 0.988, 0.918; 0.5: 0.984 / 0.963,
#: 0.918; 1: 0.967 / 0.943, 0.910. From the glass start (quintic, eta = 3.0), alpha_u = 0, 0.25,
#: 0.5, 1, 2: 0.843 / 0.669, 0.870 / 0.666, 0.935 / 0.787, 0.905 / 0.764, 0.801 / 0.639.
KH_SCHEME = {"alpha_u": 0.0}

#: Kelvin-Helmholtz's kernel and eta (79 neighbours): once the growing mode disorders the
#: lattice, the particle noise thickens the shear layer and slows the growth, less so with more
#: neighbours. n = 128, alpha_u = 0.5, M / M_linear at t = 0.6 / 0.8 and the slope ratio:
#: Wendland C4 at eta = 4.0, 4.5, 5.0, 6.0: 0.923 / 0.880, 0.929; 0.948 / 0.920, 0.958; 0.950 /
#: 0.932, 0.969; 0.945 / 0.935, 0.977; the quintic at eta = 3.0 / 3.3: 0.984 / 0.963, 0.918;
#: 0.961 / 0.924, 0.914. A converged grid solution (MUSCL-Hancock, HLLC, 512^2) gives 1.000 /
#: 0.996, 0.985.
KERNEL_KH = "wendland_c4"
ETA_KH = 5.0

#: The square test's pressure.
SQUARE_PRESSURE = 2.5


def _kh_remap(y: np.ndarray, samples: int = 200_001) -> np.ndarray:
    """Move the particles of the two-density step (rho 1 outside, 2 inside 1/4 < y < 3/4) along
    y so that their mass follows the smooth profile: ``Y = M_smooth^-1(M_step(y))``, M the
    cumulative mass per unit length in x (both total 3/2)."""
    grid = np.linspace(0.0, 1.0, samples)
    m_smooth = _kh_cumulative_mass(grid)
    # M_step(y): 1 per unit y outside, 2 inside
    m_step = y + np.clip(y - 0.25, 0.0, 0.5)
    return np.interp(m_step, m_smooth, grid)


def _kh_cumulative_mass(grid: np.ndarray) -> np.ndarray:
    """The profile's mass per unit length in x below each point of ``grid`` (which spans
    ``[0, 1]`` or ``[0, 1/2]``), by trapezoids scaled to the exact total: the mean density
    over either span is 3/2 (the smoothing is antisymmetric about y = 1/4 and 3/4)."""
    rho = exact.kh_density(grid)
    m = np.concatenate([[0.0], np.cumsum(0.5 * (rho[1:] + rho[:-1]) * np.diff(grid))])
    return m * (1.5 * (grid[-1] - grid[0]) / m[-1])


def _kh_lattice(n: int, samples: int = 100_001) -> tuple[np.ndarray, float]:
    """Rows along the flow, staggered (hexagonal where the density is uniform): each row holds
    ``round(n sqrt(rho sqrt(3) / 2))`` evenly spaced particles for the density where it
    starts, and the rows' centres follow the profile's cumulative mass, so that the mean
    density along each row is the profile's. Built for ``0 <= y < 1/2`` and mirrored about
    y = 1/2 (the profile is symmetric), so the row count is even and the stagger wraps.
    Returns the positions and the (equal) particle mass, which makes the total exactly 3/2."""
    grid = np.linspace(0.0, 0.5, samples)
    cumulative = _kh_cumulative_mass(grid)
    half = cumulative[-1]
    m0 = 1.0 / n**2
    counts, below = [], 0.0
    while True:
        # a hexagonal row: spacing dx = sqrt(2 m / (sqrt(3) rho)) in x, sqrt(3) dx / 2 in y
        rho = exact.kh_density(np.interp(below, cumulative, grid))
        count = int(round(n * np.sqrt(np.sqrt(3.0) / 2.0 * rho)))
        if below + 0.5 * count * m0 > half:
            break
        counts.append(count)
        below += count * m0
    counts = np.array(counts)
    mass = half / counts.sum()
    edges = np.concatenate([[0.0], np.cumsum(counts * mass)])
    y = np.interp(0.5 * (edges[1:] + edges[:-1]), cumulative, grid)
    y, counts = np.concatenate([y, 1.0 - y[::-1]]), np.concatenate([counts, counts[::-1]])
    rows = [
        np.stack([(np.arange(c) + 0.25 + 0.5 * (r % 2)) / c, np.full(c, yr)], axis=1)
        for r, (c, yr) in enumerate(zip(counts, y, strict=True))
    ]
    return np.concatenate(rows), float(mass)


def kelvin_helmholtz(
    n: int = 128,
    kernel: str = KERNEL_KH,
    start: str = "lattice",
    settle: bool | None = None,
    **scheme,
):
    """The Kelvin-Helmholtz instability of McNally, Lyra & Passy (2012, ApJS 201, 18): periodic
    ``[0, 1)^2``, rho 1 outside and 2 inside ``1/4 < y < 3/4``, v_x +0.5 / -0.5, both smoothed
    exponentially over L = 0.025 (:func:`sphkit.exact.kh_density`), P = 2.5, gamma = 5/3, seed
    ``v_y = 0.01 sin(4 pi x)``; equal masses, ``n`` particles per unit length in the light gas
    (mass ``1 / n^2`` up to the rounding of the rows).

    Defaults: pressure-energy SPH (:data:`FORMULATION_CONTACTS`) with :data:`KH_SCHEME` (no
    conductivity), Wendland C4 at ``eta = 5.0`` (:data:`KERNEL_KH`, :data:`ETA_KH`).

    ``start = "lattice"`` (default, :func:`_kh_lattice`): staggered rows along the flow, each
    with as many evenly spaced particles as the density where it lies asks for, placed in y
    through the profile's cumulative mass; not settled. The shearing layers then slide past
    each other in order: at n = 128 (quintic, eta = 3.0, alpha_u = 0.5) the mean velocity
    profile keeps its width to t = 0.6 within 1 %, where on the glass it widens by 26 % and
    slows the growth: M / M_linear at t = 0.6 / 0.8 is 0.984 / 0.963 against the glass's
    0.943 / 0.790 (n = 64: 0.927 / 0.905 against 0.380 / 0.216; settling the lattice as
    below: 0.994 / 0.927). With the defaults: 0.987 / 0.978 at n = 128, 0.981 / 0.988 at
    n = 64 (see :data:`KERNEL_KH` and :data:`KH_SCHEME` for the choice).

    ``start = "glass"``: a glass of ``n^2`` particles for the light bands and one of
    ``round(sqrt(2) n)^2`` for the dense band (both settled for the kernel), cut at y = 1/4
    and 3/4, then moved along y so that their mass follows the smoothed profile
    (:func:`_kh_remap`), then (``settle``, the default for this start) settled together into
    density-energy SPH's force equilibrium of the profile's pressure balance
    (:func:`sphkit.ics.settle`, ``c2 = P / rho`` at each particle's y).

    v and u come from the profile at the particles' y. The mode amplitude is
    :func:`sphkit.analysis.kh_mode_amplitude`; linear theory is
    :func:`sphkit.exact.kh_linear_amplitude`.
    """
    n = _check_n(n)
    if start not in ("lattice", "glass"):
        raise ValueError(f"start: must be 'lattice' or 'glass', got {start!r}")
    if settle is None:
        settle = start == "glass"
    scheme.setdefault("eta", ETA_KH)
    gamma = scheme.pop("gamma", exact.KH_GAMMA)
    if scheme.setdefault("formulation", FORMULATION_CONTACTS) == "pressure_energy":
        scheme = {**KH_SCHEME, **scheme}
    if start == "lattice":
        pos, mass = _kh_lattice(n)
    else:
        pos, mass = _kh_cut_glasses(n, kernel, scheme["eta"]), 1.0 / n**2
    rho = exact.kh_density(pos[:, 1])
    if settle:
        # settled in density-energy SPH's equilibrium whatever the run's formulation: with
        # pressure-energy SPH's own, M / M_linear at t = 0.6 is 0.78 instead of 0.905 (n = 128,
        # glass start)
        pos = ics.settle(pos, kernel, scheme["eta"], c2=exact.KH_PRESSURE / rho)
    y = pos[:, 1]
    vel = np.stack([exact.kh_velocity_x(y), exact.kh_velocity_y(pos[:, 0])], axis=1)
    u = exact.KH_PRESSURE / ((gamma - 1.0) * rho)
    return Simulation(pos, vel, mass, u, boxsize=1.0, kernel=kernel, gamma=gamma, **scheme)


def _kh_cut_glasses(n: int, kernel: str, eta: float) -> np.ndarray:
    """Kelvin-Helmholtz's glass start before settling: two settled glasses cut at y = 1/4 and
    3/4 and moved along y onto the smoothed profile (see :func:`kelvin_helmholtz`)."""
    light = ics.glass(n, 2, kernel=kernel, eta=eta)
    dense = ics.glass(int(round(np.sqrt(2.0) * n)), 2, kernel=kernel, eta=eta)

    def in_band(p):
        return (p[:, 1] >= 0.25) & (p[:, 1] < 0.75)

    pos = np.concatenate([light[~in_band(light)], dense[in_band(dense)]])
    pos[:, 1] = _kh_remap(pos[:, 1])
    return pos


#: The Noh problem's initial specific internal energy (P = 6.7e-7: a cold gas).
NOH_U0 = 1e-6


def noh(dim: int = 2, n: int = 64, kernel: str = "wendland_c2", **scheme):
    """The Noh (1987) implosion: rho = 1, P ~ 0 (u = :data:`NOH_U0`), v = -r_hat towards the
    origin, gamma = 5/3, in the periodic box ``[-1, 1)^dim`` (as SWIFT's example: the box edges
    do not disturb r < 2 r_s by t = 0.6), ``n`` particles per unit length (``(2 n)^dim`` in
    all). Exact solution (:func:`sphkit.exact.noh`): a shock at ``r = t / 3`` with post-shock
    density 4, 16, 64 in 1, 2, 3D.

    Defaults: a lattice in 1D, a uniform glass in 2D and 3D (the gas is cold, so no pressure
    balance is needed), Wendland C2 and the scheme's defaults.
    """
    if dim not in (1, 2, 3):
        raise ValueError(f"dim: the Noh problem is set up in 1, 2 or 3 dimensions, got {dim}")
    n = _check_n(n, 4)
    side = 2 * n
    if dim == 1:
        pos = _lattice_1d(-1.0, 1.0, 1.0 / n)[:, None]
    else:
        pos = 2.0 * ics.glass(side, dim) - 1.0
    r = np.sqrt((pos**2).sum(1))
    vel = -pos / np.where(r > 0, r, 1.0)[:, None]
    gamma = scheme.pop("gamma", 5.0 / 3.0)
    return Simulation(
        pos,
        vel,
        1.0 / n**dim,
        NOH_U0,
        boxsize=[2.0] * dim,
        origin=[-1.0] * dim,
        kernel=kernel,
        gamma=gamma,
        **scheme,
    )
