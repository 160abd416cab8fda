"""Glass initial conditions (``sphkit.ics.glass``): uniform SPH density, disorder, seeds, tiling,
bad input."""

import numpy as np
import pytest

import sphkit
from sphkit import ics

# the bars: the SPH density at the simulation's defaults (h-rho iteration, eta = 2.4,
# cubic spline) scatters by <= 1e-3 rms and <= 5e-3 at worst
RMS_TOL, MAX_TOL = 1e-3, 5e-3


def density_scatter(pos, dim, boxsize=1.0):
    n = len(pos)
    mass = np.full(n, boxsize**dim / n)
    box = [boxsize] * dim
    h = sphkit.smoothing_length(pos, mass=mass, eta=2.4, boxsize=box)
    rho = sphkit.density(pos, mass, h=h, boxsize=box)
    rel = rho / rho.mean() - 1.0
    return float(np.sqrt(np.mean(rel**2))), float(np.abs(rel).max())


@pytest.mark.parametrize("n, dim", [(32, 2), (16, 3)])
def test_glass_density_is_uniform(n, dim):
    pos = ics.glass(n, dim)
    assert pos.shape == (n**dim, dim)
    assert np.all((pos >= 0.0) & (pos < 1.0))
    rms, worst = density_scatter(pos, dim)
    print(f"\nglass {n}^{dim}: density scatter rms {rms:.2e} (<= {RMS_TOL:.0e}), max {worst:.2e}")
    assert rms <= RMS_TOL and worst <= MAX_TOL


def test_glass_has_no_lattice_directions():
    """Bond angles of nearest-neighbour pairs spread evenly over [0, 90) degrees (a square
    lattice puts them all at 0)."""
    pos = ics.glass(32, 2)
    tree = sphkit.KDTree(pos, boxsize=[1.0, 1.0])
    _, idx = tree.query(pos, k=2)
    d = pos[idx[:, 1]] - pos
    d -= np.round(d)
    angle = np.degrees(np.arctan2(d[:, 1], d[:, 0])) % 90.0
    counts, _ = np.histogram(angle, bins=9, range=(0, 90))
    spread = counts.max() / counts.mean() - 1.0
    print(f"\nnearest-neighbour bond angles, 9 bins: {counts.tolist()} (spread {spread:.2f})")
    assert spread < 0.3


def test_glass_seed_reproduces_and_copies():
    a = ics.glass(12, 2, seed=1)
    a[:] = -1.0  # the caller's copy: the cached glass is untouched
    b, c = ics.glass(12, 2, seed=1), ics.glass(12, 2, seed=1)
    assert np.array_equal(b, c) and b.min() >= 0.0
    assert not np.array_equal(b, ics.glass(12, 2, seed=2))


def test_glass_scales_with_boxsize():
    assert np.array_equal(ics.glass(12, 2, boxsize=3.0), 3.0 * ics.glass(12, 2))


def test_large_glasses_tile_a_smaller_one(monkeypatch):
    monkeypatch.setitem(ics.TILE, 2, 16)
    pos = ics.glass(32, 2)
    tile = ics.glass(16, 2)
    assert pos.shape == (1024, 2)
    # the lower-left quarter is the tile, shrunk
    corner = pos[(pos[:, 0] < 0.5) & (pos[:, 1] < 0.5)]
    assert np.array_equal(np.sort(corner, axis=0), np.sort(tile / 2.0, axis=0))
    rms, worst = density_scatter(pos, 2)
    rms_tile, _ = density_scatter(tile, 2)
    print(f"\ntiled 2x2 glass: scatter rms {rms:.2e} (tile alone {rms_tile:.2e})")
    assert rms <= RMS_TOL and worst <= MAX_TOL


@pytest.mark.parametrize(
    "kwargs, error, match",
    [
        ({"n": 4, "dim": 2}, ValueError, "n must be >= 6"),
        ({"n": 8.5, "dim": 2}, TypeError, "n must be an integer"),
        ({"n": 8, "dim": 4}, ValueError, "dim must be 1, 2 or 3"),
        ({"n": 8, "dim": 2, "boxsize": -1.0}, ValueError, "boxsize"),
        ({"n": 8, "dim": 2, "boxsize": np.nan}, ValueError, "boxsize"),
        ({"n": 8, "dim": 2, "seed": 1.5}, TypeError, "seed"),
    ],
)
def test_glass_bad_input(kwargs, error, match):
    with pytest.raises(error, match=match):
        ics.glass(**kwargs)


