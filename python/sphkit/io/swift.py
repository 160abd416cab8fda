"""Snapshots in SWIFT's HDF5 layout, so that swiftsimio, yt, pynbody and h5py open them as they
are.

What each reader needs (read from their code: swiftsimio 12.4, yt 4.4.3, pynbody 2.8):

- ``Header``: ``Code = "SWIFT"`` (yt recognises the format by it), ``BoxSize`` (a 3-vector even
  in 1D and 2D), ``Dimension``, ``Time``, ``NumPart_ThisFile`` / ``NumPart_Total`` /
  ``NumPart_Total_HighWord``, ``MassTable``, ``NumFilesPerSnapshot``, ``Redshift``,
  ``Scale-factor``; every one-value attribute a 1-element array, strings fixed-length bytes.
- ``Units`` and ``InternalCodeUnits``: exactly the five ``Unit ... in cgs (U_x)`` attributes
  (swiftsimio breaks on an extra one; pynbody reads ``InternalCodeUnits``).
- ``Cosmology`` with ``Cosmological run = 0``; ``Policy`` with ``cosmological integration = 0``
  (pynbody takes a file for SWIFT only if ``Policy`` exists); ``Parameters`` with
  ``InitialConditions:periodic`` (yt, swiftsimio); ``HydroScheme`` and ``SubgridScheme`` (yt).
- Every dataset: the five ``U_x exponent`` attributes (without them swiftsimio returns None for
  the field), ``a-scale exponent``, ``h-scale exponent`` and the conversion factors to CGS.

sphkit adds a ``/sphkit`` group (version, kernel, gamma, box origin, the used parameters as TOML)
that no reader needs and :func:`sphkit.load` uses to restore everything exactly.

Smoothing lengths: the file stores SWIFT's ``h_S = h / gamma`` (``h`` sphkit's support radius,
``gamma`` = ``Kernel.gamma``, SWIFT's ``kernel_gamma``), recorded in ``HydroScheme`` as
``Kernel gamma``. Coordinates are stored relative to the box's lower corner, in ``[0, BoxSize)``,
as SWIFT's are; ``/sphkit`` records the corner (``Origin``) and ``sphkit.load`` adds it back.
"""

from __future__ import annotations

import concurrent.futures
from pathlib import Path

import h5py
import numpy as np

from .atomic import atomic_path

#: SWIFT's particle types per file (gas, dark matter, background DM, sinks, stars, BHs, neutrinos).
N_TYPES = 7

#: Version of sphkit's additions to the layout (the ``/sphkit`` group).
LAYOUT_VERSION = 1


def exponents(field: str, dim: int) -> tuple[float, float, float]:
    """(mass, length, time) exponents of a field's unit in ``dim`` dimensions."""
    d = float(dim)
    return {
        "pos": (0, 1, 0),
        "vel": (0, 1, -1),
        "acc": (0, 1, -2),
        "mass": (1, 0, 0),
        "h": (0, 1, 0),
        "rho": (1, -d, 0),
        "u": (0, 2, -2),
        "P": (1, 2 - d, -2),
        "cs": (0, 1, -1),
        "alpha": (0, 0, 0),
        "omega": (0, 0, 0),
        "div_v": (0, 0, -1),
        "dudt": (0, 2, -3),
        "neighbours": (0, 0, 0),
        "ids": (0, 0, 0),
        "dt": (0, 0, 1),
    }[field]


