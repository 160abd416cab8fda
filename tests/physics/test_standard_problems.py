"""The standard tests where SPH is weak, at CI-sized resolutions (the full runs are in
``examples/``): each problem against its exact solution with a stated tolerance, the error
printed (``pytest -s``).

- Gresho vortex, n = 32, t = 1 (problem defaults: Wendland C4, eta = 6.0, settled glass):
  L1(v_phi) over 0.02 < r < 0.6 <= ``GRESHO_L1_TOL`` = 0.08 (measured 0.063) and the kinetic
  energy >= ``GRESHO_KE_MIN`` = 0.92 of the exact 2 pi / 75 (measured 0.938).
- Noh implosion 2D, n = 32, t = 0.6 (Wendland C2): the post-shock density over 0.3-0.8 r_s
  >= ``NOH_PLATEAU_MIN`` = 0.87 of 16 (measured 0.906), the core r < 0.15 r_s >= 0.5 of 16
  (0.577), total energy to ``NOH_ENERGY_TOL`` = 2e-4 (4.9e-5), and the radius where the binned
  density falls through half-way between the exact post- and pre-shock values within 10 % of
  t / 3 (bins of r_s / 20).
- Square test, n = 32, t = 1 (problem defaults: pressure-energy SPH, quintic, eta = 3.0, cut
  glasses): the region with rho > 2.5 overlaps the initial square with IoU >=
  ``SQUARE_IOU_MIN`` = 0.90 (measured 0.927; at t = 0 0.944 by the same measure), the dense
  particles drift <= ``SQUARE_DRIFT_MAX`` = 1.0 inner spacings rms (0.74). With
  density-energy SPH the settled start is in force equilibrium (rms |a| 100 times below the
  unsettled one's).
- Kelvin-Helmholtz, n = 32: the set-up of both starts (mass of the profile, the seed's mode
  amplitude M(0) = 0.01, the density profile with the quintic at eta = 3.0: L1 0.008 from the
  lattice, 0.031 from the glass) and a short run that stays finite and conserves energy (and
  momentum: to 1e-4 with the default individual steps, to round-off with global ones);
  n = ``KH_N`` = 64 (the problem's defaults: lattice start, Wendland C4 at eta = 5.0, no
  conductivity) to t = 0.8: M / M_linear within ``KH_GROWTH_TOL`` = 0.05 of 1 at t = 0.6 and
  0.8 (measured 0.985 / 0.991).
"""

import functools

import numpy as np
import pytest

import sphkit

GRESHO_L1_TOL, GRESHO_KE_MIN = 0.08, 0.92
NOH_PLATEAU_MIN, NOH_CORE_MIN, NOH_ENERGY_TOL, NOH_RADIUS_RTOL = 0.87, 0.5, 2e-4, 0.10
SQUARE_IOU_MIN, SQUARE_DRIFT_MAX = 0.90, 1.0
KH_N, KH_GROWTH_TOL = 64, 0.05


def kinetic(f) -> float:
    return float(0.5 * np.sum(f["mass"] * (f["vel"] ** 2).sum(1)))


def test_gresho_vortex_stays_steady():
    sim = sphkit.problems.gresho(32)
    sim.run(1.0, progress=False)
    f = sim.fields()
    l1 = sphkit.exact.gresho_l1(f["pos"], f["vel"])
    ke = kinetic(f) / sphkit.exact.GRESHO_KINETIC_ENERGY
    print(
        f"\nGresho n = 32, t = 1: L1(v_phi) = {l1:.4f} (tol {GRESHO_L1_TOL}), KE / exact {ke:.4f}"
    )
    assert l1 <= GRESHO_L1_TOL
    assert ke >= GRESHO_KE_MIN


def noh_measures(sim, dim: int) -> dict:
    f, t = sim.fields(), sim.time
    r = np.sqrt((f["pos"] ** 2).sum(1))
    rs, rho2 = sphkit.exact.noh_shock_radius(t), 4.0**dim
    edges = np.linspace(0.0, 2.0 * rs, 41)
    centres = 0.5 * (edges[1:] + edges[:-1])
    idx = np.digitize(r, edges) - 1
    ok = (idx >= 0) & (idx < 40)
    prof = np.bincount(idx[ok], f["rho"][ok], 40) / np.maximum(np.bincount(idx[ok], None, 40), 1)
    half = 0.5 * (rho2 + sphkit.exact.noh(centres, t, dim).density)
    total = sim.diagnostics()["total"]
    return {
        "plateau": float(f["rho"][(r > 0.3 * rs) & (r < 0.8 * rs)].mean() / rho2),
        "core": float(f["rho"][r < 0.15 * rs].mean() / rho2),
        "radius": float(centres[np.nonzero(prof > half)[0].max()] / rs - 1.0),
        "energy": float(np.max(np.abs(total - total[0])) / total[0]),
    }


def test_noh_2d():
    sim = sphkit.problems.noh(2, 32)
    sim.run(0.6, progress=False)
    m = noh_measures(sim, 2)
    print(
        f"\nNoh 2D n = 32, t = 0.6: plateau {m['plateau']:.3f} x 16, core {m['core']:.3f} x 16, "
        f"shock radius {m['radius']:+.3f}, energy {m['energy']:.1e}"
    )
    assert m["plateau"] >= NOH_PLATEAU_MIN
    assert m["core"] >= NOH_CORE_MIN
    assert m["energy"] <= NOH_ENERGY_TOL
    assert abs(m["radius"]) <= NOH_RADIUS_RTOL


