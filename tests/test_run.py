"""``sphkit run``: the shipped parameter files run (CI-sized with -P overrides), a run interrupted
by a signal and restarted ends with snapshots bitwise identical to the uninterrupted run's,
restart files of another version or damaged ones are refused, the output folder is protected,
and the run leaves its record (statistics.csv, run.log, used_parameters.toml)."""

import csv
import os
import shutil
import signal
import subprocess
import sys
import time
import tomllib
from pathlib import Path

import h5py
import numpy as np
import pytest
import tomli_w
from cli_helper import cli

import sphkit
from sphkit.io.restart import RestartError, read_restart
from sphkit.sim.runner import RunError, Runner
from sphkit.sim.statistics import COLUMNS

ROOT = Path(__file__).resolve().parents[1]
EXAMPLES = sorted(p for p in ROOT.glob("examples/*/*.toml") if "output" not in p.parts)
#: CI-sized versions of the shipped runs: -P overrides per example file
SMALL = {
    "sedov3d.toml": ["initial_conditions.n=8", "run.t_end=0.004", "snapshots.interval=0.002"],
    "sedov2d.toml": ["initial_conditions.n=16", "run.t_end=0.004", "snapshots.interval=0.002"],
    "sod1d.toml": ["initial_conditions.n=160", "run.t_end=0.01", "snapshots.times=[0.0, 0.005]"],
    "sod3d.toml": ["initial_conditions.n=16", "initial_conditions.width=12", "run.t_end=0.005"],
    "sod1d_ics.toml": ["run.t_end=0.01"],
}

SEDOV2D = """
[initial_conditions]
problem = "sedov"
dim = 2
n = 16

[run]
t_end = 0.01
output_dir = "out"

[snapshots]
interval = 0.0025

[restart]
interval_seconds = 1e-9
keep = 3
"""


#: The global step with internal-energy kicks (sphkit.problems.GLOBAL_SCHEME) as a [scheme]
#: section and as command-line overrides
GLOBAL_TOML = "\n" + tomli_w.dumps({"scheme": sphkit.problems.GLOBAL_SCHEME})
GLOBAL = [f"scheme.{line.replace(' = ', '=')}" for line in GLOBAL_TOML.splitlines()[2:]]


def copy_example(path: Path, dest: Path) -> Path:
    folder = dest / path.parent.name
    folder.mkdir(parents=True, exist_ok=True)
    target = folder / path.name
    shutil.copy(path, target)
    if path.name == "sod1d_ics.toml":
        sys.path.insert(0, str(path.parent))
        try:
            from make_ics import sod_ics
        finally:
            sys.path.pop(0)
        sod_ics(folder / "sod1d_ics.hdf5", n=160)
    return target


def test_every_example_has_a_small_version():
    assert {p.name for p in EXAMPLES} == set(SMALL)


