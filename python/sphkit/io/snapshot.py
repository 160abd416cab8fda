"""Reading snapshots and initial conditions: sphkit's own files, SWIFT's snapshots, and IC files
in the SWIFT / GADGET layout, all into one :class:`Snapshot` with sphkit's conventions
(smoothing lengths are support radii, positions in the caller's coordinates)."""

from __future__ import annotations

import tomllib
from dataclasses import dataclass, field
from pathlib import Path

import h5py
import numpy as np

from ..kernels import SWIFT_KERNEL_GAMMA, Kernel
from .swift import FIELD_OF


class SnapshotError(ValueError):
    """A file that is not a usable snapshot or IC file; the message names what is missing."""


@dataclass
class Snapshot:
    """A snapshot or IC file read into memory.

    ``fields`` has the keys of :meth:`sphkit.Simulation.fields` that the file holds (``pos``,
    ``vel`` of shape (n, dim); ``h`` the kernel's support radius), plus ``ids``.
    """

    path: Path
    fields: dict
    time: float
    dim: int
    boxsize: list | None
    origin: np.ndarray
    kernel: str | None
    gamma: float | None
    params: dict = field(default_factory=dict)
    units: dict = field(default_factory=dict)
    code: str = "sphkit"

    @property
    def n(self) -> int:
        """Number of particles."""
        return len(self.fields["pos"])

    def __repr__(self) -> str:
        return (
            f"Snapshot({str(self.path)!r}, code={self.code}, n={self.n}, dim={self.dim}, "
            f"time={self.time}, kernel={self.kernel})"
        )


#: SWIFT's ``HydroScheme/Kernel function`` descriptions -> sphkit kernel names.
SWIFT_KERNELS = {
    "cubic": "cubic_spline",
    "quartic": "quartic_spline",
    "quintic": "quintic",
    "wendland c2": "wendland_c2",
    "wendland c4": "wendland_c4",
    "wendland c6": "wendland_c6",
}


def load(path: str | Path, kernel: str | None = None, periodic: bool | None = None) -> Snapshot:
    """Read a snapshot or IC file: sphkit's, SWIFT's, or GADGET's HDF5 layout.

    ``kernel`` is the kernel assumed for the file's ``SmoothingLength(s)`` where the file does
    not name one (IC files: default ``cubic_spline``); ``periodic`` overrides the file's
    boundary (IC files carry none: default periodic).
    """
    path = Path(path)
    try:
        f = h5py.File(path, "r")
    except FileNotFoundError:
        raise SnapshotError(f"{path}: no such file") from None
    except OSError as exc:
        raise SnapshotError(f"{path}: not an HDF5 file ({exc})") from None
    with f:
        return _read(f, path, kernel, periodic)


def _attr(group, name: str, path: Path, default=None):
    if name in group.attrs:
        value = group.attrs[name]
        if isinstance(value, bytes | np.bytes_):
            return value.decode()
        return value
    if default is not None:
        return default
    raise SnapshotError(f"{path}: missing attribute {group.name.strip('/')}/{name}")


def _one(value) -> float:
    return np.asarray(value).reshape(-1)[0].item()


