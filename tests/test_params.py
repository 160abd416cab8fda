"""Parameter files: defaults filled in, every kind of bad input refused with a message naming the
key (and the nearest valid one), before any work; the CLI prints one line and exits with 2."""

import subprocess
import sys

import pytest

from sphkit.io import params as P

GOOD = """
[initial_conditions]
problem = "sedov"
dim = 2
n = 8

[run]
t_end = 0.01
output_dir = "out"

[snapshots]
interval = 0.005
"""


def write(tmp_path, text, name="p.toml"):
    path = tmp_path / name
    path.write_text(text)
    return path


def test_defaults_filled_in_and_relative_paths(tmp_path):
    p = P.read_params(write(tmp_path, GOOD))
    assert p["initial_conditions"] == {
        "problem": "sedov", "dim": 2, "n": 8, "energy": 1.0, "p_background": 1e-6,
        "start": "lattice",
    }  # fmt: skip
    assert p["run"] == {"t_end": 0.01, "output_dir": "out", "threads": 0}
    assert p["snapshots"]["basename"] == "snapshot" and p["snapshots"]["precision"] == "double"
    assert p["snapshots"]["distributed"] is False
    assert p["restart"] == {"interval_seconds": 600.0, "keep": 2, "distributed": False}
    assert p["units"] == {"length_cgs": 1.0, "mass_cgs": 1.0, "time_cgs": 1.0}
    assert p["scheme"] == {}  # the run fills in what the simulation used
    assert P.resolve(p, "out") == tmp_path.resolve() / "out"
    assert P.snapshot_times(p) == [0.0, 0.005, 0.01]


def test_snapshot_times():
    p = {"run": {"t_end": 1.0}, "snapshots": {"interval": 0.3, "final": True}}
    assert P.snapshot_times(p) == pytest.approx([0.0, 0.3, 0.6, 0.9, 1.0])
    p["snapshots"]["final"] = False
    assert len(P.snapshot_times(p)) == 4
    p = {"run": {"t_end": 1.0}, "snapshots": {"times": [0.5], "final": False}}
    assert P.snapshot_times(p) == [0.5]


def test_overrides(tmp_path):
    path = write(tmp_path, GOOD)
    p = P.read_params(
        path, ["run.t_end=0.5", "scheme.kernel=wendland_c2", "initial_conditions.n=9"]
    )
    assert p["run"]["t_end"] == 0.5 and p["scheme"]["kernel"] == "wendland_c2"
    assert p["initial_conditions"]["n"] == 9
    with pytest.raises(P.ParameterError, match="section.key=value"):
        P.read_params(path, ["t_end=1"])


BAD = [
    ("[run]\nt_ned = 1\n", r"\[run\] unknown key 't_ned' \(did you mean 't_end'\?\)"),
    ("[snapshot]\ninterval = 1\n", r"unknown section \[snapshot\] \(did you mean 'snapshots'\?\)"),
    ("[scheme]\netaa = 2\n", r"\[scheme\] unknown key 'etaa' \(did you mean 'eta'\?\)"),
    ("[run]\nt_end = 'soon'\n", r"\[run\] t_end: must be a number, got 'soon'"),
    ("[run]\nt_end = -1\n", r"\[run\] t_end: must be > 0, got -1"),
    ("[run]\nthreads = 1.5\n", r"\[run\] threads: must be an integer, got 1.5"),
    (
        "[scheme]\nkernel = 'cubic'\n",
        r"kernel: must be one of .* \(did you mean 'cubic_spline'\?\)",
    ),
    ("[scheme]\nswitch = 1\n", r"\[scheme\] switch: must be a string, got 1"),
    ('[scheme]\nswitch = "mm"\n', r"\[scheme\] switch: must be one of"),
    ("[snapshots]\nprecision = 'half'\n", r"precision: must be one of 'double', 'single'"),
    ("[snapshots]\ntimes = [0.1, 0.05]\n", r"times: must increase strictly"),
    ("[snapshots]\ntimes = [0.0, 2.0]\n", r"times: must lie in \[0, t_end"),
    ("[snapshots]\ninterval = 0.1\ntimes = [0.1]\n", r"interval or times, not both"),
    ("[snapshots]\nbasename = 'a/b'\n", r"basename: must be a plain file name"),
    ("[units]\nlength_cgs = 0\n", r"\[units\] length_cgs: must be > 0"),
    ("[restart]\nkeep = 0\n", r"\[restart\] keep: must be >= 1"),
    ("[initial_conditions]\nstart = 'grid'\n", r"start: must be one of 'lattice', 'glass'"),
]


