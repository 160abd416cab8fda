"""Snapshots in SWIFT's layout: written atomically, read back exactly by ``sphkit.load``, opened
by swiftsimio, yt and pynbody (test-only dependencies) with the same fields; SWIFT's own
snapshots and SWIFT / GADGET IC files read with their conventions."""

import warnings

import h5py
import numpy as np
import pytest

import sphkit
from sphkit.io import SnapshotError, load, write_ics, write_snapshot
from sphkit.io.swift import DATASETS
from sphkit.kernels import SWIFT_KERNEL_GAMMA

FIELD_KEYS = set(sphkit.problems.sedov(dim=2, n=8).fields()) | {"ids", "dt"}


@pytest.fixture(scope="module")
def sedov3d():
    sim = sphkit.problems.sedov(dim=3, n=8)
    sim.run(2e-3, progress=False)
    return sim


@pytest.fixture(scope="module")
def snap3d(sedov3d, tmp_path_factory):
    path = tmp_path_factory.mktemp("snap") / "snapshot_0000.hdf5"
    write_snapshot(path, sedov3d, units={"length_cgs": 3.0857e18, "mass_cgs": 1.989e33})
    return path


def test_kernel_gamma_matches_dehnen_aly_table():
    worst = 0.0
    for name, values in SWIFT_KERNEL_GAMMA.items():
        if name not in sphkit.kernel_names():
            continue
        for dim, expected in zip((1, 2, 3), values, strict=False):
            got = sphkit.Kernel(name, dim).gamma
            worst = max(worst, abs(got - expected))
            assert got == pytest.approx(expected, abs=2e-6), (name, dim)
    print(f"\nmax |gamma - Dehnen & Aly Table 1| = {worst:.1e} (table to 6 decimals)")


@pytest.mark.parametrize("dim", [1, 2, 3])
def test_load_gives_back_the_simulation_fields_exactly(tmp_path, dim):
    if dim == 1:
        sim = sphkit.problems.sod(dim=1, n=64)
    else:
        sim = sphkit.problems.sedov(dim=dim, n=8)
    sim.run(1e-3, progress=False)
    path = write_snapshot(tmp_path / "s.hdf5", sim, params={"run": {"t_end": 1.0}})
    snap = load(path)
    fields = sim.fields()
    assert set(snap.fields) == FIELD_KEYS
    for key, value in fields.items():
        assert snap.fields[key].shape == value.shape, key
        if key == "h":  # stored as SWIFT's h / gamma: back to the support radius to round-off
            assert np.allclose(snap.fields[key], value, rtol=5e-16, atol=0), key
        else:
            assert np.array_equal(snap.fields[key], value), key  # bit for bit
    assert np.array_equal(snap.fields["ids"], sim.ids)
    assert (snap.time, snap.dim, snap.kernel, snap.boxsize) == (
        sim.time, dim, sim.kernel, sim.boxsize,
    )  # fmt: skip
    assert np.array_equal(snap.origin, sim.origin)
    with h5py.File(path) as f:
        assert f["PartType0/Coordinates"].shape == (sim.n, 3)
        assert f["Header"].attrs["Dimension"][0] == dim
        assert f["Header"].attrs["BoxSize"].shape == (3,)
        pos = f["PartType0/Coordinates"][:, :dim]
        box = np.asarray(sim.boxsize)
        assert (pos >= 0).all() and (pos < box).all()  # SWIFT's [0, BoxSize)
        h = f["PartType0/SmoothingLengths"][...]
        gamma = f["HydroScheme"].attrs["Kernel gamma"][0]
        assert np.allclose(h * gamma, fields["h"], rtol=5e-16, atol=0)
        assert list(f["Units"].attrs) == sorted(f["Units"].attrs)  # the five, nothing else
        assert len(f["Units"].attrs) == 5
        for name, ds in f["PartType0"].items():
            for attr in ("U_M exponent", "U_L exponent", "U_t exponent", "U_I exponent"):
                assert attr in ds.attrs, (name, attr)


def test_single_precision(tmp_path, sedov3d):
    path = write_snapshot(tmp_path / "s.hdf5", sedov3d, precision="single")
    with h5py.File(path) as f:
        assert f["PartType0/Densities"].dtype == np.float32
        assert f["PartType0/Coordinates"].dtype == np.float64
    snap = load(path)
    assert np.allclose(snap.fields["rho"], sedov3d.fields()["rho"], rtol=1e-6)


