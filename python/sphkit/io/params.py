"""Parameter files: TOML in, every key checked against one declared schema, defaults filled in.

A parameter file has the sections below (each key's default and meaning is declared once, in
:data:`SCHEMA`); unknown sections or keys are an error that names the nearest valid one, wrong
types and out-of-range values name the key and what is allowed. Relative paths (``file``,
``output_dir``) are taken relative to the parameter file's folder.

.. code-block:: toml

    [initial_conditions]
    problem = "sedov"        # a built-in problem (sedov, sod) with its arguments ...
    dim = 3
    n = 32
    # file = "ics.hdf5"      # ... or an HDF5 file in the SWIFT / GADGET IC layout

    [scheme]
    kernel = "cubic_spline"  # and any option of sphkit.sim.SCHEME_DEFAULTS

    [run]
    t_end = 0.1
    output_dir = "output"

    [snapshots]
    interval = 0.01          # or times = [0.0, 0.05, 0.1]
"""

from __future__ import annotations

import copy
import difflib
import math
import tomllib
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from ..kernels import kernel_names
from ..sim.simulation import SCHEME_CHOICES, SCHEME_DEFAULTS


class ParameterError(ValueError):
    """A parameter file that cannot be used; the message names the file, section and key."""


@dataclass(frozen=True)
class Param:
    """One key: its type (``bool``, ``int``, ``float``, ``str``, ``list``), default (None:
    required or optional without default), allowed values or range, and meaning."""

    kind: type
    default: Any
    doc: str
    minimum: float | None = None
    exclusive_minimum: bool = False
    choices: tuple | None = None
    allow_inf: bool = False


def _positive(doc: str, default: Any = None, kind: type = float) -> Param:
    return Param(kind, default, doc, minimum=0.0, exclusive_minimum=True)


_STARTS = ("lattice", "glass")

#: Arguments of the built-in problems (``sphkit.problems``) accepted in ``[initial_conditions]``.
PROBLEM_ARGS = {
    "sedov": {
        "dim": Param(int, 3, "dimension (2 or 3)", choices=(2, 3)),
        "n": Param(int, 32, "particles per box side", minimum=4),
        "energy": _positive("blast energy", 1.0),
        "p_background": _positive("background pressure", 1e-6),
        "start": Param(str, "lattice", "particles on a lattice or a glass", choices=_STARTS),
    },
    "sod": {
        "dim": Param(int, 1, "dimension (1, 2 or 3)", choices=(1, 2, 3)),
        "n": Param(int, 800, "particles per unit length on the dense side", minimum=8),
        "width": Param(
            int,
            16,
            "2D strip / 3D slab width in dense spacings (2D: a multiple of 4; 3D: even)",
            minimum=2,
        ),
        "start": Param(
            str, "lattice", "particles on a lattice or (3D) glass cubes", choices=_STARTS
        ),
    },
}


def _scheme_schema() -> dict[str, Param]:
    schema = {
        "kernel": Param(str, "cubic_spline", "SPH kernel", choices=tuple(kernel_names())),
    }
    for key, default in SCHEME_DEFAULTS.items():
        schema[key] = Param(
            type(default),
            default,
            f"scheme option {key}",
            choices=SCHEME_CHOICES.get(key),
            allow_inf=isinstance(default, float) and math.isinf(default),
        )
    return schema


#: The schema of a parameter file: section -> key -> :class:`Param`.
SCHEMA: dict[str, dict[str, Param]] = {
    "initial_conditions": {
        "problem": Param(str, None, "built-in problem", choices=tuple(PROBLEM_ARGS)),
        "file": Param(str, None, "HDF5 initial conditions (SWIFT / GADGET layout)"),
        "periodic": Param(bool, True, "periodic box of the IC file's BoxSize (file only)"),
    },
    "scheme": _scheme_schema(),
    "run": {
        "t_end": Param(float, None, "end time", minimum=0.0, exclusive_minimum=True),
        "output_dir": Param(str, "output", "output folder"),
        "threads": Param(int, 0, "threads (0: all cores or RAYON_NUM_THREADS)", minimum=0),
    },
    "snapshots": {
        "interval": _positive("time between snapshots, from t = 0"),
        "times": Param(list, None, "snapshot times (instead of interval)"),
        "basename": Param(str, "snapshot", "snapshot file names: BASENAME_NNNN.hdf5"),
        "precision": Param(str, "double", "floating-point precision", choices=("double", "single")),
        "final": Param(bool, True, "also write a snapshot at t_end"),
        "distributed": Param(
            bool,
            False,
            "under MPI: each rank writes its part (BASENAME_NNNN.RANK.hdf5), rank 0 a "
            "snapshot of virtual datasets over them (false: rank 0 writes one gathered file)",
        ),
    },
    "restart": {
        "interval_seconds": _positive("wall-clock seconds between restart files", 600.0),
        "keep": Param(int, 2, "restart files kept (the newest)", minimum=1),
        "distributed": Param(
            bool,
            False,
            "under MPI: each rank writes its part (restart_STEP.h5.RANK), nothing gathered; "
            "the same number of ranks reads them back a part each, any other number merges them",
        ),
    },
    "units": {
        "length_cgs": _positive("length unit in cm", 1.0),
        "mass_cgs": _positive("mass unit in g", 1.0),
        "time_cgs": _positive("time unit in s", 1.0),
    },
}

