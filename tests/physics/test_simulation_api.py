"""The ``sphkit.Simulation`` API: stepping, fields in the caller's order, diagnostics, timing,
exact mass conservation, thread independence (bit for bit) and bad input.

- Thread parity: a small 1D Sod and a small 3D Sedov run in fresh subprocesses with
  ``RAYON_NUM_THREADS`` = 1 and 2; every field, the diagnostics, the time and the step count
  must agree bit for bit.
- Bad input raises ``ValueError`` naming the argument.
"""

import json
import os
import subprocess
import sys

import numpy as np
import pytest

import sphkit
from sphkit.sim import SCHEME_DEFAULTS

#: The global step with internal-energy kicks (the default is individual steps)
GLOBAL = sphkit.problems.GLOBAL_SCHEME

FIELD_KEYS = {
    "pos", "vel", "acc", "mass", "rho", "u", "P", "h", "cs", "alpha", "omega", "div_v", "dudt",
    "neighbours",
}  # fmt: skip


def small_tube(n=64, **kw):
    """A periodic 1D tube [0, 1) of n particles with a pressure jump in the middle."""
    x = (np.arange(n) + 0.5) / n
    u = np.where(x < 0.5, 2.5, 0.25)
    return sphkit.Simulation(x[:, None], None, 1.0 / n, u, boxsize=1.0, **kw)


# --------------------------------------------------------------------------------------------
# stepping, fields, diagnostics


def test_step_run_and_counters():
    """The global step: ``step()`` moves every particle by ``dt``."""
    sim = small_tube(**GLOBAL)
    assert (sim.time, sim.steps, sim.updates, sim.n, sim.dim) == (0.0, 0, 0, 64, 1)
    dt = sim.dt
    assert 0 < dt < np.inf
    sim.step()
    assert sim.time == dt and sim.steps == 1 and sim.updates == 64
    t = sim.time
    sim.step(dt_max=1e-6)
    assert sim.time == pytest.approx(t + 1e-6, rel=1e-12, abs=0) and sim.steps == 2
    sim.run(0.05, progress=False)
    assert sim.time == 0.05  # the last step lands on t_end exactly
    assert sim.updates == sim.n * sim.steps
    steps = sim.steps
    sim.run(0.05, progress=False)  # t_end == time: nothing to do
    assert sim.steps == steps
    sim.run(0.06, progress=False, max_steps=1)
    assert sim.steps == steps + 1


def test_substeps_and_counters_of_individual_steps():
    """The default, individual steps: ``step()`` is one sub-step, which updates only the
    particles whose step ends; ``run`` lands on t_end."""
    sim = small_tube()
    assert sim.scheme["timesteps"] == "individual"
    sim.step(dt_max=0.01)  # a segment to t = 0.01 at most, its first sub-step
    assert sim.steps == 1 and 0 < sim.updates <= sim.n and 0 < sim.time <= 0.01
    sim.run(0.05, progress=False)
    assert sim.time == 0.05
    print(f"\nsmall tube to t = 0.05: {sim.updates} updates in {sim.steps} sub-steps")
    assert sim.updates < sim.n * sim.steps  # not every particle in every sub-step
    steps = sim.steps
    sim.run(0.05, progress=False)
    assert sim.steps == steps
    sim.run(0.06, progress=False, max_steps=1)
    assert sim.steps == steps + 1


def test_progress_goes_to_stderr(capsys):
    sim = small_tube()
    sim.run(0.01, progress=True)
    out, err = capsys.readouterr()
    assert out == ""
    assert "t = 0.01" in err and "steps =" in err


