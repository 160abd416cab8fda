"""``sphkit.render``: exact projections and slices (one particle against closed forms, lattices,
mass conservation for any h, sarracen's exact mode), thread parity, snapshots and simulations
as input, interpolation at points, bad input, and the ``sphkit plot`` / ``sphkit movie`` CLI."""

from pathlib import Path

import numpy as np
import pytest
from cli_helper import cli
from scipy.integrate import quad

import sphkit
from sphkit import render

H = 0.0912871
ONE = dict(region=(0.25, 0.75, 0.25, 0.75), resolution=101)
KERNELS = sphkit.kernel_names()


def column_at_centre(kernel: str, dim: int, h: float) -> float:
    """Central column (3D) or central value (2D) of a unit mass, by quadrature."""
    k = sphkit.Kernel(kernel, dim)
    support = 3.0 if kernel == "gaussian" else 1.0
    if dim == 2:
        return float(k.w(np.array([0.0]), h)[0])
    val, _ = quad(lambda z: k.w(np.array([abs(z)]), h)[0], 0, support * h, limit=200)
    return 2 * val


def test_one_particle_cubic_spline_numbers():
    img = render.projection([[0.5, 0.5, 0.5]], [1.0], [H], **ONE)
    dx = 0.5 / 101
    print(f"\ncentral column {img[50, 50]:.4f} (229.183), mass {img.sum() * dx * dx:.12f}")
    assert img[50, 50] == pytest.approx(6 / (np.pi * H**2), rel=1e-5)
    assert img[50, 50] == pytest.approx(229.183, abs=1e-3)
    assert img.sum() * dx * dx == pytest.approx(1.0, abs=1e-6)
    s0 = render.slice([[0.5, 0.5, 0.5]], [1.0], [H], z=0.5, **ONE)[50, 50]
    s3 = render.slice([[0.5, 0.5, 0.5]], [1.0], [H], z=0.53, **ONE)[50, 50]
    print(f"slice {s0:.3f} (3347.43), 0.03 away {s3:.3f} (1891.15)")
    assert s0 == pytest.approx(8 / (np.pi * H**3), rel=1e-12)
    assert s0 == pytest.approx(3347.43, abs=0.01)
    assert s3 == pytest.approx(1891.15, abs=0.01)


@pytest.mark.parametrize("dim", [2, 3])
@pytest.mark.parametrize("kernel", KERNELS)
def test_one_particle_every_kernel(kernel, dim):
    pos = [[0.5, 0.5, 0.5][:dim]]
    h = H / 3 if kernel == "gaussian" else H  # the Gaussian's h is its width (support 3h)
    img = render.projection(pos, [1.0], [h], kernel=kernel, **ONE)
    dx = 0.5 / 101
    exact = column_at_centre(kernel, dim, h)
    err = img[50, 50] / exact - 1
    mass = img.sum() * dx * dx
    print(
        f"\n{kernel} {dim}D: centre {img[50, 50]:.4f} vs {exact:.4f} ({err:.1e}), mass {mass:.9f}"
    )
    # the top-hat's column has a square-root edge: its table is the least exact; the top-hat
    # and the truncated Gaussian (both with an edge) are rescaled to their mass
    tol = {"top_hat": 1e-2 if dim == 2 else 1e-3, "gaussian": 3e-5}.get(kernel, 1e-5)
    assert abs(err) < tol
    assert mass == pytest.approx(1.0, abs=1e-6)


def test_uniform_periodic_lattice():
    n = 24
    g = (np.arange(n) + 0.5) / n
    pos = np.stack(np.meshgrid(g, g, g, indexing="ij"), axis=-1).reshape(-1, 3)
    m = np.full(len(pos), 1.0 / len(pos))
    h = np.full(len(pos), 3.0 / n)
    for region in [(0, 1, 0, 1), (-0.3, 0.7, 0.45, 1.45)]:
        img = render.projection(
            pos, m, h, kernel="quintic", boxsize=1.0, region=region, resolution=100
        )
        err = np.abs(img - 1.0).max()
        print(f"\nregion {region}: max |Sigma - rho depth| = {err:.1e}")
        assert err < 1e-3


def test_mass_is_conserved_for_any_h():
    rng = np.random.default_rng(4)
    n = 3000
    h = np.exp(rng.uniform(np.log(1e-3), np.log(1 / 20), n))
    pos = rng.uniform(3 * h[:, None], 1 - 3 * h[:, None], (n, 3))
    m = rng.uniform(0.5, 1.5, n)
    for kernel in KERNELS:
        img = render.projection(pos, m, h, kernel=kernel, region=(0, 1, 0, 1), resolution=256)
        err = img.sum() / 256**2 / m.sum() - 1
        print(f"\n{kernel}: image mass / particle mass - 1 = {err:.1e}")
        assert abs(err) < 1e-6


