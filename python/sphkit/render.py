"""Images of SPH data: column densities, slices, projected means and the SPH interpolant at
arbitrary points, computed in Rust with the particles' own kernel.

Conventions: ``h`` is the kernel's support radius (SWIFT's ``H``, twice Phantom's and pynbody's
``h``); an image is indexed ``[iy, ix]`` with pixel centres at ``x0 + (i + 0.5) dx``; its axes
are the two axes other than ``axis`` in increasing order (axis 2: x, y; 1: x, z; 0: y, z).

Every function takes either arrays ``(pos, mass, h)`` or a loaded snapshot
(:func:`sphkit.load`) or a :class:`sphkit.Simulation`, from which it takes the positions, masses,
smoothing lengths, kernel and periodic box. Results do not depend on the number of threads.

Exactness: the kernel's line-of-sight integral is tabulated (and, for the centre samples of
large particles, fitted by polynomials) to a few 1e-6 of its peak; a particle
whose support spans fewer than 4 pixels gives each pixel the integral of its column over the
pixel's area (so the image holds its mass to round-off, however small ``h``), larger particles
are sampled at the pixel centres and rescaled to their mass.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from . import _core
from ._validate import as_boxsize, as_points, as_workers, per_particle
from .kernels import check_kernel_name

__all__ = ["interpolate_at", "projected_mean", "projection", "region_of", "slice"]

AXES = {0: (1, 2), 1: (0, 2), 2: (0, 1)}
AXIS_NAMES = "xyz"


@dataclass
class Particles:
    """What an image needs of a particle set."""

    pos: np.ndarray
    mass: np.ndarray
    h: np.ndarray
    kernel: str
    boxsize: list | None
    origin: np.ndarray
    fields: dict
    time: float | None = None

    @property
    def dim(self) -> int:
        return self.pos.shape[1]


def particles_of(data, mass=None, h=None, *, kernel=None, boxsize=None) -> Particles:
    """Particles from arrays, a :class:`sphkit.io.Snapshot` or a :class:`sphkit.Simulation`
    (or a :class:`Particles` already read, returned as it is)."""
    if isinstance(data, Particles) and mass is h is kernel is boxsize is None:
        return data
    fields = _fields_of(data)
    if fields is None:
        pos = as_points(data, "pos")
        n, dim = pos.shape
        if mass is None or h is None:
            raise ValueError("mass, h: are required with array positions")
        kernel = "cubic_spline" if kernel is None else kernel
        box = as_boxsize(boxsize, dim)
        return Particles(
            pos,
            per_particle(mass, n, "mass", allow_zero=True),
            per_particle(h, n, "h"),
            check_kernel_name(kernel),
            box,
            np.zeros(dim),
            {},
        )
    pos = as_points(fields["pos"], "pos")
    n, dim = pos.shape
    if "h" not in fields:
        raise ValueError("data: has no smoothing lengths (field h)")
    own = getattr(data, "kernel", None)
    kernel = kernel or own or "cubic_spline"
    check_kernel_name(kernel)
    box = getattr(data, "boxsize", None) if boxsize is None else boxsize
    return Particles(
        pos,
        per_particle(fields["mass"] if mass is None else mass, n, "mass", allow_zero=True),
        per_particle(fields["h"] if h is None else h, n, "h"),
        kernel,
        as_boxsize(box, dim),
        np.asarray(getattr(data, "origin", np.zeros(dim)), dtype=float).reshape(dim),
        fields,
        float(data.time) if hasattr(data, "time") else None,
    )


def _fields_of(data) -> dict | None:
    if isinstance(data, Particles):
        return data.fields
    if isinstance(getattr(data, "fields", None), dict):  # a Snapshot
        return data.fields
    if callable(getattr(data, "fields", None)) and hasattr(data, "kernel"):  # a Simulation
        return data.fields()
    return None


def _axis(axis, dim: int) -> int:
    if dim == 2:
        if axis not in (2, None):
            raise ValueError(f"axis: 2D data are imaged in their own plane (axis 2), got {axis}")
        return 2
    if axis not in (0, 1, 2):
        raise ValueError(f"axis: must be 0, 1 or 2, got {axis!r}")
    return int(axis)


def region_of(p: Particles, axis: int = 2) -> tuple[float, float, float, float]:
    """The default region of an image: the periodic box, or else the particles' extent."""
    ix, iy = AXES[_axis(axis, p.dim)]
    if p.boxsize is not None:
        lo = p.origin
        return (lo[ix], lo[ix] + p.boxsize[ix], lo[iy], lo[iy] + p.boxsize[iy])
    out = []
    for a in (ix, iy):
        lo, hi = float(p.pos[:, a].min()), float(p.pos[:, a].max())
        if hi <= lo:
            pad = float(p.h.max())
            lo, hi = lo - pad, hi + pad
        out += [lo, hi]
    return tuple(out)