def test_fields_and_diagnostics_shapes():
    sim = sphkit.problems.sedov(dim=2, n=8)
    f = sim.fields()
    assert set(f) == FIELD_KEYS
    for key, value in f.items():
        assert value.shape == ((64, 2) if key in ("pos", "vel", "acc") else (64,)), key
    f["rho"][:] = -1.0  # a copy: the simulation is untouched
    assert (sim.fields()["rho"] > 0).all()
    sim.run(1e-3, progress=False)
    d = sim.diagnostics()
    assert set(d) >= {"time", "mass", "momentum", "kinetic", "internal", "total"}
    rows = sim.steps + 1
    assert d["momentum"].shape == (rows, 3)
    for key in ("time", "mass", "kinetic", "internal", "total"):
        assert d[key].shape == (rows,), key
    assert d["time"][0] == 0.0 and d["time"][-1] == sim.time
    np.testing.assert_array_equal(d["total"], d["kinetic"] + d["internal"])
    timing = sim.timing()
    assert set(timing) == {"tree", "density", "force", "integrate"}
    assert all(v >= 0 for v in timing.values()) and sum(timing.values()) > 0


def test_fields_in_caller_order_with_origin():
    """A permuted copy of the Sod tube (origin -1) gives the permuted fields (to round-off: the
    summation order may differ), in the caller's coordinates."""
    ref = sphkit.problems.sod(dim=1, n=96)
    f0 = ref.fields()
    assert f0["pos"].min() >= -1 and f0["pos"].max() < 1
    perm = np.random.default_rng(7).permutation(ref.n)
    other = sphkit.Simulation(
        f0["pos"][perm], None, f0["mass"][perm], f0["u"][perm], boxsize=2.0, origin=-1.0,
        **ref.scheme,
    )  # fmt: skip
    ref.run(0.02, progress=False)
    other.run(0.02, progress=False)
    assert other.steps == ref.steps
    a, b = ref.fields(), other.fields()
    for key in ("pos", "vel", "rho", "u", "P", "h"):
        np.testing.assert_allclose(b[key], a[key][perm], rtol=1e-12, atol=1e-13, err_msg=key)
    assert a["pos"].min() >= -1 and a["pos"].max() < 1


def test_mass_conserved_exactly():
    sim = sphkit.problems.sod(dim=1, n=200)
    m0 = sim.fields()["mass"]
    sim.run(0.1, progress=False)
    assert np.array_equal(sim.fields()["mass"], m0)
    total = sim.diagnostics()["mass"]
    assert np.all(total == total[0])
    assert total[0] == pytest.approx(m0.sum(), rel=1e-14)


def test_scheme_defaults_reach_the_core(monkeypatch):
    """The core runs ``SCHEME_DEFAULTS`` for the options not given (the constructor passes
    every option; a restart does too, so defaults of the core's own would change a restarted
    run): a changed default acts like the option given. On a uniform lattice at rest only the
    Courant limit binds."""
    x = (np.arange(50) + 0.5) / 50

    def dt(**kw):
        return sphkit.Simulation(x, None, 1.0 / 50, 1.0, boxsize=1.0, **kw).dt

    default = dt()
    monkeypatch.setitem(SCHEME_DEFAULTS, "courant", 0.15)
    assert dt() == dt(courant=0.15) == pytest.approx(0.5 * default, rel=1e-12)


def test_scheme_options_reach_the_core():
    """h = eta m / rho (1D); on a uniform lattice at rest only the Courant limit binds."""
    assert small_tube().scheme == SCHEME_DEFAULTS
    n = 50

    def uniform(**kw):
        x = (np.arange(n) + 0.5) / n
        return sphkit.Simulation(x, None, 1.0 / n, 1.0, boxsize=1.0, **kw)

    ref, courant, eta = uniform(), uniform(courant=0.1), uniform(eta=2.0)
    assert courant.scheme["courant"] == 0.1
    for sim, want in ((ref, 2.4), (eta, 2.0)):
        f = sim.fields()
        np.testing.assert_allclose(f["h"] * f["rho"] / f["mass"], want, rtol=1e-5)
    assert courant.dt == pytest.approx(ref.dt / 3, rel=1e-9)


