"""Restart files: every bit of a run's state, so that a restarted run continues exactly as the
uninterrupted one would have.

A restart file is HDF5 (h5py keeps every bit of every array): the core's whole state (every
per-particle array in the order the core holds it, time, step count, next dt, counters, the
diagnostics log), the Python-side settings of the :class:`sphkit.Simulation` (dimension, kernel,
scheme, box, origin, particle IDs) and the run driver's own state (next snapshot, rows of the
statistics file, wall and CPU time so far), under ``/state``, ``/simulation`` and ``/driver``.
A SHA-256 checksum over all datasets and the version of sphkit that wrote it are attributes;
a file from another version, or one whose checksum does not match, is refused.

Under MPI a restart file may come in parts (:func:`write_restart_parts`): each rank's
particles in ``NAME.h5.RANK`` (each a restart file of its own, checksummed alike) and ``NAME.h5``
with the settings, the driver's state and the number of parts.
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


#: The core's per-particle state arrays (the others are scalars, counters and the log).
PER_PARTICLE = (
    "id", "pos", "vel", "acc", "mass", "u", "h", "alpha", "rho", "omega", "pressure", "sound",
    "div_v", "curl_v", "dudt", "dalpha", "v_sig", "smoothed_energy", "smoothed_correction",
    "dedt", "neighbours", "blocks_ti_begin", "blocks_ti_end", "blocks_bin", "blocks_vel_pred",
    "blocks_u_pred",
)  # fmt: skip


def write_restart(
    path: str | Path, sim, driver: dict, *, extra: dict | None = None, parts: int = 0
) -> Path:
    """Write ``sim``'s whole state and the JSON-able ``driver`` dict to ``path`` atomically.
    ``extra``: more arrays (``simulation/NAME``), in the checksum too; ``parts``: the number
    of part files this one stands for (:func:`write_restart_parts`; ``sim`` gives only the
    settings then)."""
    from .. import __version__, build_info

    arrays = {}
    if not parts:
        arrays = {f"state/{k}": np.asarray(v) for k, v in sim._core.state().items()}
        arrays["simulation/ids"] = np.asarray(sim.ids)
    arrays["simulation/origin"] = np.asarray(sim.origin, dtype=np.float64)
    arrays.update({f"simulation/{k}": np.asarray(v) for k, v in (extra or {}).items()})
    settings = {
        "dim": sim.dim,
        "kernel": sim.kernel,
        "scheme": sim.scheme,
        "boxsize": sim.boxsize,
        "parts": parts,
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


def restart_part(path: str | Path, rank: int) -> Path:
    """Rank ``rank``'s part of the distributed restart file ``path`` (``NAME.h5.RANK``)."""
    path = Path(path)
    return path.with_name(f"{path.name}.{rank}")


def write_restart_parts(path: str | Path, sim, comm, driver: dict) -> Path:
    """A decomposed simulation's restart file in parts (collective): each rank writes its own
    particles (:meth:`sphkit.mpi.Simulation.local_view`, with their global ids) to
    :func:`restart_part`, then rank 0 writes ``path``, which holds the settings, the driver's
    state and the number of parts. Nothing is gathered. :func:`read_restart_part` continues
    on the same number of ranks, each rank reading its own part; :func:`read_restart` merges
    the parts into the serial simulation (any number of ranks, or none)."""
    local = sim.local_view()
    global_id = np.sort(sim.f["id"]).astype(np.int64)  # local's caller order
    write_restart(restart_part(path, comm.rank), local, driver, extra={"global_id": global_id})
    comm.Barrier()
    if comm.rank == 0:
        write_restart(path, local, driver, parts=comm.size)
    comm.Barrier()
    return Path(path)


def read_restart(path: str | Path, threads: int = 0):
    """The :class:`sphkit.Simulation` and driver dict saved in ``path`` (the parts of a
    distributed restart file merged).

    Raises :class:`RestartError` for a damaged file, a file of another sphkit version or format,
    or one that is not a restart file.
    """
    path = Path(path)
    arrays, info = _read_arrays(path)
    parts = int(info["simulation"].get("parts", 0))
    if parts:
        for k in range(parts):
            if not restart_part(path, k).is_file():
                raise RestartError(f"{path}: part {restart_part(path, k)} is missing")
        pieces = [_read_arrays(restart_part(path, k)) for k in range(parts)]
        arrays = _merged([a for a, _ in pieces], arrays)
    return _simulation(arrays, info, threads), info["driver"]


def read_restart_part(path: str | Path, rank: int, size: int, threads: int = 0):
    """Rank ``rank``'s part of the distributed restart file ``path`` on ``size`` ranks: the
    serial :class:`sphkit.Simulation` of its particles, their global ids and the driver dict;
    None where ``path`` is not in ``size`` parts."""
    path = Path(path)
    _, info = _read_arrays(path)
    if int(info["simulation"].get("parts", 0)) != size:
        return None
    if not restart_part(path, rank).is_file():
        raise RestartError(f"{path}: part {restart_part(path, rank)} is missing")
    arrays, part_info = _read_arrays(restart_part(path, rank))
    sim = _simulation(arrays, part_info, threads)
    return sim, arrays["simulation/global_id"], info["driver"]


def _merged(parts: list[dict], main: dict) -> dict:
    """One state from the parts' (their particles in the order of their global ids)."""
    arrays = dict(parts[0])
    gid = np.concatenate([p["simulation/global_id"] for p in parts])
    order = np.argsort(gid, kind="stable")
    for key in [k for k in arrays if k.startswith("state/")]:
        if key.removeprefix("state/") not in PER_PARTICLE:
            continue
        rows = []
        for p in parts:
            a = p[key]
            if key != "state/id" and len(a) == len(p["state/id"]):
                # the core's order -> the part's caller order
                a = a[np.argsort(p["state/id"], kind="stable")]
            rows.append(a)
        whole = np.concatenate(rows)
        if len(whole) == len(gid):
            whole = np.arange(len(gid), dtype=whole.dtype) if key == "state/id" else whole[order]
        arrays[key] = whole
    ids = [p["simulation/ids"] for p in parts]
    arrays["simulation/ids"] = np.concatenate(ids)[order]
    arrays["simulation/origin"] = main["simulation/origin"]
    del arrays["simulation/global_id"]
    return arrays


def _simulation(arrays: dict, info: dict, threads: int):
    from ..sim import Simulation

    settings = info["simulation"]
    state = {k.removeprefix("state/"): v for k, v in arrays.items() if k.startswith("state/")}
    for key in ("time", "dt"):
        state[key] = float(state[key])
    for key in ("steps", "updates"):
        state[key] = int(state[key])
    return Simulation._restore(
        state,
        dim=settings["dim"],
        kernel=settings["kernel"],
        scheme=settings["scheme"],
        boxsize=settings["boxsize"],
        origin=arrays["simulation/origin"],
        ids=arrays["simulation/ids"],
        threads=threads,
    )


def _read_arrays(path: Path) -> tuple[dict, dict]:
    """Every array of a restart file and its metadata, its format, version and checksum
    checked."""
    from .. import __version__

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
    return arrays, json.loads(meta)