#: sphkit field -> (SWIFT dataset name, description). Names SWIFT itself uses come first.
DATASETS = {
    "pos": ("Coordinates", "Positions of the particles, relative to the box's lower corner"),
    "vel": ("Velocities", "Velocities of the particles"),
    "mass": ("Masses", "Masses of the particles"),
    "h": ("SmoothingLengths", "SWIFT smoothing lengths h_S = H / kernel_gamma (H: support)"),
    "rho": ("Densities", "SPH densities"),
    "u": ("InternalEnergies", "Specific internal energies"),
    "P": ("Pressures", "Pressures"),
    "ids": ("ParticleIDs", "Unique IDs of the particles"),
    "alpha": ("ViscosityParameters", "Artificial viscosity parameters alpha"),
    "dt": ("TimeSteps", "Time step each particle takes next"),
    "acc": ("Accelerations", "Hydrodynamic accelerations"),
    "cs": ("SoundSpeeds", "Sound speeds"),
    "omega": ("GradHTerms", "Grad-h terms Omega (Springel & Hernquist 2002)"),
    "div_v": ("VelocityDivergences", "SPH velocity divergences"),
    "dudt": ("InternalEnergyRates", "Rates of change of the specific internal energy"),
    "neighbours": ("NeighbourCounts", "Neighbours within the support"),
}

#: SWIFT dataset -> sphkit field, with the names of SWIFT's and GADGET's IC files.
FIELD_OF = {name: field for field, (name, _) in DATASETS.items()} | {
    "SmoothingLength": "h",
    "InternalEnergy": "u",
    "Density": "rho",
    "Velocity": "vel",
    "Mass": "mass",
}


def _scalar(value, dtype=np.float64) -> np.ndarray:
    return np.array([value], dtype=dtype)


def _bytes(text: str) -> np.bytes_:
    return np.bytes_(text.encode())


def units_attrs(units: dict) -> dict:
    """The five ``Unit ... in cgs (U_x)`` attributes of ``Units`` / ``InternalCodeUnits``."""
    return {
        "Unit mass in cgs (U_M)": _scalar(units["mass_cgs"]),
        "Unit length in cgs (U_L)": _scalar(units["length_cgs"]),
        "Unit time in cgs (U_t)": _scalar(units["time_cgs"]),
        "Unit current in cgs (U_I)": _scalar(1.0),
        "Unit temperature in cgs (U_T)": _scalar(1.0),
    }


def dataset_attrs(field: str, dim: int, units: dict) -> dict:
    """Unit attributes of one dataset, as SWIFT writes them."""
    m, length, t = exponents(field, dim)
    factor = units["mass_cgs"] ** m * units["length_cgs"] ** length * units["time_cgs"] ** t
    parts = [f"{sym}^{e:g}" for sym, e in (("U_M", m), ("U_L", length), ("U_t", t)) if e]
    return {
        "U_M exponent": _scalar(m, np.float32),
        "U_L exponent": _scalar(length, np.float32),
        "U_t exponent": _scalar(t, np.float32),
        "U_I exponent": _scalar(0.0, np.float32),
        "U_T exponent": _scalar(0.0, np.float32),
        "a-scale exponent": _scalar(0.0, np.float32),
        "h-scale exponent": _scalar(0.0, np.float32),
        "Conversion factor to CGS (not including cosmological corrections)": _scalar(factor),
        "Conversion factor to physical CGS (including cosmological corrections)": _scalar(factor),
        "Expression for physical CGS units": _bytes(
            " ".join(parts) + " [ cgs ]" if parts else "[ - ]"
        ),
        "Description": _bytes(DATASETS[field][1]),
        "Value stored as physical": _scalar(1, np.int32),
        "Property can be converted to comoving": _scalar(0, np.int32),
    }