@pytest.mark.parametrize("example", EXAMPLES, ids=[p.name for p in EXAMPLES])
def test_shipped_parameter_files_run(example, tmp_path):
    params = copy_example(example, tmp_path)
    r = cli("run", params, *[f"-P{o}" for o in SMALL[example.name]], "--quiet", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    used = tomllib.loads(
        (params.parent / "output" / params.stem / "used_parameters.toml").read_text()
    )
    out = params.parent / used["run"]["output_dir"]
    snaps = sorted(out.glob("*_[0-9][0-9][0-9][0-9].hdf5"))
    assert len(snaps) >= 2, r.stdout
    last = sphkit.load(snaps[-1])
    assert last.time == pytest.approx(used["run"]["t_end"], rel=1e-12)
    assert last.params == used  # every used parameter, defaults included, in each snapshot
    assert set(used["scheme"]) == {"kernel", *sphkit.sim.SCHEME_DEFAULTS}
    summary = r.stdout.strip().splitlines()[-1]
    assert summary.startswith("done:") and "us CPU per particle update" in summary
    print(f"\n{example.name}: {summary}")


def test_statistics_log_and_snapshot_times(tmp_path):
    (tmp_path / "p.toml").write_text(SEDOV2D)
    result = Runner(tmp_path / "p.toml", progress=False).run()
    sim, out = result.sim, result.output
    with open(out / "statistics.csv") as f:
        rows = list(csv.DictReader(f))
    assert tuple(rows[0]) == COLUMNS
    assert len(rows) == sim.steps and int(rows[-1]["step"]) == sim.steps
    assert float(rows[-1]["time"]) == sim.time == 0.01
    assert int(rows[-1]["updates"]) == sim.updates
    d = sim.diagnostics()
    assert float(rows[-1]["total"]) == d["total"][-1]  # written exactly
    assert np.allclose([float(r["dt"]) for r in rows], np.diff(d["time"]), rtol=1e-9)
    # steps are shortened to land on the snapshot times
    times = [sphkit.load(p).time for p in result.snapshots]
    assert times == [0.0, 0.0025, 0.005, 0.0075, 0.01]
    assert {0.0025, 0.005, 0.0075} <= {float(r["time"]) for r in rows}
    log = (out / "run.log").read_text()
    assert "started" in log and "done:" in log and log.count("snapshot ") == 5
    assert len(list((out / "restart").glob("restart_*.h5"))) == 3  # keep = 3


def test_statistics_of_individual_timesteps(tmp_path):
    """With block steps, ``active`` counts the particles updated in each sub-step and ``bins``
    the particles in each time bin (all of them, in more than one bin once the blast runs)."""
    # the default scheme; to t = 0.01 every particle's own step is longer than the snapshot
    # interval, so all share bin 0: a longer run, snapshots further apart
    params = SEDOV2D.replace("t_end = 0.01", "t_end = 0.04").replace("= 0.0025", "= 0.01")
    (tmp_path / "p.toml").write_text(params)
    result = Runner(tmp_path / "p.toml", progress=False).run()
    assert result.sim.scheme["timesteps"] == "individual"
    sim = result.sim
    with open(result.output / "statistics.csv") as f:
        rows = list(csv.DictReader(f))
    active = [int(r["active"]) for r in rows]
    assert sum(active) == sim.updates and min(active) < sim.n
    bins = [[int(c) for c in r["bins"].split()] for r in rows]
    assert all(sum(b) == sim.n for b in bins)
    assert max(sum(c > 0 for c in b) for b in bins) > 1
    summary = (result.output / "run.log").read_text().strip().splitlines()[-1]
    assert "done:" in summary and "would need" not in summary


def no_wall(path: Path) -> list[dict]:
    """The rows of a statistics.csv without the wall-clock column."""
    with open(path) as f:
        return [{k: v for k, v in row.items() if k != "wall_seconds"} for row in csv.DictReader(f)]


def test_interrupted_and_restarted_run_is_bitwise_identical(tmp_path):
    """Global steps: SIGINT after 7 steps, then --restart: every snapshot and the statistics
    (but the wall clock column) equal the uninterrupted run's byte for byte."""
    a, b = tmp_path / "a", tmp_path / "b"
    for d in (a, b):
        d.mkdir()
        (d / "p.toml").write_text(SEDOV2D.replace("1e-9", "1e9"))
    Runner(a / "p.toml", GLOBAL, progress=False).run()
    stopped = Runner(b / "p.toml", GLOBAL, progress=False, stop_after_steps=7).run()
    assert stopped.stopped_by == signal.SIGINT and stopped.sim.steps == 7
    assert len(stopped.snapshots) == 1  # t = 0 only
    resumed = Runner(b / "p.toml", GLOBAL, restart=True, progress=False).run()
    assert resumed.sim.steps > 7 and resumed.sim.time == 0.01
    names = sorted(p.name for p in (a / "out").glob("snapshot_*.hdf5"))
    assert names == sorted(p.name for p in (b / "out").glob("snapshot_*.hdf5")) and len(names) == 5
    for name in names:
        assert (a / "out" / name).read_bytes() == (b / "out" / name).read_bytes(), name
    assert no_wall(a / "out/statistics.csv") == no_wall(b / "out/statistics.csv")
    print(f"\n{len(names)} snapshots bitwise identical after a SIGINT at step 7 and --restart")


def test_sigterm_from_outside_then_restart(tmp_path):
    """A real signal from another process in the middle of a run: the run writes a restart file,
    says how to resume, exits 143; the restarted run ends bitwise equal to an uninterrupted one."""
    text = SEDOV2D.replace("n = 16", "n = 32").replace("1e-9", "1e9").replace("0.01", "0.02")
    # global steps: enough of them (the default's individual steps take 3) to be interrupted
    text = text.replace("interval = 0.0025", "interval = 0.01") + GLOBAL_TOML
    a, b = tmp_path / "a", tmp_path / "b"
    for d in (a, b):
        d.mkdir()
        (d / "p.toml").write_text(text)
    proc = subprocess.Popen(
        [sys.executable, "-m", "sphkit.cli", "run", "p.toml", "--quiet"],
        cwd=b,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    stats = b / "out" / "statistics.csv"
    deadline = time.time() + 120
    while time.time() < deadline and proc.poll() is None:
        if stats.exists() and stats.read_text().count("\n") > 10:
            break
        time.sleep(0.02)
    os.kill(proc.pid, signal.SIGTERM)
    out, err = proc.communicate(timeout=120)
    assert proc.returncode == 128 + signal.SIGTERM, (out, err)
    assert "stopped by SIGTERM" in err and "--restart" in err
    r = cli("run", "p.toml", "--restart", "--quiet", cwd=b)
    assert r.returncode == 0, r.stderr
    assert cli("run", "p.toml", "--quiet", cwd=a).returncode == 0
    names = sorted(p.name for p in (a / "out").glob("snapshot_*.hdf5"))
    assert len(names) == 3
    for name in names:
        assert (a / "out" / name).read_bytes() == (b / "out" / name).read_bytes(), name


def test_output_folder_is_protected(tmp_path):
    (tmp_path / "p.toml").write_text(SEDOV2D.replace("0.01", "0.002"))
    assert cli("run", "p.toml", "--quiet", cwd=tmp_path).returncode == 0
    before = (tmp_path / "out" / "snapshot_0000.hdf5").read_bytes()
    r = cli("run", "p.toml", "--quiet", cwd=tmp_path)
    assert r.returncode == 2 and "holds another run's output" in r.stderr
    assert "--overwrite" in r.stderr and len(r.stderr.strip().splitlines()) == 1
    assert (tmp_path / "out" / "snapshot_0000.hdf5").read_bytes() == before
    r = cli("run", "p.toml", "--quiet", "--overwrite", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    # a file where the output folder should be; a folder that cannot be made
    (tmp_path / "blocker").write_text("")
    for out, message in (("blocker", "is not a folder"), ("blocker/sub", "cannot write to")):
        (tmp_path / "q.toml").write_text(SEDOV2D.replace('"out"', f'"{out}"'))
        r = cli("run", "q.toml", "--quiet", cwd=tmp_path)
        assert r.returncode == 2 and message in r.stderr, r.stderr
    r = cli("run", "p.toml", "--restart", "--overwrite", cwd=tmp_path)
    assert r.returncode == 2 and "exclude each other" in r.stderr
    # a run killed mid-write leaves a temporary file beside the complete ones: removed on restart
    stale = tmp_path / "out" / ".snapshot_0002.hdf5.abc123.tmp"
    stale.write_bytes(b"half a snapshot")
    r = cli("run", "p.toml", "--restart", "--quiet", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    assert not stale.exists()
    assert (tmp_path / "out" / "snapshot_0000.hdf5").exists()


def test_restart_refusals(tmp_path):
    (tmp_path / "p.toml").write_text(SEDOV2D.replace("1e-9", "1e9"))
    with pytest.raises(RunError, match="no restart file"):
        Runner(tmp_path / "p.toml", restart=True, progress=False).run()
    Runner(tmp_path / "p.toml", progress=False, stop_after_steps=3).run()
    (restart,) = (tmp_path / "out" / "restart").glob("restart_*.h5")
    # the physics may not change on a restart; the end time may
    with pytest.raises(RunError, match=r"changes the physics.*\[scheme\] courant"):
        Runner(tmp_path / "p.toml", ["scheme.courant=0.2"], restart=True).run()
    # another version
    saved = restart.read_bytes()
    with h5py.File(restart, "a") as f:
        f.attrs["sphkit_version"] = "0.0.1"
    with pytest.raises(RunError, match="written by sphkit 0.0.1, this is sphkit"):
        Runner(tmp_path / "p.toml", restart=True, progress=False).run()
    # damaged: a flipped bit in a dataset, or a truncated file
    restart.write_bytes(saved)
    with h5py.File(restart, "a") as f:
        f["state/u"][5] += 1e-12
    with pytest.raises(RestartError, match="checksum does not match"):
        read_restart(restart)
    restart.write_bytes(saved[: len(saved) // 2])
    with pytest.raises(RestartError, match="damaged restart file"):
        read_restart(restart)
    r = cli("run", "p.toml", "--restart", cwd=tmp_path)
    assert r.returncode == 2 and "damaged restart file" in r.stderr, r.stderr
    restart.write_bytes(saved)
    result = Runner(tmp_path / "p.toml", ["run.t_end=0.012"], restart=True, progress=False).run()
    assert result.sim.time == 0.012


def test_run_from_swift_layout_ic_file(tmp_path):
    """An IC file written with plain h5py the way SWIFT's example scripts write theirs."""
    n = 16
    x = (np.arange(n) + 0.5) / n
    pos = np.stack(np.meshgrid(x, x, indexing="ij"), -1).reshape(-1, 2)
    u = np.where(((pos - 0.5) ** 2).sum(1) < 0.01, 10.0, 0.01)
    with h5py.File(tmp_path / "ics.hdf5", "w") as f:
        h = f.create_group("Header")
        h.attrs["BoxSize"] = 1.0  # GADGET: a scalar
        h.attrs["NumPart_Total"] = [n * n, 0, 0, 0, 0, 0]
        h.attrs["NumPart_ThisFile"] = [n * n, 0, 0, 0, 0, 0]
        h.attrs["NumPart_Total_HighWord"] = [0, 0, 0, 0, 0, 0]
        h.attrs["MassTable"] = [0.0] * 6
        h.attrs["Time"] = 0.0
        h.attrs["Dimension"] = 2
        g = f.create_group("PartType0")
        full = np.zeros((n * n, 3))
        full[:, :2] = pos
        g.create_dataset("Coordinates", data=full)
        g.create_dataset("Velocities", data=np.zeros((n * n, 3)), dtype="f")
        g.create_dataset("Masses", data=np.full(n * n, 1.0 / n**2), dtype="f")
        g.create_dataset("InternalEnergy", data=u, dtype="f")
        g.create_dataset("SmoothingLength", data=np.full(n * n, 1.2348 / n), dtype="f")
        g.create_dataset("ParticleIDs", data=np.arange(1, n * n + 1), dtype="L")
    (tmp_path / "p.toml").write_text(
        '[initial_conditions]\nfile = "ics.hdf5"\n[run]\nt_end = 0.005\n'
        "[snapshots]\ninterval = 0.005\n"
    )
    r = cli("run", "p.toml", "--quiet", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    last = sphkit.load(tmp_path / "output" / "snapshot_0001.hdf5")
    assert last.dim == 2 and last.n == n * n and last.time == 0.005
    assert np.array_equal(np.sort(last.fields["ids"]), np.arange(1, n * n + 1))
    assert last.boxsize == [1.0, 1.0]
    assert (np.abs(last.fields["vel"]).max()) > 0  # the hot spot pushes outward


@pytest.mark.parametrize("formulation", ["density_energy", "pressure_energy", "total_energy"])
def test_restart_with_individual_timesteps_is_bitwise_identical(tmp_path, formulation):
    """Interrupted in the middle of a block-step segment (bins, step ends and predictions in the
    restart file; the smoothed pressures of pressure-energy SPH; de/dt of total-energy kicks),
    the restarted run ends with the uninterrupted run's snapshots, byte for byte."""
    a, b = tmp_path / "a", tmp_path / "b"
    over = ['scheme.timesteps="individual"']
    params = SEDOV2D.replace("1e-9", "1e9")
    if formulation == "total_energy":
        # the default scheme: without the energy criterion the steps are longer, so a longer
        # run with snapshots further apart
        params = params.replace("t_end = 0.01", "t_end = 0.04").replace("= 0.0025", "= 0.01")
    else:
        # internal-energy kicks with the energy criterion (and the hot bin)
        over += ["scheme.total_energy=false", "scheme.energy_factor=0.1"]
        over.append(f'scheme.formulation="{formulation}"')
    for d in (a, b):
        d.mkdir()
        (d / "p.toml").write_text(params)
    Runner(a / "p.toml", over, progress=False).run()
    stopped = Runner(b / "p.toml", over, progress=False, stop_after_steps=11).run()
    assert stopped.sim._core.state()["blocks_running"]  # stopped inside a segment
    Runner(b / "p.toml", over, restart=True, progress=False).run()
    names = sorted(p.name for p in (a / "out").glob("snapshot_*.hdf5"))
    assert len(names) == 5
    for name in names:
        assert (a / "out" / name).read_bytes() == (b / "out" / name).read_bytes(), name
