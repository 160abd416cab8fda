"""Sedov-Taylor blast waves (``sphkit.problems.sedov``, E = 1, rho0 = 1, gamma = 5/3) against
the similarity solution.

- 3D, 32^3 particles, t = 0.1: the radius of the peak of the binned density (50 bins of width
  0.01 in r < 0.5, refined by a parabola through the peak bin and its neighbours) lies within
  ``RADIUS_RTOL`` = 5% of ``sphkit.exact.sedov_shock_radius(0.1)`` = 0.4585 (bin centre
  measured: 0.455, -0.8%). This is the slowest test of the folder (about a minute and a half
  on 2 cores).
- 3D, 16^3 particles, t = 0.1: total energy (kinetic + internal) conserved to
  ``ENERGY_RTOL`` = 1e-10 relative at every step (the default scheme's total-energy kicks:
  measured 4.7e-14; the global step with internal-energy kicks: ~1e-4); linear momentum to
  round-off on the symmetric lattice, ``max_steps |sum m v| < MOMENTUM_RTOL sum m |v|``
  (measured ~4e-16); mass exactly.
- Momentum from a glass, where no symmetry helps: the default's individual steps integrate a
  pair in two bins with two different steps, so ``|sum m v|`` stays below
  ``MOMENTUM_GLASS_RTOL`` = 3e-3 of ``sum m |v|`` only (2D 32^2: measured 1.0e-3; the global
  step: 8.6e-16).
- 2D, 32^2 particles, t = 0.05: peak radius (refined) within 5% of the cylindrical shock radius
  (measured 0.2535, -1.8 %; bin centre 0.255. The peak is flat over two bins: without the
  velocity term of the conduction speed the bin centre was 0.245, -5.0 %, the refined 0.2499).
  The same from a uniform glass (``start="glass"``): 0.2500, -3.1 % (at 64^2: -0.95 % against
  the lattice's -1.94 %; 3D 32^3: -1.23 % against -1.38 %, measured outside the tests).

Run with ``pytest -s tests/physics/test_sedov.py`` to see the printed numbers.
"""

import functools

import numpy as np
import pytest

import sphkit

RADIUS_RTOL = 0.05
ENERGY_RTOL = 1e-10
MOMENTUM_RTOL = 1e-12
MOMENTUM_GLASS_RTOL = 3e-3
BINS = 50
R_MAX = 0.5  # the box is [-0.5, 0.5)^dim


def peak_radius(fields: dict, refine: bool = False) -> float:
    """Centre of the radial bin with the largest mean density; with ``refine``, the vertex of
    the parabola through that bin and its two neighbours (the peak of a coarse run is flat over
    two bins: at 32^2 the Cullen & Dehnen switch gives 2.08 and 2.07 at r = 0.245 and 0.255)."""
    r = np.sqrt((fields["pos"] ** 2).sum(1))
    edges = np.linspace(0.0, R_MAX, BINS + 1)
    idx = np.digitize(r, edges) - 1
    ok = (idx >= 0) & (idx < BINS)
    counts = np.bincount(idx[ok], minlength=BINS)
    sums = np.bincount(idx[ok], weights=fields["rho"][ok], minlength=BINS)
    mean = np.where(counts > 0, sums / np.maximum(counts, 1), -np.inf)
    centres = 0.5 * (edges[1:] + edges[:-1])
    k = int(np.argmax(mean))
    if not refine or k == 0 or k == BINS - 1:
        return float(centres[k])
    lo, mid, hi = mean[k - 1], mean[k], mean[k + 1]
    offset = 0.5 * (lo - hi) / (lo - 2.0 * mid + hi)
    return float(centres[k] + offset * (edges[1] - edges[0]))


@functools.cache
def sedov_run(dim: int, n: int, t_end: float, start: str = "lattice"):
    sim = sphkit.problems.sedov(dim=dim, n=n, start=start)
    mass0 = sim.fields()["mass"]
    sim.run(t_end, progress=False)
    assert sim.time == t_end
    return sim, mass0