def test_explicit_h_first_guess_gives_the_same_state():
    a = small_tube()
    b = small_tube(h=np.full(64, 0.2))
    np.testing.assert_allclose(b.fields()["h"], a.fields()["h"], rtol=1e-5)
    np.testing.assert_allclose(b.fields()["rho"], a.fields()["rho"], rtol=1e-5)


# --------------------------------------------------------------------------------------------
# thread parity: the same bits with 1 and 2 rayon threads

_CHILD = r"""
import json, sys
import numpy as np
import sphkit
case, out = sys.argv[1], sys.argv[2]
if case == "sod":
    sim = sphkit.problems.sod(dim=1, n=400)
    sim.run(0.05, progress=False)
elif case == "sedov":
    sim = sphkit.problems.sedov(dim=3, n=16)
    sim.run(0.1, progress=False, max_steps=15)
elif case == "pressure_energy":  # its smoothed pressures, with individual time steps
    sim = sphkit.problems.sedov(dim=2, n=24, timesteps="individual", formulation=case)
    sim.run(0.01, progress=False)
elif case == "total_energy":  # the Sedov benchmark's individual steps
    sim = sphkit.problems.sedov(dim=3, n=12, **sphkit.problems.INDIVIDUAL_SCHEME)
    sim.run(0.01, progress=False)
else:  # individual time steps, into the blast's first segment and out at its end
    sim = sphkit.problems.sedov(dim=3, n=12, timesteps="individual")
    sim.run(0.01, progress=False)
arrays = {"field_" + k: v for k, v in sim.fields().items()}
arrays.update({"diag_" + k: v for k, v in sim.diagnostics().items()})
np.savez(out, **arrays)
print(json.dumps({"time": sim.time.hex(), "steps": sim.steps, "threads": sphkit.build_info}))
"""


def _run_child(case: str, threads: int, path) -> tuple[dict, dict]:
    env = {**os.environ, "RAYON_NUM_THREADS": str(threads)}
    proc = subprocess.run(
        [sys.executable, "-c", _CHILD, case, str(path)],
        env=env, capture_output=True, text=True, timeout=300, check=False,
    )  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    meta = json.loads(proc.stdout.strip().splitlines()[-1])
    assert f"rayon threads: {threads}" in meta["threads"]
    with np.load(path) as data:
        return meta, {k: data[k] for k in data.files}


@pytest.mark.parametrize("case", ["sod", "sedov", "individual", "pressure_energy", "total_energy"])
def test_results_identical_for_1_and_2_threads(case, tmp_path):
    meta1, arrays1 = _run_child(case, 1, tmp_path / "one.npz")
    meta2, arrays2 = _run_child(case, 2, tmp_path / "two.npz")
    assert (meta1["time"], meta1["steps"]) == (meta2["time"], meta2["steps"])
    assert set(arrays1) == set(arrays2)
    differ = [
        k
        for k in sorted(arrays1)
        if arrays1[k].shape != arrays2[k].shape or arrays1[k].tobytes() != arrays2[k].tobytes()
    ]
    assert not differ, f"{case}: fields differ between 1 and 2 threads: {differ}"
    print(
        f"\n{case}: {len(arrays1)} arrays bit-identical for 1 and 2 threads, {meta1['steps']} steps"
    )


# --------------------------------------------------------------------------------------------
# bad input

_X = (np.arange(10) + 0.5) / 10  # ten particles in the unit tube [0, 1)


def _sim(pos=None, **kw):
    args = {"mass": 0.1, "u": 1.0, "boxsize": 1.0, **kw}
    return sphkit.Simulation(_X[:, None] if pos is None else pos, **args)


def _with(index, value, base=None):
    pos = (_X[:, None] if base is None else base).copy()
    pos[index] = value
    return pos