#: Uneven glasses towards 1 + 0.5 sin(2 pi x): the SPH density (h-rho, eta = 2.4) against the
#: target, about its mean (the relaxation makes rho / rho_t uniform; its mean is the SPH sum's
#: small offset, as for the uniform glass), held to the uniform glass's bar of 1e-3 rms and
#: 5e-3 at worst. Measured: 32^2 rms 3.2e-4, worst 1.3e-3; 16^3 5.7e-4, 4.1e-3; 1D 256 (the
#: stretched lattice) 1.6e-4, 5.1e-4. The uniform glass is 0.39 off (rms).
UNEVEN_CASES = [(32, 2, 1e-3, 5e-3), (16, 3, 1e-3, 5e-3), (256, 1, 1e-3, 5e-3)]


@pytest.mark.parametrize("n, dim, rms_tol, worst_tol", UNEVEN_CASES)
def test_glass_follows_a_target_density(n, dim, rms_tol, worst_tol):
    def target(p):
        return 1.0 + 0.5 * np.sin(2 * np.pi * p[:, 0])

    pos = ics.glass(n, dim, density=target)
    box = [1.0] * dim
    assert pos.shape == (n**dim, dim) and np.all((pos >= 0.0) & (pos < 1.0))
    mass = np.full(len(pos), 1.0 / len(pos))
    h = sphkit.smoothing_length(pos, mass=mass, eta=2.4, boxsize=box)
    rho = sphkit.density(pos, mass, h=h, boxsize=box)
    rel = rho / target(pos) - 1.0  # the target's mean over the box is 1, as is the mass
    dev = rel - rel.mean()
    rms, worst = np.sqrt(np.mean(dev**2)), np.abs(dev).max()
    print(
        f"\nglass {n}^{dim} towards 1 + 0.5 sin(2 pi x): rho / rho_t - 1 mean {rel.mean():.2e}, "
        f"about it rms {rms:.2e} (tolerance {rms_tol:.0e}), worst {worst:.2e} ({worst_tol:.0e})"
    )
    assert abs(rel.mean()) < 1e-2 and rms <= rms_tol and worst <= worst_tol


def test_glass_target_density_errors():
    with pytest.raises(ValueError, match="density: must return one value per position"):
        ics.glass(8, 2, density=lambda p: np.ones(3))
    with pytest.raises(ValueError, match="density: must return finite values > 0"):
        ics.glass(8, 2, density=lambda p: -np.ones(len(p)))
    with pytest.raises(TypeError, match="density must be a function"):
        ics.glass(8, 2, density=2.0)


def test_settled_glass_stays_at_rest():
    """A gas at rest on the uniform glass moves (a uniform density is not force-free); settled
    into the simulation's own force equilibrium it moves several times less (measured 64^2:
    rms v 2e-2 -> 3e-3 of c by t = 0.3)."""
    gamma = 5.0 / 3.0
    u = 1.0 / (gamma * (gamma - 1.0))  # c = 1

    def rms_speed(pos):
        sim = sphkit.Simulation(pos, None, 1.0 / len(pos), u, boxsize=1.0)
        sim.run(0.1, progress=False)
        return float(np.sqrt((sim.fields()["vel"] ** 2).sum(1).mean()))

    uniform = rms_speed(ics.glass(32, 2))
    settled = rms_speed(ics.glass(32, 2, kernel="cubic_spline", eta=2.4))
    print(f"\n32^2 at rest, t = 0.1: rms v {uniform:.2e} (uniform glass), {settled:.2e} (settled)")
    assert settled < 0.3 * uniform


def test_settle_keeps_the_callers_order_and_checks_its_input():
    pos = ics.glass(16, 2)
    out = ics.settle(pos, "cubic_spline", 2.4)
    assert out.shape == pos.shape
    # each particle moves a fraction of a spacing (measured rms 0.34): the order is the
    # caller's (in another order the rms would be ~0.4 of the box, 6 spacings)
    moved = (out - pos + 0.5) % 1.0 - 0.5
    assert np.sqrt(np.mean((moved**2).sum(1))) * 16 < 0.5
    # a uniform c2 scales the forces and the step by the same factor: the same equilibrium
    c2 = np.full(len(pos), 2.0)
    np.testing.assert_allclose(ics.settle(pos, "cubic_spline", 2.4, c2=c2), out, atol=1e-12)
    with pytest.raises(ValueError, match="top_hat"):
        ics.settle(pos, "top_hat")
    with pytest.raises(ValueError, match="c2"):
        ics.settle(pos, c2=c2[:-1])
    with pytest.raises(ValueError, match="eta"):
        ics.glass(16, 2, kernel="cubic_spline", eta=-1.0)