def test_periodic_wrap_keeps_the_mass():
    rng = np.random.default_rng(1)
    pos = rng.random((500, 3))
    h = rng.uniform(0.02, 0.3, 500)
    img = render.projection(pos, 1.0, h, boxsize=1.0, resolution=128)
    assert img.sum() / 128**2 == pytest.approx(500.0, rel=1e-6)


def test_results_do_not_depend_on_threads():
    rng = np.random.default_rng(2)
    pos = rng.random((5000, 3))
    h = rng.uniform(0.003, 0.1, 5000)
    a = render.projection(pos, 1.0, h, boxsize=1.0, resolution=200, workers=1)
    b = render.projection(pos, 1.0, h, boxsize=1.0, resolution=200, workers=2)
    assert np.array_equal(a, b)
    a = render.slice(pos, 1.0, h, z=0.4, boxsize=1.0, resolution=200, workers=1)
    b = render.slice(pos, 1.0, h, z=0.4, boxsize=1.0, resolution=200, workers=2)
    assert np.array_equal(a, b)


def test_agrees_with_sarracen_exact():
    pytest.importorskip("sarracen")
    import pandas as pd
    from sarracen import SarracenDataFrame
    from sarracen.interpolate import interpolate_3d_proj

    rng = np.random.default_rng(3)
    n = 400
    pos = rng.uniform(0.2, 0.8, (n, 3))
    h = rng.uniform(0.03, 0.15, n)  # supports of 2 to 10 pixels
    m = rng.uniform(0.5, 1.0, n)
    # sarracen's h is half the cubic spline's support (Phantom's convention); interpolating
    # rho = 1 without normalisation gives sum_j m_j / rho_j rho_j W = the column density
    frame = pd.DataFrame(
        {"x": pos[:, 0], "y": pos[:, 1], "z": pos[:, 2], "h": h / 2, "m": m, "rho": np.ones(n)}
    )
    df = SarracenDataFrame(frame, params={"hfact": 1.2})
    theirs = interpolate_3d_proj(
        df,
        "rho",
        x_pixels=64,
        y_pixels=64,
        xlim=(0, 1),
        ylim=(0, 1),
        exact=True,
        normalize=False,
        dens_weight=False,
    )
    ours = render.projection(pos, m, h, region=(0, 1, 0, 1), resolution=64)
    err = np.abs(ours - theirs).max() / ours.max()
    mass = theirs.sum() / ours.sum() - 1
    print(f"\nmax |sphkit - sarracen exact| / max = {err:.1e}, mass ratio - 1 = {mass:.1e}")
    assert err < 2e-3
    assert abs(mass) < 1e-5


def test_snapshot_and_simulation_inputs(tmp_path):
    sim = sphkit.problems.sedov(dim=3, n=12)
    fields = sim.fields()
    img = render.projection(sim, resolution=48)
    assert img.mean() == pytest.approx(fields["mass"].sum(), rel=1e-6)  # box area 1
    path = tmp_path / "snap.hdf5"
    sphkit.write_snapshot(path, sim)
    snap = sphkit.load(path)
    assert np.allclose(render.projection(snap, resolution=48), img, rtol=1e-12, atol=0)
    # a constant field: the normalised slice and the projected mean are that constant
    u = np.full(sim.n, 2.5)
    sl = render.slice(snap, values=u, normalise=True, resolution=32)
    assert np.allclose(sl, 2.5, rtol=1e-12)
    mean = render.projected_mean(snap, u, resolution=32)
    assert np.allclose(mean, 2.5, rtol=1e-12)


def test_radial_profile_of_a_simulation():
    sim = sphkit.problems.sedov(dim=2, n=32)
    f = sim.fields()
    centre = sim.origin + 0.5 * np.asarray(sim.boxsize)
    r, mean, counts = sphkit.analysis.radial_profile(sim, "u", centre, bins=8)
    d = f["pos"] - centre
    d -= np.asarray(sim.boxsize) * np.round(d / np.asarray(sim.boxsize))
    r_ref, mean_ref, counts_ref = sphkit.analysis.radial_profile(
        d, f["u"], np.zeros(2), bins=8, weights=f["mass"]
    )
    assert np.allclose(r, r_ref) and np.array_equal(counts, counts_ref)
    assert np.allclose(mean, mean_ref, rtol=1e-12, equal_nan=True)