def energy_error(sim) -> float:
    """Largest relative deviation of the total energy from its initial value."""
    total = sim.diagnostics()["total"]
    return float(np.max(np.abs(total - total[0])) / abs(total[0]))


def momentum_error(sim) -> float:
    """Largest |total momentum| over the steps, relative to the final sum of m |v|."""
    d, f = sim.diagnostics(), sim.fields()
    scale = float(np.sum(f["mass"] * np.sqrt((f["vel"] ** 2).sum(1))))
    assert scale > 0
    return float(np.max(np.sqrt((d["momentum"] ** 2).sum(1))) / scale)


@pytest.mark.parametrize(
    ("dim", "n", "t_end", "start"),
    [
        pytest.param(3, 32, 0.1, "lattice", id="3d-32^3-t0.1"),
        pytest.param(2, 32, 0.05, "lattice", id="2d-32^2-t0.05"),
        pytest.param(2, 32, 0.05, "glass", id="2d-32^2-t0.05-glass"),
    ],
)
def test_peak_density_at_shock_radius(dim, n, t_end, start):
    sim, _ = sedov_run(dim, n, t_end, start)
    centre = peak_radius(sim.fields())
    peak = peak_radius(sim.fields(), refine=True)
    exact = sphkit.exact.sedov_shock_radius(t_end, E=1.0, rho0=1.0, gamma=5.0 / 3.0, dim=dim)
    rel = peak / exact - 1.0
    print(
        f"\nSedov {dim}D {n}^{dim} ({start}), t = {t_end}: "
        f"peak of binned density at r = {peak:.4f} (bin centre {centre:.4f}), "
        f"shock radius {exact:.4f} ({rel:+.2%}; tolerance {RADIUS_RTOL:.0%}); steps {sim.steps}, "
        f"energy error {energy_error(sim):.2e}, momentum error {momentum_error(sim):.1e}"
    )
    assert abs(rel) <= RADIUS_RTOL
    assert energy_error(sim) <= ENERGY_RTOL
    bound = MOMENTUM_GLASS_RTOL if start == "glass" else MOMENTUM_RTOL
    assert momentum_error(sim) <= bound


def test_conservation_16cubed():
    sim, mass0 = sedov_run(3, 16, 0.1)
    d_e, d_p = energy_error(sim), momentum_error(sim)
    total_mass = sim.diagnostics()["mass"]
    print(
        f"\nSedov 3D 16^3, t = 0.1, {sim.steps} steps: energy error {d_e:.2e} (tolerance "
        f"{ENERGY_RTOL:.0e}), momentum |sum m v| / sum m |v| = {d_p:.1e} (tolerance "
        f"{MOMENTUM_RTOL:.0e})"
    )
    assert d_e <= ENERGY_RTOL
    assert d_p <= MOMENTUM_RTOL
    assert np.array_equal(sim.fields()["mass"], mass0)
    assert np.all(total_mass == total_mass[0])


def test_blast_is_mirror_symmetric_16cubed():
    """The lattice and the deposit are symmetric under x_a -> -x_a: so is the blast (to
    round-off). Particles are in the caller's (lattice) order, index (i n + j) n + k."""
    n = 16
    sim, _ = sedov_run(3, n, 0.1)
    f = sim.fields()
    ijk = np.indices((n, n, n)).reshape(3, -1)
    worst = 0.0
    for axis in range(3):
        mirror = ijk.copy()
        mirror[axis] = n - 1 - mirror[axis]
        partner = np.ravel_multi_index(tuple(mirror), (n, n, n))
        flipped = f["pos"][partner].copy()
        flipped[:, axis] *= -1
        np.testing.assert_allclose(flipped, f["pos"], rtol=0, atol=1e-9)
        np.testing.assert_allclose(f["rho"][partner], f["rho"], rtol=1e-9)
        worst = max(worst, float(np.max(np.abs(f["rho"][partner] / f["rho"] - 1))))
    print(f"\nSedov 3D 16^3: largest relative density difference of mirror images {worst:.1e}")