def write_snapshot(
    path: str | Path,
    sim,
    *,
    params: dict | None = None,
    params_toml: str = "",
    units: dict | None = None,
    precision: str = "double",
) -> Path:
    """Write the state of ``sim`` (a :class:`sphkit.Simulation`) to ``path`` in SWIFT's layout,
    atomically (a temporary file renamed onto ``path`` when complete).

    ``params`` (nested dict of the run's parameters) go into ``Parameters`` as SWIFT's
    ``Section:key`` strings and, with ``params_toml``, into ``/sphkit``; ``units`` (keys
    ``length_cgs``, ``mass_cgs``, ``time_cgs``) default to 1. ``precision="single"`` writes the
    floating-point fields but ``Coordinates`` as float32.
    """
    from .. import __version__
    from ..kernels import Kernel

    if precision not in ("double", "single"):
        raise ValueError(f"precision: must be 'double' or 'single', got {precision!r}")
    units = _code_units(units)
    params = params or {}
    dim, n = sim.dim, sim.n
    gamma = Kernel(sim.kernel, dim).gamma
    real = np.float32 if precision == "single" else np.float64
    slots = sim._core.caller_slots()
    periodic = sim.boxsize is not None
    lo = hi = 0.0
    if not periodic and n > 1:
        pos = sim._core.field("pos", slots)
        lo, hi = pos.min(axis=0), pos.max(axis=0)
    box = _box(dim, sim.boxsize, lo, hi, n)

    def gather(field: str) -> np.ndarray:
        # rows in the caller's order; positions as the core holds them (relative to the box
        # corner); vectors padded to (n, 3); h / gamma
        if field == "ids":
            return sim.ids
        if field == "dt":
            return np.full(n, sim.dt)
        return sim._core.field(field, slots, width=3, h_scale=1.0 / gamma)

    # the next field is gathered (in Rust, without the GIL) while h5py writes this one
    with (
        atomic_path(path) as tmp,
        h5py.File(tmp, "w") as f,
        concurrent.futures.ThreadPoolExecutor(1) as pool,
    ):
        pending = [
            (field, name, pool.submit(gather, field)) for field, (name, _) in DATASETS.items()
        ]
        _write_metadata(f, sim, params, units, box, periodic, gamma)
        g = f["sphkit"]
        g.attrs["Version"] = _bytes(__version__)
        g.attrs["Layout version"] = _scalar(LAYOUT_VERSION, np.int32)
        g.attrs["Parameters"] = _bytes(params_toml)
        part = f.create_group("PartType0")
        for field, name, future in pending:
            data = future.result()
            if field == "ids":
                data = np.asarray(data, dtype=np.int64)
            elif field == "neighbours":
                data = data.view(np.int32) if data.dtype == np.uint32 else data
            elif field != "pos":
                data = np.asarray(data, dtype=real)
            ds = part.create_dataset(name, data=data)
            _set_attrs(ds, dataset_attrs(field, dim, units))
        part.attrs["NumberOfParticles"] = _scalar(n, np.int64)
    return Path(path)


def part_path(path: str | Path, rank: int) -> Path:
    """The part of rank ``rank`` of the distributed snapshot ``path``: ``NAME.RANK.hdf5`` beside
    ``NAME.hdf5``, as SWIFT names the parts of its distributed snapshots."""
    path = Path(path)
    return path.with_name(f"{path.stem}.{rank}{path.suffix}")


