"""Restart files: every bit of a run's state, so that a restarted run continues exactly as the
uninterrupted one would have.

A restart file is HDF5 (h5py keeps every bit of every array): the core's whole state (every
per-particle array in the order the core holds it, time, step count, next dt, counters, the
diagnostics log), the Python-side settings of the :class:`sphkit.Simulation` (dimension, kernel,
scheme, box, origin, particle IDs) and the run driver's own state (next snapshot, rows of the
statistics file, wall and CPU time so far), under ``/state``, ``/simulation`` and ``/driver``.
A SHA-256 checksum over all datasets and the version of sphkit that wrote it are attributes;
a file from another version, or one whose checksum does not match, is refused.
"""

from __future__ import annotations

import hashlib
import json
from pathlib import Path

import h5py
import numpy as np

from .atomic import atomic_path

#: Format of restart files; files of another format are refused.
FORMAT = "sphkit-restart-1"


class RestartError(ValueError):
    """A restart file that cannot be used: damaged, of another version, or not one at all."""


def _checksum(arrays: dict[str, np.ndarray], meta: str) -> str:
    digest = hashlib.sha256(meta.encode())
    for name in sorted(arrays):
        a = np.ascontiguousarray(arrays[name])
        digest.update(f"{name}:{a.dtype.str}:{a.shape}".encode())
        digest.update(a.tobytes())
    return digest.hexdigest()


def write_restart(path: str | Path, sim, driver: dict) -> Path:
    """Write ``sim``'s whole state and the JSON-able ``driver`` dict to ``path`` atomically."""
    from .. import __version__, build_info

    state = sim._core.state()
    arrays = {f"state/{k}": np.asarray(v) for k, v in state.items()}
    arrays["simulation/ids"] = np.asarray(sim.ids)
    arrays["simulation/origin"] = np.asarray(sim.origin, dtype=np.float64)
    settings = {
        "dim": sim.dim,
        "kernel": sim.kernel,
        "scheme": sim.scheme,
        "boxsize": sim.boxsize,
    }
    meta = json.dumps({"simulation": settings, "driver": driver}, sort_keys=True)
    with atomic_path(path) as tmp, h5py.File(tmp, "w") as f:
        for name, a in arrays.items():
            f.create_dataset(name, data=a)
        f.attrs["format"] = FORMAT
        f.attrs["sphkit_version"] = __version__
        f.attrs["build"] = build_info
        f.attrs["meta"] = meta
        f.attrs["sha256"] = _checksum(arrays, meta)
    return Path(path)


def read_restart(path: str | Path, threads: int = 0):
    """The :class:`sphkit.Simulation` and driver dict saved in ``path``.

    Raises :class:`RestartError` for a damaged file, a file of another sphkit version or format,
    or one that is not a restart file.
    """
    from .. import __version__
    from ..sim import Simulation

    path = Path(path)
    try:
        with h5py.File(path, "r") as f:
            fmt = f.attrs.get("format")
            if fmt != FORMAT:
                raise RestartError(f"{path}: not a sphkit restart file (format {fmt!r})")
            version = f.attrs.get("sphkit_version")
            if version != __version__:
                raise RestartError(
                    f"{path}: written by sphkit {version}, this is sphkit {__version__}: a "
                    "restart must continue with the version that wrote it"
                )
            arrays = {}
            f.visititems(
                lambda name, obj: (
                    arrays.__setitem__(name, obj[()]) if isinstance(obj, h5py.Dataset) else None
                )
            )
            meta = str(f.attrs["meta"])
            checksum = str(f.attrs["sha256"])
    except RestartError:
        raise
    except (OSError, KeyError, ValueError) as exc:
        raise RestartError(f"{path}: damaged restart file ({exc})") from None
    if _checksum(arrays, meta) != checksum:
        raise RestartError(f"{path}: damaged restart file (checksum does not match)")
    info = json.loads(meta)
    settings = info["simulation"]
    state = {k.removeprefix("state/"): v for k, v in arrays.items() if k.startswith("state/")}
    for key in ("time", "dt"):
        state[key] = float(state[key])
    for key in ("steps", "updates"):
        state[key] = int(state[key])
    sim = Simulation._restore(
        state,
        dim=settings["dim"],
        kernel=settings["kernel"],
        scheme=settings["scheme"],
        boxsize=settings["boxsize"],
        origin=arrays["simulation/origin"],
        ids=arrays["simulation/ids"],
        threads=threads,
    )
    return sim, info["driver"]