#: Sections a restart may change (the others must equal the restarted run's).
RESTART_MAY_CHANGE = ("run", "snapshots", "restart")


def nearest(word: str, valid) -> str:
    """`` (did you mean 'x'?)`` for the valid name closest to ``word``, or a list of them."""
    valid = sorted(valid)
    close = difflib.get_close_matches(word, valid, n=1, cutoff=0.5)
    if close:
        return f" (did you mean {close[0]!r}?)"
    return f"; valid: {', '.join(valid)}"


def read_params(path: str | Path, overrides: list[str] = ()) -> dict:
    """Read, check and complete a parameter file; ``overrides`` are ``section.key=value``
    strings (``value`` in TOML syntax, or a bare string) that replace entries of the file.

    Returns the nested dict of every parameter used, defaults included, with absolute paths
    under the private key ``"_base"`` (the parameter file's folder).
    """
    path = Path(path)
    try:
        text = path.read_text()
    except OSError as exc:
        raise ParameterError(f"{path}: cannot read the parameter file ({exc.strerror})") from None
    try:
        raw = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ParameterError(f"{path}: not valid TOML: {exc}") from None
    for item in overrides:
        _apply_override(raw, item, path)
    params = check_params(raw, where=str(path))
    params["_base"] = str(path.resolve().parent)
    return params


def _apply_override(raw: dict, item: str, path: Path) -> None:
    key, sep, value = item.partition("=")
    section, dot, name = key.strip().partition(".")
    if not sep or not dot or not name:
        raise ParameterError(f"-P {item!r}: expected section.key=value")
    try:
        parsed = tomllib.loads(f"v = {value.strip()}")["v"]
    except tomllib.TOMLDecodeError:
        parsed = value.strip()
    raw.setdefault(section, {})
    if not isinstance(raw[section], dict):
        raise ParameterError(f"{path}: [{section}] must be a table")
    raw[section][name] = parsed


def check_params(raw: dict, where: str = "parameters") -> dict:
    """Check a parsed parameter dict against :data:`SCHEMA` and fill in the defaults."""
    for section in raw:
        if section not in SCHEMA:
            raise ParameterError(f"{where}: unknown section [{section}]{nearest(section, SCHEMA)}")
        if not isinstance(raw[section], dict):
            raise ParameterError(f"{where}: [{section}] must be a table, got {raw[section]!r}")
    out: dict[str, dict] = {}
    ics = raw.get("initial_conditions", {})
    problem = ics.get("problem")
    schema = copy.copy(SCHEMA)
    if isinstance(problem, str) and problem in PROBLEM_ARGS:
        schema["initial_conditions"] = {**SCHEMA["initial_conditions"], **PROBLEM_ARGS[problem]}
    for section, keys in schema.items():
        given = raw.get(section, {})
        for key in given:
            if key not in keys:
                hint = nearest(key, keys)
                if section == "initial_conditions" and problem is None and "file" not in given:
                    hint += "; set problem = ... first to use a problem's arguments"
                raise ParameterError(f"{where}: [{section}] unknown key {key!r}{hint}")
        out[section] = {}
        for key, param in keys.items():
            if key in given:
                out[section][key] = _check_value(given[key], param, f"{where}: [{section}] {key}")
            elif param.default is not None and section != "scheme":
                # [scheme] keeps only what was given: a problem may have defaults of its own
                # (Sod: gamma, eta); the run fills in the values the simulation used
                out[section][key] = param.default
    if "problem" in out["initial_conditions"] and "periodic" not in ics:
        del out["initial_conditions"]["periodic"]  # a problem sets its own box
    _check_combinations(out, where)
    return out


def _check_value(value, p: Param, name: str):
    if p.kind is bool:
        if not isinstance(value, bool):
            raise ParameterError(f"{name}: must be true or false, got {value!r}")
    elif p.kind is int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise ParameterError(f"{name}: must be an integer, got {value!r}")
    elif p.kind is float:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ParameterError(f"{name}: must be a number, got {value!r}")
        value = float(value)
        if math.isnan(value) or (math.isinf(value) and not p.allow_inf):
            raise ParameterError(f"{name}: must be finite, got {value}")
    elif p.kind is str:
        if not isinstance(value, str):
            raise ParameterError(f"{name}: must be a string, got {value!r}")
    elif p.kind is list:
        if not isinstance(value, list):
            raise ParameterError(f"{name}: must be a list, got {value!r}")
    if p.choices is not None and value not in p.choices:
        allowed = ", ".join(repr(c) for c in p.choices)
        raise ParameterError(f"{name}: must be one of {allowed}, got {value!r}{_hint(value, p)}")
    if p.minimum is not None:
        low = value <= p.minimum if p.exclusive_minimum else value < p.minimum
        if low:
            op = ">" if p.exclusive_minimum else ">="
            raise ParameterError(f"{name}: must be {op} {p.minimum:g}, got {value!r}")
    return value