BAD_INPUT = {
    "top_hat": (lambda: _sim(kernel="top_hat"), r"kernel: top_hat .*gradient"),
    "unknown kernel": (lambda: _sim(kernel="spline"), r"unknown kernel 'spline'"),
    "unknown option": (lambda: _sim(viscosity=1.0), r"unknown scheme option.*'viscosity'"),
    "unknown formulation": (lambda: _sim(formulation="entropy"), r"^formulation: .*'entropy'"),
    "bad option value": (lambda: _sim(gamma="hot"), r"^gamma:"),
    "gamma <= 1": (lambda: _sim(gamma=1.0), r"^gamma:"),
    "negative u": (lambda: _sim(u=-1.0), r"^u: .*u\[0\] = -1"),
    "NaN u": (lambda: _sim(u=np.full(10, np.nan)), r"^u:"),
    "u shape": (lambda: _sim(u=np.ones(3)), r"^u: .*shape"),
    "NaN position": (lambda: _sim(_with((3, 0), np.nan)), r"^pos: must be finite.*pos\[3, 0\]"),
    "inf position": (lambda: _sim(_with((3, 0), np.inf)), r"^pos: must be finite"),
    "pos 4D": (lambda: sphkit.Simulation(np.ones((5, 4))), r"^pos:"),
    "vel rows": (lambda: _sim(vel=np.zeros((9, 1))), r"^vel: .*shape"),
    "vel dim": (lambda: _sim(vel=np.zeros((10, 2))), r"^vel:"),
    "NaN velocity": (lambda: _sim(vel=np.full((10, 1), np.nan)), r"^vel: must be finite"),
    "outside box above": (lambda: _sim(_with((4, 0), 1.5)), r"^pos: point 4 .*outside"),
    "outside box below": (lambda: _sim(_with((4, 0), -0.01)), r"^pos: point 4 .*outside"),
    "on upper box face": (lambda: _sim(_with((9, 0), 1.0)), r"^pos: point 9 .*outside"),
    "zero mass": (lambda: _sim(mass=0.0), r"^mass: must be finite and > 0"),
    "negative mass": (lambda: _sim(mass=_with(2, -1.0, np.full(10, 0.1))), r"^mass: .*mass\[2\]"),
    "NaN mass": (lambda: _sim(mass=np.nan), r"^mass:"),
    "mass shape": (lambda: _sim(mass=np.ones(4)), r"^mass: .*shape"),
    "negative h": (lambda: _sim(h=-1.0), r"^h:"),
    "bad boxsize": (lambda: _sim(boxsize=-1.0), r"^boxsize:"),
    "one particle": (lambda: sphkit.Simulation(np.zeros((1, 3))), r"^pos:"),
}


@pytest.mark.parametrize("case", list(BAD_INPUT))
def test_bad_input_raises_value_error(case):
    make, message = BAD_INPUT[case]
    with pytest.raises(ValueError, match=message):
        make()


def test_t_end_before_current_time():
    sim = small_tube()
    sim.run(0.01, progress=False)
    for t_end in (0.005, -1.0, np.nan, np.inf):
        with pytest.raises(ValueError, match=r"^t_end:"):
            sim.run(t_end, progress=False)
    assert sim.time == 0.01


def test_problem_arguments():
    with pytest.raises(ValueError, match=r"^dim:"):
        sphkit.problems.sod(dim=4)
    with pytest.raises(ValueError, match=r"^n:"):
        sphkit.problems.sod(n=101)
    with pytest.raises(ValueError, match=r"^dim:"):
        sphkit.problems.sedov(dim=1)
    with pytest.raises(ValueError, match=r"unknown scheme option"):
        sphkit.problems.sedov(dim=2, n=8, bogus=1)


# --------------------------------------------------------------------------------------------
# known defects (library bugs; reported, not fixed here)


def test_bool_option_from_string_is_refused_or_honoured():
    """``Simulation(..., switch="false")`` (once a flag, now a name) raises ValueError naming
    ``switch`` instead of running with a switch it did not ask for."""
    with pytest.raises(ValueError, match=r"^switch:"):
        _sim(switch="false")