def test_sod_glass_needs_3d(tmp_path):
    text = '[initial_conditions]\nproblem = "sod"\nstart = "glass"\n[run]\nt_end = 0.1\n'
    with pytest.raises(P.ParameterError, match=r"start: a glass needs dim = 3"):
        P.read_params(write(tmp_path, text))


@pytest.mark.parametrize("extra, message", BAD, ids=[m[:30] for _, m in BAD])
def test_bad_values_name_the_key(tmp_path, extra, message):
    base = {
        "[initial_conditions]": 'problem = "sedov"\ndim = 2\nn = 8\n',
        "[run]": "" if "t_end" in extra else "t_end = 0.01\n",
    }
    section = extra.split("\n")[0]
    if section in base:  # merge into the section so that TOML stays valid
        base[section] += extra.split("\n", 1)[1]
        text = "".join(f"{k}\n{v}" for k, v in base.items())
    else:
        text = "".join(f"{k}\n{v}" for k, v in base.items()) + extra
    with pytest.raises(P.ParameterError, match=message) as info:
        P.read_params(write(tmp_path, text))
    print(f"\n{info.value}")


def test_combinations(tmp_path):
    with pytest.raises(P.ParameterError, match="exactly one of problem"):
        P.read_params(write(tmp_path, "[run]\nt_end = 1\n"))
    both = '[initial_conditions]\nproblem = "sod"\nfile = "x.hdf5"\n[run]\nt_end = 1\n'
    with pytest.raises(P.ParameterError, match="exactly one of problem"):
        P.read_params(write(tmp_path, both))
    with pytest.raises(P.ParameterError, match=r"\[run\] t_end is required"):
        P.read_params(write(tmp_path, '[initial_conditions]\nproblem = "sod"\n'))
    wrong_arg = '[initial_conditions]\nproblem = "sod"\nenergy = 1\n[run]\nt_end = 1\n'
    with pytest.raises(P.ParameterError, match="unknown key 'energy'"):
        P.read_params(write(tmp_path, wrong_arg))
    dim = '[initial_conditions]\nproblem = "sedov"\ndim = 1\n[run]\nt_end = 1\n'
    with pytest.raises(P.ParameterError, match=r"dim: must be one of 2, 3, got 1"):
        P.read_params(write(tmp_path, dim))


def test_unreadable_and_invalid_toml(tmp_path):
    with pytest.raises(P.ParameterError, match="cannot read the parameter file"):
        P.read_params(tmp_path / "missing.toml")
    with pytest.raises(P.ParameterError, match="not valid TOML"):
        P.read_params(write(tmp_path, "[run\nt_end = 1"))


def run_cli(*args, cwd):
    return subprocess.run(
        [sys.executable, "-m", "sphkit.cli", *args], cwd=cwd, capture_output=True, text=True
    )


def test_cli_user_errors_are_one_line_and_status_2(tmp_path):
    cases = {
        "unknown key": (GOOD.replace("n = 8", "nn = 8"), "unknown key 'nn'"),
        "scheme range": (GOOD + "[scheme]\neta = -1.0\n", "[scheme] eta: must be finite and > 0"),
        "bad kernel for forces": (GOOD + "[scheme]\nkernel = 'top_hat'\n", "top_hat"),
        "missing IC file": (
            GOOD.replace('problem = "sedov"\ndim = 2\nn = 8', 'file = "nothing.hdf5"'),
            "nothing.hdf5: no such file",
        ),
    }
    for name, (text, message) in cases.items():
        path = write(tmp_path, text, f"{name.replace(' ', '_')}.toml")
        r = run_cli("run", path.name, cwd=tmp_path)
        assert r.returncode == 2, (name, r.stderr)
        lines = r.stderr.strip().splitlines()
        assert len(lines) == 1 and lines[0].startswith("sphkit: error: "), (name, r.stderr)
        assert message in lines[0], (name, lines[0])
        assert "Traceback" not in r.stderr
        assert not (tmp_path / "out").exists(), f"{name}: output folder made before the error"
        print(f"\n{name}: {lines[0]}")