def _region(region, p: Particles, axis: int) -> list[float]:
    if region is None:
        return [float(v) for v in region_of(p, axis)]
    r = np.asarray(region, dtype=float).reshape(-1)
    if r.shape != (4,) or not np.isfinite(r).all() or not (r[1] > r[0] and r[3] > r[2]):
        raise ValueError(f"region: must be (x0, x1, y0, y1) with x0 < x1 and y0 < y1, got {region}")
    return r.tolist()


def _resolution(resolution) -> tuple[int, int]:
    res = np.asarray(resolution).reshape(-1)
    if res.size == 1:
        res = np.repeat(res, 2)
    if res.size != 2 or res.dtype.kind not in "iu" or (res < 1).any():
        raise ValueError(f"resolution: must be a pixel count >= 1 or (nx, ny), got {resolution!r}")
    return int(res[0]), int(res[1])


def _weights(weights, p: Particles, name: str = "weights") -> np.ndarray:
    if weights is None:
        return p.mass
    if isinstance(weights, str):
        weights = named(p, weights, name) * p.mass
    w = np.ascontiguousarray(np.asarray(weights, dtype=np.float64))
    if w.shape != (len(p.pos),) or not np.isfinite(w).all():
        raise ValueError(f"{name}: must be finite with shape ({len(p.pos)},), got {w.shape}")
    return w


def projection(
    pos,
    mass=None,
    h=None,
    *,
    region=None,
    resolution=512,
    axis: int = 2,
    boxsize=None,
    kernel: str | None = None,
    weights=None,
    workers=None,
) -> np.ndarray:
    """Column density (mass per area) along ``axis`` on a pixel grid, indexed ``[iy, ix]``.

    ``region = (x0, x1, y0, y1)`` in the two image axes (default: the periodic box, or else the
    particles' extent); ``resolution`` is a pixel count per axis or ``(nx, ny)``; ``weights``
    replaces the mass by any per-particle quantity (e.g. ``mass * T``, or a field name of the
    data, which is multiplied by the mass). For 2D data the image is the SPH surface density.
    Periodic boxes wrap.

    >>> import numpy as np, sphkit
    >>> img = sphkit.render.projection([[0.5, 0.5, 0.5]], [1.0], [0.1],
    ...                                region=(0, 1, 0, 1), resolution=64)
    >>> round(float(img.sum()) / 64**2, 12)  # mass per area times the area
    1.0
    """
    p = particles_of(pos, mass, h, kernel=kernel, boxsize=boxsize)
    axis = _axis(axis, p.dim)
    reg = _region(region, p, axis)
    nx, ny = _resolution(resolution)
    img = _core.render_projection(
        p.pos,
        p.h,
        _weights(weights, p),
        axis,
        reg,
        nx,
        ny,
        p.kernel,
        p.boxsize,
        as_workers(workers),
    )
    return img.reshape(ny, nx)


def projected_mean(data, values, mass=None, h=None, **kwargs) -> np.ndarray:
    """Mass-weighted projected mean of ``values`` (an array or a field name of ``data``):
    ``projection(weights=mass * values) / projection(mass)``, NaN where no mass is projected.
    Takes the keywords of :func:`projection`."""
    p = particles_of(
        data, mass, h, kernel=kwargs.pop("kernel", None), boxsize=kwargs.pop("boxsize", None)
    )
    v = _values(values, p)
    top = projection(
        p.pos, p.mass, p.h, kernel=p.kernel, boxsize=p.boxsize, weights=p.mass * v, **kwargs
    )
    bottom = projection(p.pos, p.mass, p.h, kernel=p.kernel, boxsize=p.boxsize, **kwargs)
    return _ratio(top, bottom)


def _ratio(top: np.ndarray, bottom: np.ndarray) -> np.ndarray:
    """``top / bottom`` where ``bottom > 0``, NaN elsewhere."""
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(bottom > 0, top / np.where(bottom > 0, bottom, 1.0), np.nan)


def named(p: Particles, values, name: str):
    """``values``, or the data's field of that name when it is a string."""
    if not isinstance(values, str):
        return values
    if values not in p.fields:
        raise ValueError(f"{name}: unknown field {values!r}; have {', '.join(sorted(p.fields))}")
    return p.fields[values]