def _read(f: h5py.File, path: Path, kernel: str | None, periodic: bool | None) -> Snapshot:
    if "Header" not in f:
        raise SnapshotError(f"{path}: missing group Header (not a SWIFT / GADGET file)")
    if "PartType0" not in f:
        raise SnapshotError(f"{path}: missing group PartType0 (no gas particles)")
    header, part = f["Header"], f["PartType0"]
    ours = f.get("sphkit")
    code = "sphkit" if ours is not None else ("SWIFT" if "Policy" in f else "IC")
    dim = int(_one(_attr(header, "Dimension", path, default=[3])))
    if dim not in (1, 2, 3):
        raise SnapshotError(f"{path}: Header/Dimension must be 1, 2 or 3, got {dim}")
    box = np.asarray(_attr(header, "BoxSize", path), dtype=np.float64).reshape(-1)
    box = np.full(dim, box[0]) if box.size == 1 else box[:dim]
    n_total = np.asarray(_attr(header, "NumPart_Total", path), dtype=np.int64).reshape(-1)
    high = np.asarray(header.attrs.get("NumPart_Total_HighWord", [0]), dtype=np.int64).reshape(-1)
    n = int(n_total[0] + (high[0] << 32 if high.size else 0))
    fields: dict = {}
    for name, ds in part.items():
        key = FIELD_OF.get(name)
        if key is None or key in fields or not isinstance(ds, h5py.Dataset):
            continue
        _check_sources(ds, path, name)
        data = ds[...]
        if len(data) != n:
            raise SnapshotError(
                f"{path}: PartType0/{name} has {len(data)} rows but Header/NumPart_Total says {n}"
            )
        fields[key] = data
    for key, name in (("pos", "Coordinates"), ("vel", "Velocities"), ("u", "InternalEnergies")):
        if key not in fields:
            alt = {"u": " or InternalEnergy"}.get(key, "")
            raise SnapshotError(f"{path}: missing dataset PartType0/{name}{alt}")
    if "mass" not in fields:
        table = np.asarray(header.attrs.get("MassTable", [0.0]), dtype=float).reshape(-1)
        if table.size == 0 or table[0] <= 0:
            raise SnapshotError(
                f"{path}: missing dataset PartType0/Masses (and Header/MassTable[0] is not > 0)"
            )
        fields["mass"] = np.full(n, table[0])
    for key in ("pos", "vel", "acc"):
        if key in fields:
            arr = np.asarray(fields[key], dtype=np.float64)
            if arr.ndim == 1:
                arr = arr[:, None]
            if arr.shape[1] < dim:
                raise SnapshotError(f"{path}: {key} needs {dim} columns, got {arr.shape}")
            fields[key] = np.ascontiguousarray(arr[:, :dim])
    if "ids" not in fields:
        fields["ids"] = np.arange(n, dtype=np.int64)
    fields["ids"] = np.asarray(fields["ids"], dtype=np.int64)
    if ours is None and len(np.unique(fields["ids"])) != n:  # sphkit writes unique IDs
        raise SnapshotError(f"{path}: PartType0/ParticleIDs are not unique")
    params, units = {}, _units(f)
    if ours is not None:
        kernel = _attr(ours, "Kernel", path)
        gamma = float(_one(_attr(ours, "Kernel gamma", path)))
        origin = np.asarray(_attr(ours, "Origin", path), dtype=np.float64)
        is_periodic = bool(_one(_attr(ours, "Periodic", path)))
        box = np.asarray(_attr(ours, "BoxSize", path), dtype=np.float64)
        text = _attr(ours, "Parameters", path, default="")
        params = tomllib.loads(text) if text else {}
    else:
        kernel, gamma = _swift_kernel(f, dim, kernel)
        origin = np.zeros(dim)
        is_periodic = _swift_periodic(f)
    if periodic is not None:
        is_periodic = bool(periodic)
    if "h" in fields and gamma is not None:
        fields["h"] = np.asarray(fields["h"], dtype=np.float64) * gamma
    if "pos" in fields:
        fields["pos"] = fields["pos"] + origin
    time = float(_one(header.attrs.get("Time", [0.0])))
    return Snapshot(
        path=path,
        fields=fields,
        time=time,
        dim=dim,
        boxsize=box.tolist() if is_periodic else None,
        origin=origin,
        kernel=kernel,
        gamma=gamma,
        params=params,
        units=units,
        code=code,
    )


def _check_sources(ds: h5py.Dataset, path: Path, name: str) -> None:
    """The files a virtual dataset maps (the parts of a distributed snapshot) must be there:
    HDF5 would read a missing one's rows as zeros."""
    if not ds.is_virtual:
        return
    for source in ds.virtual_sources():
        if source.file_name == ".":
            continue
        part = Path(source.file_name)
        if not part.is_absolute():
            part = path.parent / part
        if not part.is_file():
            raise SnapshotError(f"{path}: PartType0/{name} maps the part {part}, which is missing")


def _units(f: h5py.File) -> dict:
    group = f.get("Units") or f.get("InternalCodeUnits")
    names = {"length_cgs": "U_L", "mass_cgs": "U_M", "time_cgs": "U_t"}
    out = {}
    for key, sym in names.items():
        full = [k for k in (group.attrs if group is not None else []) if f"({sym})" in k]
        out[key] = float(_one(group.attrs[full[0]])) if full else 1.0
    return out


def _swift_kernel(f: h5py.File, dim: int, kernel: str | None) -> tuple[str | None, float | None]:
    """The kernel of a SWIFT snapshot (from ``HydroScheme``) or the assumed one of an IC file,
    and its gamma (SWIFT's ``h_S = H / gamma``)."""
    hydro = f.get("HydroScheme")
    if kernel is None and hydro is not None and "Kernel function" in hydro.attrs:
        text = hydro.attrs["Kernel function"]
        text = (text.decode() if isinstance(text, bytes | np.bytes_) else str(text)).lower()
        kernel = next((v for k, v in SWIFT_KERNELS.items() if k in text), None)
        if kernel is None:
            return None, None
    kernel = kernel or "cubic_spline"
    if kernel in SWIFT_KERNEL_GAMMA:
        return kernel, SWIFT_KERNEL_GAMMA[kernel][dim - 1]
    return kernel, Kernel(kernel, dim).gamma


def _swift_periodic(f: h5py.File) -> bool:
    for group, key in (
        ("Parameters", "InitialConditions:periodic"),
        ("RuntimePars", "PeriodicBoundariesOn"),
    ):
        g = f.get(group)
        if g is not None and key in g.attrs:
            value = g.attrs[key]
            value = value.decode() if isinstance(value, bytes | np.bytes_) else value
            return bool(int(_one(value) if not isinstance(value, str) else value))
    return True