def test_outside_box_message_uses_caller_coordinates():
    """With ``origin=0.5``, a particle at x = 0.05 is reported as ``coordinate 0 = -0.45 is not
    in [0, 1)`` instead of 0.05 not in [0.5, 1.5)."""
    with pytest.raises(ValueError, match=r"0\.05.*\[0\.5, 1\.5\)"):
        _sim(origin=0.5)


def test_nan_origin_is_named():
    with pytest.raises(ValueError, match=r"^origin:"):
        _sim(origin=np.nan)


def test_origin_shape_is_named():
    with pytest.raises(ValueError, match=r"^origin:"):
        _sim(origin=[0.0, 0.0])


def test_negative_corrector_iterations_is_value_error():
    with pytest.raises(ValueError, match=r"^corrector_iterations:"):
        _sim(corrector_iterations=-1)


def test_non_positive_dt_max_is_value_error():
    with pytest.raises(ValueError, match=r"dt_max"):
        small_tube().step(-1.0)


def test_particle_timesteps_and_bins():
    """The global step is the smallest particle step; the bin histogram counts every particle,
    and the block-step share of updates lies in (0, n]."""
    from sphkit.sim.statistics import block_share

    sim = sphkit.problems.sedov(dim=2, n=16)
    sim.run(2e-3, progress=False)
    dts = sim.particle_timesteps()
    assert dts.shape == (sim.n,) and dts.min() == sim.dt
    hist = sim._core.bin_histogram()
    assert hist.sum() == sim.n and hist[-1] >= 1
    share = block_share(hist)
    assert 0 < share <= sim.n
    # the hot centre takes the shortest steps: far fewer updates than particles
    assert share < 0.5 * sim.n, share


# --------------------------------------------------------------------------------------------
# individual (block) time steps: opt-in, measured against the global step


def test_individual_timesteps_sedov_16():
    """3D Sedov 16^3 to t = 0.05: block steps need fewer particle updates than the global step,
    conserve momentum to round-off, put the density peak where the global step does, and keep
    the energy error below 2e-4 (measured 6.6e-5, 3.6x fewer updates; without the shared hot
    bin, 1.1e-3 at t = 0.1; the global step: 9.5e-5)."""
    t_end = 0.05
    runs = {}
    for mode in ("global", "individual"):
        sim = sphkit.problems.sedov(dim=3, n=16, timesteps=mode)
        sim.run(t_end, progress=False)
        runs[mode] = sim
    g, b = runs["global"], runs["individual"]
    assert b.time == t_end and b.scheme["timesteps"] == "individual"
    d = b.diagnostics()
    energy = abs(d["total"][-1] / d["total"][0] - 1)
    f = b.fields()
    momentum = np.abs(d["momentum"][-1]).max() / np.sum(f["mass"] * np.sqrt((f["vel"] ** 2).sum(1)))
    from sphkit.plot import sedov_peak_radius

    peaks = sedov_peak_radius(g.fields()), sedov_peak_radius(f)
    print(
        f"\nSedov 16^3 to t = {t_end}: updates global {g.updates}, individual {b.updates} "
        f"({g.updates / b.updates:.1f}x fewer); energy error {energy:.1e}; "
        f"momentum {momentum:.1e}; peak {peaks[1]:.4f} (global {peaks[0]:.4f})"
    )
    assert b.updates < 0.6 * g.updates
    assert energy < 2e-4
    assert momentum < 1e-12
    assert abs(peaks[1] - peaks[0]) <= 0.011  # within one radial bin