def test_interpolate_at_points_matches_brute_force():
    sim = sphkit.problems.sedov(dim=3, n=10)
    f = sim.fields()
    rng = np.random.default_rng(5)
    at = rng.random((50, 3)) * np.asarray(sim.boxsize) + sim.origin
    got = sphkit.interpolate(sim, "u", at=at)
    rho = sphkit.interpolate(sim, "rho", at=at)
    k = sphkit.Kernel(sim.kernel, 3)
    box = np.asarray(sim.boxsize)
    for q in range(len(at)):
        d = at[q] - f["pos"]
        d -= box * np.round(d / box)
        w = k.w(np.sqrt((d**2).sum(axis=1)), f["h"])
        assert got[q] == pytest.approx(np.sum(f["mass"] / f["rho"] * f["u"] * w), rel=1e-12)
        assert rho[q] == pytest.approx(np.sum(f["mass"] * w), rel=1e-12)
    # at the particles without at=: the gather form, as before
    assert np.allclose(
        sphkit.interpolate(sim, "u"),
        sphkit.interpolate(
            f["pos"] - sim.origin,
            f["mass"],
            f["u"],
            h=f["h"],
            rho=f["rho"],
            kernel=sim.kernel,
            boxsize=sim.boxsize,
        ),
    )


@pytest.mark.parametrize(
    "kwargs, name",
    [
        (dict(pos=[[np.nan, 0.5, 0.5]]), "pos"),
        (dict(h=[-0.1]), "h"),
        (dict(region=(0.5, 0.5, 0, 1)), "region"),
        (dict(resolution=0), "resolution"),
        (dict(axis=3), "axis"),
        (dict(mass=[np.inf]), "mass"),
    ],
)
def test_bad_input_names_the_argument(kwargs, name):
    args = dict(pos=[[0.5, 0.5, 0.5]], mass=[1.0], h=[0.1])
    args.update(kwargs)
    pos, mass, h = args.pop("pos"), args.pop("mass"), args.pop("h")
    with pytest.raises(ValueError, match=name):
        render.projection(pos, mass, h, **args)


def test_slice_of_2d_data_is_refused():
    with pytest.raises(ValueError, match="3D"):
        render.slice([[0.5, 0.5]], [1.0], [0.1], z=0.0)


RUN = """
[initial_conditions]
problem = "sedov"
dim = 2
n = 16

[run]
t_end = 0.004
output_dir = "out"

[snapshots]
interval = 0.002
"""


def test_plot_and_movie_of_a_run(tmp_path):
    (tmp_path / "p.toml").write_text(RUN)
    r = cli("run", "p.toml", "--quiet", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    snaps = sorted((tmp_path / "out").glob("*.hdf5"))
    assert len(snaps) == 3
    r = cli("plot", snaps[-1], "--log", "--resolution", "64", "-o", "img/sedov.png", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    png = tmp_path / "img" / "sedov.png"
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    r = cli("plot", snaps[-1], "--field", "u", "--resolution", "32", "-o", "u.png", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    r = cli("movie", "out", "--resolution", "32", "-o", "movie.gif", "--quiet", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    gif = tmp_path / "movie.gif"
    assert gif.read_bytes()[:6] == b"GIF89a"
    from PIL import Image

    assert Image.open(gif).n_frames == 3
    assert not list(tmp_path.glob(".*partial*"))  # no temporary left behind


def test_plot_errors_are_one_line(tmp_path):
    r = cli("plot", "missing.hdf5", cwd=tmp_path)
    assert r.returncode == 2 and r.stderr.startswith("sphkit: error:")
    assert "no such file" in r.stderr and len(r.stderr.strip().splitlines()) == 1
    r = cli("movie", "nowhere", cwd=tmp_path)
    assert r.returncode == 2 and "no such folder" in r.stderr
    (tmp_path / "p.toml").write_text(RUN)
    assert cli("run", "p.toml", "--quiet", cwd=tmp_path).returncode == 0
    snap = sorted((tmp_path / "out").glob("*.hdf5"))[-1]
    r = cli("plot", snap, "--field", "nonsense", cwd=tmp_path)
    assert r.returncode == 2 and "unknown field" in r.stderr
    r = cli("plot", snap, "--slice", "0.5", cwd=tmp_path)
    assert r.returncode == 2 and "3D" in r.stderr
    r = cli("movie", "out", "-o", "movie.avi", cwd=tmp_path)
    assert r.returncode == 2 and ".gif or .mp4" in r.stderr
    assert not Path(tmp_path / "movie.avi").exists()
