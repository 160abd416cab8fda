"""sphkit.mpi: the same bits on 1, 2, 3 and 4 ranks, and the serial answer to round-off.

Each case runs as ``mpiexec -n K python -m mpi4py tests/mpi_case.py`` in a subprocess with a
timeout (``-m mpi4py`` ends the whole job when a rank raises)."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import warnings
from pathlib import Path

import numpy as np
import pytest
import tomli_w

import sphkit

pytest.importorskip("mpi4py")
MPIEXEC = shutil.which("mpiexec") or str(Path(sys.executable).with_name("mpiexec"))
if not Path(MPIEXEC).exists():
    pytest.skip("no mpiexec", allow_module_level=True)

CASE = Path(__file__).with_name("mpi_case.py")
FIELDS = ("pos", "vel", "acc", "mass", "u", "h", "rho", "alpha", "div_v", "dudt")
#: Steps per case: enough for particles to cross rank boundaries (Sedov: the blast moves the
#: central particles across the key ranges that meet at the centre; Sod: the tube's waves).
STEPS = {"sedov": 20, "sedov_pe": 10, "sod": 20, "open": 20}
#: ... with individual time steps: sub-steps (a few segments' worth on the blast)
STEPS.update(sedov_ind=40, sod_ind=20, open_ind=30, sedov_pe_ind=20)
#: ... with global steps, total-energy kicks and the corrector
STEPS.update(sedov_te=12, open_te=12)
#: ... with individual steps, internal-energy kicks and the hot bin
STEPS.update(sedov_hot=30, open_hot=20)


def run(case: str, ranks: int | str, out: Path, *extra: str) -> dict:
    """Run a case on ``ranks`` MPI ranks, or serially (``"serial"``: ordered sums; ``"plain"``:
    the serial code's default tree-order sums)."""
    env = dict(os.environ, RAYON_NUM_THREADS="1")
    if isinstance(ranks, str):
        cmd = [sys.executable, str(CASE), case, str(STEPS[case]), str(out), f"--{ranks}"]
    else:
        cmd = [MPIEXEC, "-n", str(ranks), sys.executable, "-m", "mpi4py", str(CASE)]
        cmd += [case, str(STEPS[case]), str(out), *extra]
    done = subprocess.run(cmd, capture_output=True, text=True, timeout=600, env=env)
    assert done.returncode == 0, done.stderr[-3000:]
    with np.load(out) as z:
        return {k: z[k] for k in z.files}


@pytest.mark.parametrize(
    "case",
    ["sedov", "sod", "open", "sedov_pe", "sedov_ind", "sod_ind", "open_ind", "sedov_pe_ind"]
    + ["sedov_te", "open_te", "sedov_hot", "open_hot"],
)
def test_every_field_is_bitwise_equal_on_1_to_4_ranks(case, tmp_path):
    runs = {k: run(case, k, tmp_path / f"{k}.npz") for k in (1, 2, 3, 4)}
    runs["serial"] = run(case, "serial", tmp_path / "serial.npz")
    plain = run(case, "plain", tmp_path / "plain.npz")
    base = runs[1]
    moved = {k: tuple(int(v) for v in runs[k]["moved"]) for k in (2, 3, 4)}
    print(f"{case}: (migrated, halo copies) summed over the steps and ranks: {moved}")
    assert all(halo > 0 for _, halo in moved.values())
    kind = case.removesuffix("_ind").removesuffix("_te").removesuffix("_hot")
    if kind in ("sod", "open"):
        # particles crossed rank boundaries on every rank count
        assert all(migrated > 0 for migrated, _ in moved.values()), moved
    if kind == "sod":
        # ... and the periodic box's faces (the tube's second, mirrored discontinuity)
        assert int(base["wrapped"]) > 0
    for k in (2, 3, 4, "serial"):
        for name in FIELDS:
            a, b = base[name], runs[k][name]
            differ = int(np.count_nonzero(a.view(np.uint64) != b.view(np.uint64)))
            assert differ == 0, f"{case}: {name} differs in {differ} values between 1 and {k} ranks"
    # the serial code's default sums in tree order: the same answer to round-off (global
    # steps: largest difference; individual steps, where a round-off difference can move a
    # particle to another bin and the runs part by a step's change there: the L1 norm)
    worst = 0.0
    for name in FIELDS:
        a, b = base[name], plain[name]
        if case.endswith(("_ind", "_hot")):
            diff = float(np.abs(a - b).sum() / (np.abs(b).sum() + 1e-300))
        else:
            diff = float(np.max(np.abs(a - b)) / (np.max(np.abs(b)) + 1e-300))
        worst = max(worst, diff)
    print(f"{case}: t = {float(base['time']):.4g}, largest difference from serial {worst:.2e}")
    # (measured: sod_ind 1e-5, open_ind 8.5e-3, the sedov cases 2e-15)
    tolerance = 2e-2 if case.endswith(("_ind", "_hot")) else 1e-8
    assert worst < tolerance, f"{case}: differs from the serial run by {worst:.2e}"
    if not case.endswith(("_ind", "_hot")):  # (a moved bin moves the sub-steps' ends too)
        assert float(base["time"]) == pytest.approx(float(plain["time"]), rel=1e-10)


def test_a_restored_state_continues_bit_for_bit(tmp_path):
    """Through a serial view (what restart files and snapshots hold) and back onto 3 ranks."""
    straight = run("sod", 2, tmp_path / "straight.npz")
    restored = run("sod", 3, tmp_path / "restored.npz", "--restart-at", "5")
    for name in FIELDS:
        a, b = straight[name], restored[name]
        assert np.array_equal(a.view(np.uint64), b.view(np.uint64)), name


def test_a_rank_that_raises_ends_the_job(tmp_path):
    cmd = [MPIEXEC, "-n", "2", sys.executable, "-m", "mpi4py", str(CASE), "nonsense", "1", "x"]
    done = subprocess.run(cmd, capture_output=True, text=True, timeout=120)
    assert done.returncode != 0
    assert "unknown case" in done.stderr + done.stdout


PARAMS = """
[initial_conditions]
problem = "sedov"
dim = 3
n = 12

[scheme]
kernel = "cubic_spline"
ordered_sums = true
{scheme}
[run]
t_end = 0.002
output_dir = "{out}"

[snapshots]
interval = 0.001
basename = "sedov"
"""


#: sphkit.mpi's scheme spelled out, so that the serial run of PARAMS runs it too
GLOBAL_KEYS = tomli_w.dumps(sphkit.problems.GLOBAL_SCHEME)


def sphkit_run(params: Path, ranks: int | None) -> subprocess.CompletedProcess:
    cmd = [sys.executable, "-m", "sphkit", "run", str(params), "--quiet"]
    if ranks is not None:
        cmd = [MPIEXEC, "-n", str(ranks), *cmd]
    env = dict(os.environ, RAYON_NUM_THREADS="1")
    return subprocess.run(cmd, capture_output=True, text=True, timeout=300, env=env)


def datasets(path: Path) -> dict:
    import h5py

    out = {}
    with h5py.File(path) as f:
        f.visititems(
            lambda n, o: out.__setitem__(n, o[()]) if isinstance(o, h5py.Dataset) else None
        )
    return out


@pytest.mark.parametrize("scheme", [GLOBAL_KEYS, ""], ids=["global", "default"])
def test_sphkit_run_on_2_ranks_writes_the_serial_snapshots(tmp_path, scheme):
    runs = {}
    for ranks in (None, 2):
        out = tmp_path / f"out_{ranks}"
        params = tmp_path / f"sedov_{ranks}.toml"
        params.write_text(PARAMS.format(out=out, scheme=scheme))
        done = sphkit_run(params, ranks)
        assert done.returncode == 0, done.stderr[-3000:]
        runs[ranks] = out
    for snap in ("sedov_0001.hdf5", "sedov_0002.hdf5"):
        a, b = datasets(runs[None] / snap), datasets(runs[2] / snap)
        assert sorted(a) == sorted(b)
        differ = [k for k in a if a[k].tobytes() != b[k].tobytes()]
        assert differ == [], f"{snap}: {differ}"
    # the restart file of the decomposed run continues serially
    assert sorted((runs[2] / "restart").glob("restart_*.h5"))


def test_distributed_snapshots_are_the_serial_ones_in_rank_order(tmp_path):
    """`[snapshots] distributed = true` on 3 ranks: a part per rank and a snapshot of virtual
    datasets over them, whose rows sorted by ParticleIDs are the serial snapshot's bit for bit;
    it opens where it is moved with its parts, and a missing part is an error."""
    import h5py

    runs = {}
    for ranks in (None, 3):
        out = tmp_path / f"out_{ranks}"
        params = tmp_path / f"sedov_{ranks}.toml"
        text = PARAMS.format(out=out, scheme=GLOBAL_KEYS)
        params.write_text(
            text.replace('basename = "sedov"', 'basename = "sedov"\ndistributed = true')
        )
        done = sphkit_run(params, ranks)
        assert done.returncode == 0, done.stderr[-3000:]
        runs[ranks] = out
    parts = sorted(p.name for p in runs[3].glob("sedov_0002.*.hdf5"))
    assert parts == ["sedov_0002.0.hdf5", "sedov_0002.1.hdf5", "sedov_0002.2.hdf5"]
    moved = tmp_path / "moved"
    moved.mkdir()
    for p in runs[3].glob("sedov_0002*.hdf5"):
        p.rename(moved / p.name)
    serial, virtual = datasets(runs[None] / "sedov_0002.hdf5"), datasets(moved / "sedov_0002.hdf5")
    assert sorted(serial) == sorted(virtual)
    order = np.argsort(virtual["PartType0/ParticleIDs"], kind="stable")
    differ = [k for k in serial if serial[k].tobytes() != virtual[k][order].tobytes()]
    assert differ == []
    with h5py.File(moved / "sedov_0002.hdf5") as f:
        assert f["PartType0/Coordinates"].is_virtual
        assert int(f["Header"].attrs["Virtual"][0]) == 1
    snap = sphkit.load(moved / "sedov_0002.hdf5")
    assert snap.n == len(order) and snap.time == sphkit.load(runs[None] / "sedov_0002.hdf5").time
    # the readers users have (test dependencies) open it as one file
    mass = serial["PartType0/Masses"].sum()
    sw = pytest.importorskip("swiftsimio")
    assert float(sw.load(str(moved / "sedov_0002.hdf5")).gas.masses.sum()) == pytest.approx(mass)
    pb = pytest.importorskip("pynbody")
    assert float(pb.load(str(moved / "sedov_0002.hdf5")).gas["mass"].sum()) == pytest.approx(mass)
    if np.lib.NumpyVersion(np.__version__) < "2.4.0":  # yt 4.4.3 needs numpy < 2.4 (README)
        yt = pytest.importorskip("yt")
        yt.set_log_level(40)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            ad = yt.load(str(moved / "sedov_0002.hdf5")).all_data()
            assert float(ad["gas", "mass"].sum()) == pytest.approx(mass)
    (moved / "sedov_0002.1.hdf5").unlink()
    with pytest.raises(sphkit.io.SnapshotError, match=r"sedov_0002\.1\.hdf5, which is missing"):
        sphkit.load(moved / "sedov_0002.hdf5")


#: An interrupted decomposed run: SIGINT after argv[2] steps (every rank), as a user's Ctrl-C.
INTERRUPTED = """
import sys
from mpi4py import MPI
from sphkit.sim.runner import Runner
Runner(sys.argv[1], progress=False, stop_after_steps=int(sys.argv[2]), comm=MPI.COMM_WORLD).run()
"""


@pytest.mark.parametrize("scheme", [GLOBAL_KEYS, ""], ids=["global", "default"])
def test_distributed_restarts_continue_bit_for_bit(tmp_path, scheme):
    """`[restart] distributed = true` on 2 ranks: a part per rank, nothing gathered; the run
    interrupted and continued on 2 ranks (a part each) or serially (the parts merged) ends
    with the uninterrupted run's snapshots, bit for bit; a missing part is an error. With the
    default individual steps the interruption falls inside a segment (the bins, step ends
    and predictions travel in the parts)."""
    from sphkit.io.restart import RestartError, read_restart

    text = PARAMS.format(out="{out}", scheme=scheme).replace("t_end = 0.002", "t_end = 0.003")
    stop = 20
    if not scheme:  # 13 sub-steps in segments of 0.01: the 6th ends inside the second
        text = text.replace("t_end = 0.003", "t_end = 0.03").replace("= 0.001", "= 0.01")
        stop = 6
    text += "\n[restart]\ndistributed = true\n"
    full, cut = tmp_path / "full", tmp_path / "cut"
    for out in (full, cut):
        (tmp_path / f"{out.name}.toml").write_text(text.format(out=out))
    done = sphkit_run(tmp_path / "full.toml", 2)
    assert done.returncode == 0, done.stderr[-3000:]
    env = dict(os.environ, RAYON_NUM_THREADS="1")
    script = [sys.executable, "-m", "mpi4py", "-c", INTERRUPTED, str(tmp_path / "cut.toml")]
    script.append(str(stop))
    done = subprocess.run(
        [MPIEXEC, "-n", "2", *script], capture_output=True, text=True, timeout=300, env=env
    )
    assert done.returncode == 0, done.stderr[-3000:]
    (newest,) = sorted((cut / "restart").glob("restart_*.h5"))[-1:]
    assert sorted(p.name for p in cut.glob("restart/*.h5.*")) == [
        newest.name + ".0",
        newest.name + ".1",
    ]
    serial = tmp_path / "serial"
    shutil.copytree(cut, serial)
    (tmp_path / "serial.toml").write_text(text.format(out=serial))
    for name, ranks in (("cut", 2), ("serial", None)):
        cmd = [sys.executable, "-m", "sphkit", "run", str(tmp_path / f"{name}.toml"), "--quiet"]
        cmd = cmd + ["--restart"]
        cmd = cmd if ranks is None else [MPIEXEC, "-n", str(ranks), *cmd]
        done = subprocess.run(cmd, capture_output=True, text=True, timeout=300, env=env)
        assert done.returncode == 0, (name, done.stderr[-3000:])
        a = datasets(full / "sedov_0003.hdf5")
        b = datasets(tmp_path / name / "sedov_0003.hdf5")
        differ = [k for k in a if a[k].tobytes() != b[k].tobytes()]
        assert differ == [], (name, differ)
    # (in the run continued on 2 ranks: the serial one may have rewritten a whole file over
    # the parts' main file of the same step)
    part = sorted((cut / "restart").glob("restart_*.h5.1"))[-1]
    part.unlink()
    with pytest.raises(RestartError, match=f"part {part} is missing"):
        read_restart(part.with_name(part.name.removesuffix(".1")))


def test_sphkit_run_on_ranks_runs_the_serial_default_scheme(tmp_path):
    """A parameter file that leaves the time stepping out runs on ranks with the serial
    defaults (individual steps, total-energy kicks)."""
    import tomllib

    out = tmp_path / "out"
    params = tmp_path / "sedov.toml"
    params.write_text(PARAMS.format(out=out, scheme="").replace("t_end = 0.002", "t_end = 0.001"))
    done = sphkit_run(params, 2)
    assert done.returncode == 0, done.stderr[-3000:]
    used = tomllib.loads((out / "used_parameters.toml").read_text())["scheme"]
    defaults = sphkit.sim.simulation.SCHEME_DEFAULTS
    assert (used["timesteps"], used["total_energy"]) == ("individual", True)
    assert used["energy_factor"] == defaults["energy_factor"]


def test_a_bad_parameter_file_fails_on_every_rank_without_hanging(tmp_path):
    params = tmp_path / "bad.toml"
    params.write_text(PARAMS.format(out="/proc/no-such-place", scheme=GLOBAL_KEYS))
    done = sphkit_run(params, 2)
    assert done.returncode != 0
    assert "error" in done.stderr


def test_bad_input_is_refused_before_any_work():
    from sphkit import mpi

    pos = np.random.default_rng(0).random((200, 3))
    # the options not given are sphkit.mpi's (global steps), not the serial default
    # the options not given are the serial default's (individual steps), as serially
    sim = mpi.Simulation(pos, mass=1 / 200, u=1.0, boxsize=1.0)
    assert sim.scheme["timesteps"] == "individual" and sim.scheme["total_energy"] is True
    assert sim.scheme == sphkit.Simulation(pos, mass=1 / 200, u=1.0, boxsize=1.0).scheme
    with pytest.raises(ValueError, match="unknown scheme option"):
        mpi.Simulation(pos, mass=1 / 200, u=1.0, boxsize=1.0, courantt=0.2)
    with pytest.raises(ValueError, match="pos"):
        mpi.Simulation(pos + 1.0, mass=1 / 200, u=1.0, boxsize=1.0)
    with pytest.raises(ValueError, match="vel"):
        mpi.Simulation(pos, np.zeros((10, 3)), mass=1 / 200, u=1.0, boxsize=1.0)
    # the periodic minimum image needs supports below half the box: refused, as serially
    axis = (np.arange(6) + 0.5) / 6
    lattice = np.stack(np.meshgrid(axis, axis, axis, indexing="ij"), -1).reshape(-1, 3)
    for make in (sphkit.Simulation, mpi.Simulation):
        with pytest.raises(ValueError, match="half its shortest side"):
            make(lattice, mass=1 / 216, u=1.0, boxsize=1.0, eta=3.5)