def write_snapshot_parts(
    path: str | Path,
    sim,
    comm,
    *,
    params: dict | None = None,
    params_toml: str = "",
    units: dict | None = None,
    precision: str = "double",
) -> Path:
    """Write a decomposed simulation (:class:`sphkit.mpi.Simulation`) as a distributed snapshot
    (collective): each rank writes its own particles to :func:`part_path` (a snapshot of its
    own, in the order of their ids), then rank 0 writes ``path``, whose ``PartType0`` datasets
    are HDF5 virtual datasets over the parts (rank 0's rows first), with the header of the
    whole run (``Virtual = 1``). swiftsimio, yt, pynbody, h5py and :func:`sphkit.load` open
    ``path`` as a plain snapshot; rows are in rank order, not caller order (``ParticleIDs``
    says which is which). The parts are found beside ``path``, wherever it is moved with
    them. Every file is written atomically, the parts before ``path``."""
    from .. import __version__
    from ..kernels import Kernel

    path = Path(path)
    local = sim.local_view()
    mine = part_path(path, comm.rank)
    write_snapshot(
        mine, local, params=params, params_toml=params_toml, units=units, precision=precision
    )
    pos = sim.f["pos"]
    lo = pos.min(axis=0) if len(pos) else np.full(sim.dim, np.inf)
    hi = pos.max(axis=0) if len(pos) else np.full(sim.dim, -np.inf)
    # (collective: once it returns, every rank has written its part)
    gathered = comm.allgather((local.n, lo, hi))
    if comm.rank == 0:
        units = _code_units(units)
        periodic = sim.boxsize is not None
        counts = [c for c, _, _ in gathered]
        lo = np.min([e for _, e, _ in gathered], axis=0)
        hi = np.max([e for _, _, e in gathered], axis=0)
        box = _box(sim.dim, sim.boxsize, lo, hi, sum(counts))
        gamma = Kernel(sim.kernel, sim.dim).gamma
        whole = _Whole(sim, sum(counts))
        with atomic_path(path) as tmp, h5py.File(tmp, "w") as f, h5py.File(mine) as first:
            _write_metadata(f, whole, params or {}, units, box, periodic, gamma)
            f["Header"].attrs["Virtual"] = _scalar(1, np.int32)
            g = f["sphkit"]
            g.attrs["Version"] = _bytes(__version__)
            g.attrs["Layout version"] = _scalar(LAYOUT_VERSION, np.int32)
            g.attrs["Parameters"] = _bytes(params_toml)
            g.attrs["Parts"] = _scalar(comm.size, np.int32)
            part = f.create_group("PartType0")
            for field, (name, _) in DATASETS.items():
                proto = first["PartType0"][name]
                tail = proto.shape[1:]
                layout = h5py.VirtualLayout(shape=(whole.n, *tail), dtype=proto.dtype)
                start = 0
                for rank, count in enumerate(counts):
                    source = h5py.VirtualSource(
                        part_path(path, rank).name,
                        f"PartType0/{name}",
                        shape=(count, *tail),
                        dtype=proto.dtype,
                    )
                    layout[start : start + count] = source
                    start += count
                ds = part.create_virtual_dataset(name, layout)
                _set_attrs(ds, dataset_attrs(field, sim.dim, units))
            part.attrs["NumberOfParticles"] = _scalar(whole.n, np.int64)
    comm.Barrier()  # the snapshot is complete before any rank goes on
    return path


def _code_units(units: dict | None) -> dict:
    """The code units in cgs, 1 where not given."""
    return {"length_cgs": 1.0, "mass_cgs": 1.0, "time_cgs": 1.0, **(units or {})}


def _box(dim: int, boxsize, lo, hi, n: int) -> np.ndarray:
    """``Header/BoxSize``: the periodic box, or the particles' extent ``hi - lo`` (1 for fewer
    than two particles), padded to 3 components."""
    box = np.zeros(3)
    box[:dim] = boxsize if boxsize is not None else (np.asarray(hi) - lo if n > 1 else 1.0)
    return box


class _Whole:
    """What the header of a distributed snapshot says of the whole run."""

    def __init__(self, sim, n: int):
        self.n, self.dim, self.time, self.steps = n, sim.dim, sim.time, sim.steps
        self.scheme, self.kernel = sim.scheme, sim.kernel
        self.origin, self.boxsize = sim.origin, sim.boxsize


def _set_attrs(obj, attrs: dict) -> None:
    """Attributes through h5py's low-level API (half the time of ``obj.attrs[...] = ...``,
    which matters for 16 datasets of 13 attributes in every snapshot)."""
    for key, value in attrs.items():
        value = np.asarray(value)
        if value.dtype.kind == "S":
            tid = h5py.h5t.C_S1.copy()
            tid.set_size(max(value.itemsize, 1))
        else:
            tid = h5py.h5t.py_create(value.dtype, logical=True)
        space = (
            h5py.h5s.create_simple(value.shape) if value.shape else h5py.h5s.create(h5py.h5s.SCALAR)
        )
        h5py.h5a.create(obj.id, key.encode(), tid, space).write(np.ascontiguousarray(value))