def test_swiftsimio_reads_the_fields(snap3d):
    sw = pytest.importorskip("swiftsimio")
    snap = load(snap3d)
    data = sw.load(str(snap3d))
    gas = data.gas
    assert np.array_equal(gas.coordinates.value + snap.origin, snap.fields["pos"])
    assert np.array_equal(gas.velocities.value, snap.fields["vel"])
    assert np.array_equal(gas.masses.value, snap.fields["mass"])
    assert np.array_equal(gas.densities.value, snap.fields["rho"])
    assert np.array_equal(gas.internal_energies.value, snap.fields["u"])
    assert np.array_equal(gas.pressures.value, snap.fields["P"])
    assert np.array_equal(gas.particle_ids.value, snap.fields["ids"])
    assert np.allclose(gas.smoothing_lengths.value * snap.gamma, snap.fields["h"], rtol=1e-15)
    # units from [units]: swiftsimio names them pc and Msun (its rounding of U_L, U_M: 1e-4)
    cm_per_unit = float((1.0 * gas.coordinates.units).to("cm").value)
    assert cm_per_unit == pytest.approx(3.0857e18, rel=1e-4)
    g_per_unit = float((1.0 * gas.masses.units).to("g").value)
    assert g_per_unit == pytest.approx(1.989e33, rel=1e-3)
    assert float(data.metadata.t.value) == snap.time


def test_swiftsimio_reads_2d(tmp_path):
    sw = pytest.importorskip("swiftsimio")
    sim = sphkit.problems.sedov(dim=2, n=8)
    path = write_snapshot(tmp_path / "s2.hdf5", sim)
    data = sw.load(str(path))
    assert data.metadata.dimension == 2
    assert np.array_equal(data.gas.coordinates.value[:, :2] + sim.origin, sim.fields()["pos"])


def test_pynbody_reads_the_fields(snap3d):
    pynbody = pytest.importorskip("pynbody")
    snap = load(snap3d)
    f = pynbody.load(str(snap3d))
    assert type(f).__name__ == "SwiftSnap"
    gas = f.gas
    order = np.argsort(np.asarray(gas["iord"]))
    assert np.array_equal(np.asarray(gas["iord"])[order], snap.fields["ids"])
    assert np.array_equal(np.asarray(gas["pos"])[order] + snap.origin, snap.fields["pos"])
    assert np.array_equal(np.asarray(gas["rho"])[order], snap.fields["rho"])
    assert np.array_equal(np.asarray(gas["mass"])[order], snap.fields["mass"])
    # pynbody's smooth is SWIFT's h_S: support = gamma * smooth (not 2 * smooth)
    smooth = np.asarray(gas["smooth"])[order]
    assert np.allclose(smooth * snap.gamma, snap.fields["h"], rtol=1e-15)


def test_yt_reads_the_fields(snap3d):
    if np.lib.NumpyVersion(np.__version__) >= "2.4.0":
        pytest.skip("yt 4.4.3 cannot open SWIFT files with numpy >= 2.4 (see README)")
    yt = pytest.importorskip("yt")
    yt.set_log_level(40)
    snap = load(snap3d)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        ds = yt.load(str(snap3d))
        ad = ds.all_data()
        ids = np.asarray(ad["PartType0", "ParticleIDs"]).astype(np.int64)
        order = np.argsort(ids)
        pos = np.asarray(ad["PartType0", "Coordinates"].to("code_length"))[order]
        rho = np.asarray(ad["PartType0", "Densities"].to("code_mass/code_length**3"))[order]
    assert ds.dimensionality == 3 and float(ds.current_time.to("code_time")) == snap.time
    assert np.array_equal(ids[order], snap.fields["ids"])
    assert np.allclose(pos + snap.origin, snap.fields["pos"], rtol=1e-14, atol=1e-14)
    assert np.allclose(rho, snap.fields["rho"], rtol=1e-14)


def test_written_atomically(tmp_path, sedov3d):
    path = write_snapshot(tmp_path / "s.hdf5", sedov3d)
    before = path.read_bytes()

    class Broken:  # a simulation that fails half-way through the file (after its Header)
        def __getattr__(self, name):
            if name == "scheme":
                raise RuntimeError("disk full")
            return getattr(sedov3d, name)

    with pytest.raises(RuntimeError, match="disk full"):
        write_snapshot(path, Broken())
    assert path.read_bytes() == before
    assert [p.name for p in tmp_path.iterdir()] == ["s.hdf5"]  # no temporary file left


