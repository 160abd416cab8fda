"""Writing initial-condition files in the SWIFT / GADGET HDF5 layout, the files SWIFT's examples
use (``PartType0/Coordinates``, ``Velocities``, ``Masses``, ``InternalEnergy``,
``SmoothingLength``, ``ParticleIDs``; ``Header`` with ``BoxSize``, ``NumPart_Total``,
``Dimension``), so that sphkit, SWIFT and GADGET-like codes can start from the same file."""

from __future__ import annotations

from pathlib import Path

import h5py
import numpy as np

from .._validate import as_points, per_particle
from .atomic import atomic_path


def write_ics(
    path,
    pos,
    vel,
    mass,
    u,
    boxsize,
    *,
    h=None,
    ids=None,
    kernel: str = "cubic_spline",
    periodic: bool = True,
) -> Path:
    """Write an IC file. ``pos`` lies in ``[0, boxsize)``; ``h`` (optional) are sphkit support
    radii, stored as SWIFT's ``h / gamma`` of ``kernel``; ``ids`` default to ``1 .. n``."""
    from ..kernels import Kernel

    pos = as_points(pos, "pos")
    n, dim = pos.shape
    vel = np.zeros_like(pos) if vel is None else as_points(vel, "vel", dim=dim)
    box = np.zeros(3)
    box[:dim] = np.broadcast_to(np.asarray(boxsize, dtype=float), (dim,))
    counts = np.zeros(7, dtype=np.uint32)
    counts[0] = n
    with atomic_path(path) as tmp, h5py.File(tmp, "w") as f:
        header = f.create_group("Header")
        header.attrs["BoxSize"] = box
        header.attrs["Dimension"] = np.array([dim], dtype=np.int32)
        header.attrs["NumPart_ThisFile"] = counts
        header.attrs["NumPart_Total"] = counts
        header.attrs["NumPart_Total_HighWord"] = np.zeros(7, dtype=np.uint32)
        header.attrs["MassTable"] = np.zeros(7)
        header.attrs["Flag_Entropy_ICs"] = np.zeros(7, dtype=np.uint32)
        header.attrs["NumFilesPerSnapshot"] = np.array([1], dtype=np.int32)
        header.attrs["Time"] = np.array([0.0])
        runtime = f.create_group("RuntimePars")
        runtime.attrs["PeriodicBoundariesOn"] = np.array([int(periodic)], dtype=np.int32)
        part = f.create_group("PartType0")
        full = np.zeros((n, 3))
        full[:, :dim] = pos
        part.create_dataset("Coordinates", data=full)
        full = np.zeros((n, 3))
        full[:, :dim] = vel
        part.create_dataset("Velocities", data=full)
        part.create_dataset("Masses", data=per_particle(mass, n, "mass"))
        part.create_dataset("InternalEnergy", data=per_particle(u, n, "u", allow_zero=True))
        if h is not None:
            gamma = Kernel(kernel, dim).gamma
            part.create_dataset("SmoothingLength", data=per_particle(h, n, "h") / gamma)
        ids = np.arange(1, n + 1) if ids is None else np.asarray(ids)
        part.create_dataset("ParticleIDs", data=ids.astype(np.int64))
    return Path(path)