def test_individual_timesteps_sedov_32_energy():
    """3D Sedov 32^3 to t = 0.1 with block steps (``sphkit.problems.INDIVIDUAL_SCHEME``: total-
    energy kicks whose pairwise exchange is booked once for both neighbours, no energy
    criterion, no hot bin), one segment: the total energy is conserved to round-off at every
    sub-step (below 1e-10; measured 1.6e-13 at t = 0.1; the internal-energy kicks with the
    energy criterion: 5.4e-5 in 4.9 M updates; the global step -9.6e-5 with 14.4 M) in under
    0.8 M updates (measured 715,568; 1.27 M with the hot bin), momentum to round-off, the
    density peak within 1 % of the shock."""
    sim = sphkit.problems.sedov(dim=3, n=32, **sphkit.problems.INDIVIDUAL_SCHEME)
    e0 = sim.diagnostics()["total"][0]
    sim.run(0.1, progress=False)
    d = sim.diagnostics()
    energy = abs(d["total"][-1] / e0 - 1)
    largest = np.max(np.abs(d["total"] / e0 - 1))
    f = sim.fields()
    momentum = np.abs(d["momentum"][-1]).max() / np.sum(f["mass"] * np.sqrt((f["vel"] ** 2).sum(1)))
    from sphkit.plot import sedov_peak_radius

    peak = sedov_peak_radius(f)
    shock = sphkit.exact.sedov_shock_radius(0.1)
    print(
        f"\nSedov 32^3 to t = 0.1, individual: {sim.updates} updates, energy error "
        f"{energy:.2e} ({largest:.2e} largest over the sub-steps), momentum {momentum:.1e}, "
        f"peak {peak:.4f} vs shock {shock:.4f} ({peak / shock - 1:+.2%})"
    )
    assert energy < 1e-10
    assert largest < 1e-10
    assert sim.updates < 0.8e6
    assert momentum < 1e-12
    assert abs(peak / shock - 1) < 0.01


def test_total_energy_kicks_sedov_16_global():
    """3D Sedov 16^3 to t = 0.05 with global steps and the energy criterion off: kicking the
    total energy (``total_energy=True``) conserves it to round-off (measured 32^3 to t = 0.1:
    1.3e-13, against -2.2e-3 for the internal-energy kicks of the same steps), with the same
    density peak."""
    runs = {}
    for total in (False, True):
        sim = sphkit.problems.sedov(dim=3, n=16, energy_factor=0.0, total_energy=total)
        sim.run(0.05, progress=False)
        tot = sim.diagnostics()["total"]
        runs[total] = (sim, float(np.max(np.abs(tot / tot[0] - 1))))
    from sphkit.plot import sedov_peak_radius

    (internal, e_internal), (total, e_total) = runs[False], runs[True]
    peaks = sedov_peak_radius(internal.fields()), sedov_peak_radius(total.fields())
    print(
        f"\nSedov 16^3 to t = 0.05, global, energy criterion off, {total.steps} steps: energy "
        f"error {e_total:.1e} (internal-energy kicks {e_internal:.1e}); peak {peaks[1]:.4f} "
        f"(internal {peaks[0]:.4f})"
    )
    assert e_total < 1e-11
    assert e_internal > 1e-5  # the same steps without it: the test can tell them apart
    assert abs(peaks[1] - peaks[0]) <= 0.011  # within one radial bin


def test_total_energy_kicks_sod_1d():
    """1D Sod n = 400 to t = 0.2, global steps: total-energy kicks keep L1(rho) within 2 % of the
    internal-energy kicks' (measured n = 800: 0.002964 against 0.002971) and conserve the
    energy to round-off (6.8e-15 against -4.5e-8)."""
    l1, energy = {}, {}
    for total in (False, True):
        sim = sphkit.problems.sod(dim=1, n=400, **{**GLOBAL, "total_energy": total})
        sim.run(0.2, progress=False)
        f, tot = sim.fields(), sim.diagnostics()["total"]
        x = f["pos"][:, 0]
        sel = np.abs(x) < 0.4
        l1[total] = float(np.mean(np.abs(f["rho"][sel] - sphkit.exact.sod(x[sel], 0.2).rho)))
        energy[total] = abs(tot[-1] / tot[0] - 1)
    print(f"\n1D Sod n = 400: L1(rho) {l1[True]:.5f} (internal {l1[False]:.5f}), energy {energy}")
    assert abs(l1[True] / l1[False] - 1) < 0.02
    assert energy[True] < 1e-12