def test_reads_a_swift_snapshot(tmp_path):
    """A file as SWIFT writes it: plural names, its h convention, its kernel description."""
    n = 1000
    rng = np.random.default_rng(3)
    path = tmp_path / "swift_0000.hdf5"
    with h5py.File(path, "w") as f:
        h = f.create_group("Header")
        h.attrs["BoxSize"] = np.array([2.0, 2.0, 2.0])
        h.attrs["Dimension"] = np.array([3])
        h.attrs["Time"] = np.array([0.25])
        h.attrs["NumPart_Total"] = np.array([n, 0, 0, 0, 0, 0, 0], dtype=np.uint32)
        h.attrs["NumPart_Total_HighWord"] = np.zeros(7, dtype=np.uint32)
        h.attrs["Code"] = b"SWIFT"
        f.create_group("Policy").attrs["cosmological integration"] = np.array([0])
        f.create_group("Parameters").attrs["InitialConditions:periodic"] = b"1"
        f.create_group("HydroScheme").attrs["Kernel function"] = b"Quintic spline (M6)"
        u = f.create_group("Units")
        u.attrs["Unit length in cgs (U_L)"] = np.array([100.0])
        p = f.create_group("PartType0")
        p.create_dataset("Coordinates", data=rng.random((n, 3)) * 2)
        p.create_dataset("Velocities", data=rng.random((n, 3)))
        p.create_dataset("Masses", data=np.full(n, 0.1))
        p.create_dataset("InternalEnergies", data=np.ones(n))
        p.create_dataset("SmoothingLengths", data=np.full(n, 0.3))
        p.create_dataset("Densities", data=np.ones(n))
        p.create_dataset("ParticleIDs", data=np.arange(100, 100 + n))
    snap = load(path)
    assert (snap.code, snap.kernel, snap.dim, snap.time) == ("SWIFT", "quintic", 3, 0.25)
    assert snap.boxsize == [2.0, 2.0, 2.0]
    assert np.allclose(snap.fields["h"], 0.3 * 2.195775)
    assert snap.units["length_cgs"] == 100.0
    sim = sphkit.Simulation.from_snapshot(path)
    assert sim.kernel == "quintic" and sim.time == 0.25
    assert np.array_equal(sim.ids, np.arange(100, 100 + n))


def test_ic_file_errors_name_what_is_missing(tmp_path):
    pos = np.random.default_rng(0).random((20, 3))
    good = write_ics(tmp_path / "ics.hdf5", pos, None, 0.05, 1.0, boxsize=1.0)
    snap = load(good)
    assert snap.code == "IC" and snap.n == 20 and snap.boxsize == [1.0] * 3
    assert np.array_equal(snap.fields["ids"], np.arange(1, 21))
    cases = {
        "Masses": "missing dataset PartType0/Masses",
        "InternalEnergy": "missing dataset PartType0/InternalEnergies or InternalEnergy",
        "Coordinates": "missing dataset PartType0/Coordinates",
    }
    for dataset, message in cases.items():
        path = tmp_path / f"no_{dataset}.hdf5"
        path.write_bytes(good.read_bytes())
        with h5py.File(path, "a") as f:
            del f["PartType0"][dataset]
        with pytest.raises(SnapshotError, match=message):
            load(path)
    path = tmp_path / "no_box.hdf5"
    path.write_bytes(good.read_bytes())
    with h5py.File(path, "a") as f:
        del f["Header"].attrs["BoxSize"]
    with pytest.raises(SnapshotError, match="missing attribute Header/BoxSize"):
        load(path)
    path = tmp_path / "short.hdf5"
    path.write_bytes(good.read_bytes())
    with h5py.File(path, "a") as f:
        f["Header"].attrs["NumPart_Total"] = np.array([21, 0, 0, 0, 0, 0, 0], dtype=np.uint32)
    with pytest.raises(SnapshotError, match="has 20 rows but Header/NumPart_Total says 21"):
        load(path)
    (tmp_path / "text.hdf5").write_text("not hdf5")
    with pytest.raises(SnapshotError, match="not an HDF5 file"):
        load(tmp_path / "text.hdf5")


def test_from_snapshot_continues_a_run(tmp_path, sedov3d):
    path = write_snapshot(tmp_path / "s.hdf5", sedov3d)
    sim = sphkit.Simulation.from_snapshot(path)
    assert sim.time == sedov3d.time and sim.kernel == sedov3d.kernel
    assert sim.scheme == sedov3d.scheme
    a, b = sim.fields(), sedov3d.fields()
    for key in ("pos", "vel", "mass", "u"):
        assert np.array_equal(a[key], b[key]), key
    assert np.allclose(a["rho"], b["rho"], rtol=1e-5)  # h-rho iteration re-converged
    sim.run(sim.time + 1e-3, progress=False)


def test_dataset_table_is_complete():
    assert set(DATASETS) == FIELD_KEYS