@functools.cache
def square_run():
    sim = sphkit.problems.square(32)
    f0 = sim.fields()
    dense = f0["rho"] > 2.5
    sim.run(1.0, progress=False)
    return sim, f0, dense


def test_square_keeps_its_shape():
    sim, f0, dense = square_run()
    f = sim.fields()
    iou0 = sphkit.analysis.square_overlap(f0["pos"], f0["rho"])
    iou = sphkit.analysis.square_overlap(f["pos"], f["rho"])
    drift = sphkit.analysis.drift_rms(f["pos"][dense], f0["pos"][dense]) * 64
    print(f"\nSquare n = 32, t = 1: IoU {iou:.3f} (t = 0: {iou0:.3f}), drift {drift:.2f} spacings")
    assert iou >= SQUARE_IOU_MIN
    assert drift <= SQUARE_DRIFT_MAX


def test_square_set_up():
    sim, f0, dense = square_run()
    # (2n)^2 / 4 dense particles (u = P / (4 (gamma - 1))) and 3 n^2 / 4 light ones
    assert np.sum(f0["u"] < 2.0) == pytest.approx(64**2 / 4, rel=0.02)
    assert f0["mass"].sum() == pytest.approx(1.75, rel=0.02)  # 4 * 1/4 + 1 * 3/4

    # density-energy SPH's settled start is in force equilibrium (rms |a| 0.0087 against 14
    # unsettled), though not in pressure balance: the SPH density of the particles along the
    # contact is between 1 and 4, so their pressure is off by up to 37 % (its contact error)
    def rms_acc(**kw):
        acc = sphkit.problems.square(32, formulation="density_energy", **kw).fields()["acc"]
        return np.sqrt(np.mean((acc**2).sum(1)))

    assert rms_acc() < 1e-2 * rms_acc(settle=False)


@pytest.mark.parametrize("start", ["lattice", "glass"])
def test_kelvin_helmholtz_set_up(start):
    # the narrower quintic (eta = 3.0), so that the SPH density resolves the profile at n = 32
    # (with the default Wendland C4 at eta = 5.0, h = 0.16 smooths it over 6 L: L1 0.020)
    sim = sphkit.problems.kelvin_helmholtz(32, start=start, kernel="quintic", eta=3.0)
    f = sim.fields()
    m0 = sphkit.analysis.kh_mode_amplitude(f["pos"], f["vel"], f["mass"], f["rho"])
    assert m0 == pytest.approx(0.01, rel=0.02)
    assert f["mass"].sum() == pytest.approx(1.5, rel=0.01)
    y = f["pos"][:, 1]
    err = np.mean(np.abs(f["rho"] - sphkit.exact.kh_density(y)))
    print(f"\nKH n = 32, {start}: M(0) = {m0:.5f}, L1(rho - profile) = {err:.4f}")
    assert err < (0.015 if start == "lattice" else 0.05)


def test_kelvin_helmholtz_rejects_an_unknown_start():
    with pytest.raises(ValueError, match="start"):
        sphkit.problems.kelvin_helmholtz(32, start="rows")


def test_kelvin_helmholtz_short_run_conserves():
    sim = sphkit.problems.kelvin_helmholtz(32)
    sim.run(0.2, progress=False)
    drift, energy = kh_conservation(sim)
    # the default, individual steps: a pair in two bins exchanges momentum over two different
    # steps, so momentum drifts a little; the total energy is conserved
    print(f"\nindividual steps to t = 0.2: momentum {drift:.2e}, energy {energy:.2e}")
    assert drift < 1e-4
    assert energy < 1e-10
    # the global step conserves momentum to round-off
    sim = sphkit.problems.kelvin_helmholtz(32, **sphkit.problems.GLOBAL_SCHEME)
    sim.run(0.05, progress=False)
    drift, _ = kh_conservation(sim)
    print(f"global steps to t = 0.05: momentum {drift:.2e}")
    assert drift < 1e-12


def test_kelvin_helmholtz_grows_at_the_linear_rate():
    sim = sphkit.problems.kelvin_helmholtz(KH_N)
    for t in (0.6, 0.8):
        sim.run(t, progress=False)
        f = sim.fields()
        m = sphkit.analysis.kh_mode_amplitude(f["pos"], f["vel"], f["mass"], f["rho"])
        ratio = m / float(sphkit.exact.kh_linear_amplitude(t))
        print(f"\nKH n = {KH_N}, t = {t}: M = {m:.5f}, M / M_linear = {ratio:.3f}")
        assert abs(ratio - 1.0) < KH_GROWTH_TOL


def kh_conservation(sim) -> tuple[float, float]:
    """Largest change of momentum over the steps relative to sum m |v|, and of the total
    energy relative to its start."""
    f, d = sim.fields(), sim.diagnostics()
    assert np.all(np.isfinite(f["vel"]))
    scale = np.sum(f["mass"] * np.linalg.norm(f["vel"], axis=1))
    drift = np.max(np.abs(d["momentum"] - d["momentum"][0])) / scale
    e = d["kinetic"] + d["internal"]
    return float(drift), float(np.max(np.abs(e - e[0])) / e[0])
