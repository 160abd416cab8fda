"""sphkit.mpi: the same bits on 1, 2, 3 and 4 ranks, and the serial answer to round-off.

Each case runs as ``mpiexec -n K python -m mpi4py tests/mpi_case.py`` in a subprocess with a
timeout (``-m mpi4py`` ends the whole job when a rank raises)."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("mpi4py")
MPIEXEC = shutil.which("mpiexec") or str(Path(sys.executable).with_name("mpiexec"))
if not Path(MPIEXEC).exists():
    pytest.skip("no mpiexec", allow_module_level=True)

CASE = Path(__file__).with_name("mpi_case.py")
FIELDS = ("pos", "vel", "acc", "mass", "u", "h", "rho", "alpha", "div_v", "dudt")
#: Steps per case: enough for particles to cross rank boundaries (Sedov: the blast moves the
#: central particles across the key ranges that meet at the centre; Sod: the tube's waves).
STEPS = {"sedov": 12, "sedov_pe": 8, "sod": 12, "open": 10}


def run(case: str, ranks: int | None, out: Path) -> dict:
    env = dict(os.environ, RAYON_NUM_THREADS="1")
    if ranks is None:
        cmd = [sys.executable, str(CASE), case, str(STEPS[case]), str(out), "--serial"]
    else:
        cmd = [MPIEXEC, "-n", str(ranks), sys.executable, "-m", "mpi4py", str(CASE)]
        cmd += [case, str(STEPS[case]), str(out)]
    done = subprocess.run(cmd, capture_output=True, text=True, timeout=600, env=env)
    assert done.returncode == 0, done.stderr[-3000:]
    with np.load(out) as z:
        return {k: z[k] for k in z.files}


@pytest.mark.parametrize("case", ["sedov", "sod", "open", "sedov_pe"])
def test_every_field_is_bitwise_equal_on_1_to_4_ranks(case, tmp_path):
    runs = {k: run(case, k, tmp_path / f"{k}.npz") for k in (1, 2, 3, 4)}
    serial = run(case, None, tmp_path / "serial.npz")
    base = runs[1]
    for k in (2, 3, 4):
        for name in FIELDS:
            a, b = base[name], runs[k][name]
            differ = int(np.count_nonzero(a.view(np.uint64) != b.view(np.uint64)))
            assert differ == 0, f"{case}: {name} differs in {differ} values between 1 and {k} ranks"
    # the serial code sums in tree order: the same answer to round-off
    worst = 0.0
    for name in FIELDS:
        a, b = base[name], serial[name]
        scale = np.max(np.abs(b)) + 1e-300
        worst = max(worst, float(np.max(np.abs(a - b)) / scale))
    print(f"{case}: t = {float(base['time']):.4g}, largest difference from serial {worst:.2e}")
    assert worst < 1e-8, f"{case}: differs from the serial run by {worst:.2e}"
    assert float(base["time"]) == pytest.approx(float(serial["time"]), rel=1e-10)


def test_a_rank_that_raises_ends_the_job(tmp_path):
    cmd = [MPIEXEC, "-n", "2", sys.executable, "-m", "mpi4py", str(CASE), "nonsense", "1", "x"]
    done = subprocess.run(cmd, capture_output=True, text=True, timeout=120)
    assert done.returncode != 0
    assert "unknown case" in done.stderr + done.stdout