def slice(
    pos,
    mass=None,
    h=None,
    *,
    z=None,
    values=None,
    rho=None,
    normalise: bool = False,
    region=None,
    resolution=512,
    axis: int = 2,
    boxsize=None,
    kernel: str | None = None,
    workers=None,
) -> np.ndarray:
    """The SPH interpolant on the plane ``x[axis] = z`` (3D data), indexed ``[iy, ix]``.

    Without ``values`` it is the density ``sum_j m_j W(|x - x_j|, h_j)``; with ``values`` (an
    array or a field name of the data) the field ``sum_j m_j / rho_j A_j W``, divided by
    ``sum_j m_j / rho_j W`` when ``normalise``. ``rho`` defaults to the data's densities or to
    :func:`sphkit.density` with the same ``h``. ``z`` defaults to the middle of the box (or of the
    particles' extent) along ``axis``.
    """
    p = particles_of(pos, mass, h, kernel=kernel, boxsize=boxsize)
    if p.dim != 3:
        raise ValueError(f"pos: slices need 3D data, got {p.dim}D (use projection for 2D data)")
    axis = _axis(axis, 3)
    reg = _region(region, p, axis)
    nx, ny = _resolution(resolution)
    if z is None:
        if p.boxsize is not None:
            z = p.origin[axis] + 0.5 * p.boxsize[axis]
        else:
            z = 0.5 * (p.pos[:, axis].min() + p.pos[:, axis].max())
    z = float(z)
    if not np.isfinite(z):
        raise ValueError(f"z: must be finite, got {z}")

    def plane(w):
        out = _core.render_slice(
            p.pos, p.h, w, axis, z, reg, nx, ny, p.kernel, p.boxsize, as_workers(workers)
        )
        return out.reshape(ny, nx)

    if values is None:
        if normalise:
            raise ValueError("normalise: needs values")
        return plane(p.mass)
    a = _values(values, p)
    vol = p.mass / _rho(rho, p, workers)
    top = plane(vol * a)
    if not normalise:
        return top
    return _ratio(top, plane(vol))


def _values(values, p: Particles) -> np.ndarray:
    v = np.ascontiguousarray(np.asarray(named(p, values, "values"), dtype=np.float64))
    if v.shape != (len(p.pos),) or not np.isfinite(v).all():
        raise ValueError(f"values: must be finite with shape ({len(p.pos)},), got {v.shape}")
    return v


def _rho(rho, p: Particles, workers) -> np.ndarray:
    if rho is None and "rho" in p.fields:
        rho = p.fields["rho"]
    if rho is None:
        from .sph import density

        pos = p.pos - p.origin
        return density(pos, p.mass, h=p.h, kernel=p.kernel, boxsize=p.boxsize, workers=workers)
    return per_particle(rho, len(p.pos), "rho")


def interpolate_at(
    data,
    field,
    at,
    mass=None,
    h=None,
    *,
    rho=None,
    normalise: bool = False,
    boxsize=None,
    kernel: str | None = None,
    workers=None,
) -> np.ndarray:
    """The SPH interpolant of ``field`` at arbitrary points ``at`` (shape (m, dim)):
    ``A(x) = sum_j m_j / rho_j A_j W(|x - x_j|, h_j)`` over the particles whose support reaches
    x (divided by ``sum_j m_j / rho_j W`` when ``normalise``). ``field`` is an (n,) or (n, c)
    array, a field name of the data, or ``"rho"`` for the density ``sum_j m_j W``. The result has
    shape (m,) or (m, c)."""
    p = particles_of(data, mass, h, kernel=kernel, boxsize=boxsize)
    q = as_points(at, "at", dim=p.dim) - p.origin
    pos = p.pos - p.origin
    if isinstance(field, str) and field == "rho" and rho is None:
        cols, vector = p.mass[:, None], False
        if normalise:
            raise ValueError("normalise: does not apply to the density")
    else:
        f = np.asarray(named(p, field, "field"), dtype=float)
        vector = f.ndim == 2
        f = f.reshape(len(pos), -1) if f.ndim in (1, 2) and len(f) == len(pos) else None
        if f is None or not np.isfinite(f).all():
            raise ValueError(f"field: must be finite with shape ({len(pos)},) or ({len(pos)}, c)")
        vol = p.mass / _rho(rho, p, workers)
        cols = vol[:, None] * f
        if normalise:
            cols = np.concatenate([cols, vol[:, None]], axis=1)
    out = _core.interpolate_at(
        pos,
        p.h,
        np.ascontiguousarray(cols),
        np.ascontiguousarray(q),
        p.kernel,
        p.boxsize,
        as_workers(workers),
    ).reshape(len(q), -1)
    if normalise:
        with np.errstate(invalid="ignore", divide="ignore"):
            out = out[:, :-1] / out[:, -1:]
    return out if vector else out[:, 0]