def _hint(value, p: Param) -> str:
    if isinstance(value, str):
        close = difflib.get_close_matches(value, [str(c) for c in p.choices], n=1, cutoff=0.5)
        if close:
            return f" (did you mean {close[0]!r}?)"
    return ""


def _check_combinations(p: dict, where: str) -> None:
    ics, snaps = p["initial_conditions"], p["snapshots"]
    if ("problem" in ics) == ("file" in ics):
        raise ParameterError(
            f"{where}: [initial_conditions] needs exactly one of problem = ... or file = ..."
        )
    if "t_end" not in p["run"]:
        raise ParameterError(f"{where}: [run] t_end is required (the end time)")
    t_end = p["run"]["t_end"]
    if "interval" in snaps and "times" in snaps:
        raise ParameterError(f"{where}: [snapshots] give interval or times, not both")
    if "times" in snaps:
        times = snaps["times"]
        name = f"{where}: [snapshots] times"
        for t in times:
            if isinstance(t, bool) or not isinstance(t, (int, float)) or not math.isfinite(t):
                raise ParameterError(f"{name}: must be a list of numbers, got {t!r}")
        times = [float(t) for t in times]
        if any(b <= a for a, b in zip(times, times[1:], strict=False)):
            raise ParameterError(f"{name}: must increase strictly, got {times}")
        if times and (times[0] < 0 or times[-1] > t_end):
            raise ParameterError(f"{name}: must lie in [0, t_end = {t_end}], got {times}")
        snaps["times"] = times
    basename = snaps["basename"]
    if not basename or "/" in basename or basename.startswith("."):
        raise ParameterError(
            f"{where}: [snapshots] basename: must be a plain file name, got {basename!r}"
        )
    if "problem" in ics and ics["problem"] == "sod" and ics["dim"] == 3 and ics["width"] % 2:
        raise ParameterError(f"{where}: [initial_conditions] width: must be even in 3D")
    if (
        "problem" in ics
        and ics["problem"] == "sod"
        and ics["dim"] == 1
        and ics["start"] != "lattice"
    ):
        raise ParameterError(f"{where}: [initial_conditions] start: a glass needs dim = 3")


def snapshot_times(params: dict) -> list[float]:
    """The times at which snapshots are written, in order (t_end included if ``final``)."""
    snaps, t_end = params["snapshots"], params["run"]["t_end"]
    if "times" in snaps:
        times = list(snaps["times"])
    elif "interval" in snaps:
        count = int(math.floor(t_end / snaps["interval"] * (1 + 1e-12)))
        times = [k * snaps["interval"] for k in range(count + 1)]
    else:
        times = [0.0]
    if snaps["final"] and (not times or times[-1] < t_end * (1 - 1e-12)):
        times.append(t_end)
    return times


def resolve(params: dict, relative: str) -> Path:
    """A path of the parameter file, relative to its folder."""
    return Path(params.get("_base", ".")) / Path(relative).expanduser()


def public(params: dict) -> dict:
    """The parameters without private keys, in a canonical order (sections as in
    :data:`SCHEMA`, keys sorted), as written to used_parameters.toml."""
    return {
        section: {k: params[section][k] for k in sorted(params[section])}
        for section in SCHEMA
        if section in params
    }


def to_toml(params: dict) -> str:
    """The used parameters as TOML text, with a header line."""
    import tomli_w

    from .. import __version__

    head = f"# sphkit {__version__}: every parameter of this run, defaults included\n"
    return head + tomli_w.dumps(public(params))


def physics_differences(used: dict, new: dict) -> list[str]:
    """Keys outside :data:`RESTART_MAY_CHANGE` whose values differ between the ``used``
    parameters of a run and ``new`` ones (of ``[scheme]``, the keys ``new`` sets)."""
    out = []
    for section in SCHEMA:
        if section in RESTART_MAY_CHANGE:
            continue
        sa, sb = used.get(section, {}), new.get(section, {})
        keys = set(sb) if section == "scheme" else set(sa) | set(sb)
        for key in sorted(keys):
            if sa.get(key) != sb.get(key):
                out.append(f"[{section}] {key}: {sa.get(key)!r} -> {sb.get(key)!r}")
    return out