def _write_metadata(f, sim, params, units, box, periodic, gamma) -> None:
    counts = np.zeros(N_TYPES, dtype=np.int64)
    counts[0] = sim.n
    header = f.create_group("Header")
    for key, value in {
        "BoxSize": box,
        "Code": _bytes("SWIFT"),
        "Dimension": _scalar(sim.dim, np.int32),
        "Time": _scalar(sim.time),
        "Redshift": _scalar(0.0),
        "Scale-factor": _scalar(1.0),
        "NumPart_ThisFile": counts,
        "NumPart_Total": (counts & 0xFFFFFFFF).astype(np.uint32),
        "NumPart_Total_HighWord": (counts >> 32).astype(np.uint32),
        "MassTable": np.zeros(N_TYPES),
        "NumFilesPerSnapshot": _scalar(1, np.int32),
        "ThisFile": _scalar(0, np.int32),
        "Flag_Entropy_ICs": _scalar(0, np.int32),
        "OutputType": _bytes("FullVolume"),
        "Virtual": _scalar(0, np.int32),
        "RunName": _bytes("sphkit"),
        "Step": _scalar(sim.steps, np.int64),
    }.items():
        header.attrs[key] = value
    code = f.create_group("Code")
    code.attrs["Code"] = _bytes("SWIFT")
    code.attrs["Written by"] = _bytes("sphkit (SWIFT layout)")
    for group in ("Units", "InternalCodeUnits"):
        g = f.create_group(group)
        for key, value in units_attrs(units).items():
            g.attrs[key] = value
    cosmo = f.create_group("Cosmology")
    cosmo.attrs["Cosmological run"] = _scalar(0, np.int32)
    cosmo.attrs["Scale-factor"] = _scalar(1.0)
    cosmo.attrs["Redshift"] = _scalar(0.0)
    policy = f.create_group("Policy")
    for key, value in {
        "cosmological integration": 0,
        "hydrodynamics": 1,
        "self-gravity": 0,
        "external potential": 0,
    }.items():
        policy.attrs[key] = _scalar(value, np.int32)
    par = f.create_group("Parameters")
    par.attrs["InitialConditions:periodic"] = _bytes(str(int(periodic)))
    for section, values in sorted(params.items()):
        if section.startswith("_") or not isinstance(values, dict):
            continue
        for key, value in sorted(values.items()):
            par.attrs[f"{section}:{key}"] = _bytes(_param_text(value))
    hydro = f.create_group("HydroScheme")
    scheme = sim.scheme
    for key, value in {
        "Scheme": (
            "sphkit pressure-energy SPH with grad-h terms (Hopkins 2013)"
            if scheme.get("formulation") == "pressure_energy"
            else "sphkit density-energy SPH with grad-h terms (Price 2012)"
        ),
        "Kernel function": sim.kernel,
        "Kernel gamma": gamma,
        "Smoothing length convention": "SmoothingLengths = support radius / Kernel gamma",
        "Kernel eta": scheme["eta"],
        "Adiabatic index": scheme["gamma"],
        "Dimension": sim.dim,
        "CFL parameter": scheme["courant"],
        "Alpha viscosity (max)": scheme["alpha_max"],
        "Alpha viscosity (min)": scheme["alpha_min"],
        "Viscosity switch": str(scheme["switch"]),
        "Beta viscosity": scheme["beta"],
        "Conductivity alpha": scheme["alpha_u"],
        "Smoothing length tolerance": scheme["h_tol"],
    }.items():
        if isinstance(value, str):
            hydro.attrs[key] = _bytes(value)
        else:
            hydro.attrs[key] = _scalar(value, np.int32 if isinstance(value, int) else np.float64)
    f.create_group("SubgridScheme")
    ours = f.create_group("sphkit")
    ours.attrs["Kernel"] = _bytes(sim.kernel)
    ours.attrs["Kernel gamma"] = _scalar(gamma)
    ours.attrs["Origin"] = np.asarray(sim.origin, dtype=np.float64)
    ours.attrs["Periodic"] = _scalar(int(periodic), np.int32)
    ours.attrs["BoxSize"] = np.asarray(sim.boxsize if periodic else box[: sim.dim], dtype=float)
    ours.attrs["Steps"] = _scalar(sim.steps, np.int64)


def _param_text(value) -> str:
    if isinstance(value, bool):
        return str(int(value))
    if isinstance(value, list):
        return ", ".join(_param_text(v) for v in value)
    return repr(value) if isinstance(value, float) else str(value)
