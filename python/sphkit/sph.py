"""SPH estimates: smoothing lengths, density, interpolation, gradients, divergence and curl.

Conventions (see :mod:`sphkit.kernels`): ``h`` is the kernel's support radius; sums gather over
the neighbours inside particle i's own support, ``W_ij = W(|x_i - x_j|, h_i)``, and
``grad_i W_ij = dW/dr (x_i - x_j) / r``. Every function takes ``boxsize`` for periodic boxes
(scipy's semantics: particles in ``[0, L)``) and ``workers`` for threads (-1 or None = all).
Consecutive calls on the same positions share one kd-tree (see :func:`drop_cached_tree`).
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass

import numpy as np

from . import _core
from ._validate import as_boxsize, as_points, as_positive_int, as_workers, per_particle
from .kernels import Kernel, check_kernel_name

#: Default ``eta`` (``h = eta (m / rho)^(1/d)``, h the support radius) per kernel, and the
#: neighbour number ``N = V_d eta^d`` it implies in 3D.
DEFAULT_ETA = {
    "cubic_spline": 2.4,  # 58 neighbours (Phantom's hfact = 1.2 with support 2h)
    "top_hat": 2.4,  # 58
    "wendland_c2": 2.4,  # 58
    "wendland_c4": 2.8,  # 92
    "wendland_c6": 3.0,  # 113
    "quintic": 3.0,  # 113 (Phantom's hfact = 1.0 with support 3h)
    "gaussian": 1.0,  # h is the width; 113 inside the 3h truncation
}


def drop_cached_tree() -> None:
    """Free the kd-tree kept from the last call of this module's functions.

    Every function here builds a kd-tree of ``pos``; the last one is kept, and the next call
    whose positions are bit for bit the same (same order, same ``boxsize``) uses it instead of
    building another: ``h = smoothing_length(pos, k=32)`` then ``density(pos, m, h=h)`` builds
    one tree. Every coordinate is compared, so a changed array is never answered from a stale
    tree, and the results are those of a fresh tree bit for bit. The kept tree holds about 60
    bytes per particle in 3D (60 MB for 1e6); this frees it.
    """
    _core.drop_cached_tree()


def neighbour_number(eta: float, dim: int) -> float:
    """Particles inside the support of radius ``h = eta (m/rho)^(1/d)``: ``V_d eta^d``."""
    return [2.0, np.pi, 4.0 / 3.0 * np.pi][dim - 1] * eta**dim


@dataclass(frozen=True)
class SmoothingLengths:
    """Result of the h-rho iteration (caller's particle order)."""

    h: np.ndarray
    """Smoothing lengths (support radii)."""
    rho: np.ndarray
    """Densities at those h."""
    omega: np.ndarray
    """Grad-h terms ``Omega = 1 + h / (d rho) drho/dh``."""
    neighbours: np.ndarray
    """Particles inside each support, the particle itself included."""
    failed: np.ndarray
    """Indices of the particles that did not converge."""


def _mass(mass, n: int) -> np.ndarray:
    if mass is None:
        raise ValueError("mass: is required")
    return per_particle(mass, n, "mass", scalar_as_one=True)


def _per_particle(values, n: int, name: str) -> np.ndarray | None:
    return None if values is None else per_particle(values, n, name)


def _check_k(k, n: int) -> int:
    k = as_positive_int(k, "k")
    if k > n:
        raise ValueError(f"k: must be between 1 and the number of particles ({n}), got {k}")
    return k


def smoothing_length(
    pos,
    k: int = 32,
    *,
    mass=None,
    eta: float | None = None,
    kernel: str = "cubic_spline",
    boxsize=None,
    h0=None,
    tol: float = 1e-10,
    max_iter: int = 100,
    on_fail: str = "raise",
    full_output: bool = False,
    workers=None,
):
    """Smoothing lengths (support radii) of particles at ``pos``.

    Without ``mass``: the lecture notes' rule, ``h_i`` = distance to the ``k``-th nearest
    particle with i itself counted (as ``cKDTree.query`` on its own points counts it).

    With ``mass``: the h-rho iteration of modern codes, ``h_i = eta (m_i / rho_i)^(1/d)``,
    solved per particle by Newton-Raphson with a bisection fallback to relative tolerance
    ``tol``; ``eta`` defaults to :data:`DEFAULT_ETA` for the kernel, which implies
    ``N = V_d eta^d`` neighbours (:func:`neighbour_number`; 57.9 in 3D for eta = 2.4). Particles
    that do not converge raise :class:`sphkit.SmoothingLengthNotConverged` naming how many and
    which (``on_fail="warn"`` warns instead). ``full_output=True`` returns a
    :class:`SmoothingLengths` with ``rho``, ``omega`` (grad-h terms) and neighbour counts.
    """
    pos = as_points(pos, "pos")
    n, dim = pos.shape
    box = as_boxsize(boxsize, dim)
    w = as_workers(workers)
    if mass is None:
        if eta is not None or h0 is not None:
            raise ValueError("mass: is required by the h-rho iteration (eta or h0 given)")
        return _core.smoothing_length_knn(pos, _check_k(k, n), box, w)
    check_kernel_name(kernel)
    if on_fail not in ("raise", "warn"):
        raise ValueError(f"on_fail: must be 'raise' or 'warn', got {on_fail!r}")
    eta = DEFAULT_ETA[kernel] if eta is None else float(eta)
    h, rho, omega, ngb, failed = _core.smoothing_length_iterate(
        pos,
        _mass(mass, n),
        kernel,
        eta,
        float(tol),
        as_positive_int(max_iter, "max_iter"),
        _per_particle(h0, n, "h0"),
        box,
        w,
    )
    if len(failed):
        msg = (
            f"the h-rho iteration did not converge for {len(failed)} of {n} particles "
            f"(tolerance {tol}, {max_iter} iterations); first indices: {failed[:10].tolist()}"
        )
        if on_fail == "raise":
            raise _core.SmoothingLengthNotConverged(msg)
        warnings.warn(msg, RuntimeWarning, stacklevel=2)
    if full_output:
        return SmoothingLengths(h, rho, omega, ngb.astype(np.int64), failed.astype(np.int64))
    return h


def density(
    pos,
    mass,
    h=None,
    kernel: str = "cubic_spline",
    k: int = 32,
    boxsize=None,
    *,
    return_h: bool = False,
    workers=None,
):
    """SPH density ``rho_i = sum_j m_j W(|x_i - x_j|, h_i)``, particle i included.

    ``mass`` is a scalar or one per particle; ``h`` (support radii) is computed by the kNN rule
    with ``k`` neighbours when not given. ``return_h=True`` returns ``(rho, h)``.
    """
    pos = as_points(pos, "pos")
    n, dim = pos.shape
    check_kernel_name(kernel)
    h = _per_particle(h, n, "h")
    k = _check_k(k, n) if h is None else 1
    rho, h_used = _core.density(
        pos, _mass(mass, n), h, kernel, k, as_boxsize(boxsize, dim), as_workers(workers)
    )
    return (rho, h_used) if return_h else rho


def _field(field, n: int):
    """(n,) or (n, c) float64 field -> (contiguous (n, c) array, whether it was a vector)."""
    f = np.asarray(field)
    if f.dtype.kind not in "biuf":
        raise TypeError(f"field: must be a real numeric array, got dtype {f.dtype}")
    f = f.astype(np.float64, copy=False)
    vector = f.ndim == 2
    if f.ndim == 1:
        f = f[:, None]
    if f.ndim != 2 or f.shape[0] != n or f.shape[1] == 0:
        raise ValueError(f"field: must have shape ({n},) or ({n}, c), got shape {np.shape(field)}")
    if not np.isfinite(f).all():
        raise ValueError("field: must be finite")
    return np.ascontiguousarray(f), vector


def _estimate(pos, mass, field, h, rho, kernel, k, boxsize, what, workers):
    pos = as_points(pos, "pos")
    n, dim = pos.shape
    check_kernel_name(kernel)
    f, vector = _field(field, n)
    h = _per_particle(h, n, "h")
    k = _check_k(k, n) if h is None else 1
    out = _core.estimate(
        pos,
        _mass(mass, n),
        f,
        h,
        k,
        _per_particle(rho, n, "rho"),
        kernel,
        what,
        as_boxsize(boxsize, dim),
        as_workers(workers),
    )
    c = f.shape[1]
    if what == "interpolate":
        out = out.reshape(n, c)
        return out if vector else out[:, 0]
    out = out.reshape(n, c, dim)
    return out if vector else out[:, 0, :]


def interpolate(
    pos,
    mass=None,
    field=None,
    h=None,
    rho=None,
    kernel=None,
    k=32,
    boxsize=None,
    *,
    at=None,
    normalise: bool = False,
    workers=None,
):
    """SPH interpolant ``A_i = sum_j m_j / rho_j A_j W_ij`` of a field at the particles, or at
    arbitrary points ``at`` (shape (m, dim)).

    ``field`` has shape (n,) or (n, c); ``rho`` is computed with the same ``h`` when not given.
    ``pos`` may be a loaded snapshot (:func:`sphkit.load`) or a :class:`sphkit.Simulation`:
    then ``interpolate(snap, "u", at=points)`` takes positions, masses, ``h``, densities,
    kernel and box from it, and ``field`` may name one of its fields.

    At the particles the sum gathers with ``W(r, h_i)``; at other points (which have no h of
    their own) it scatters with each particle's ``W(r, h_j)``, divided by
    ``sum_j m_j / rho_j W(r, h_j)`` when ``normalise``
    (see :func:`sphkit.render.interpolate_at`).
    """
    from .render import _fields_of, interpolate_at, named, particles_of

    data = _fields_of(pos) is not None
    if data and field is None:
        field, mass = mass, None
    if at is not None:
        return interpolate_at(
            pos,
            field,
            at,
            mass,
            h,
            rho=rho,
            normalise=normalise,
            boxsize=boxsize,
            kernel=kernel,
            workers=workers,
        )
    if normalise:
        raise ValueError("normalise: applies to interpolation at points (at=...)")
    if data:
        p = particles_of(pos, mass, h, kernel=kernel, boxsize=boxsize)
        field = named(p, field, "field")
        rho = p.fields.get("rho") if rho is None else rho
        return _estimate(
            p.pos - p.origin,
            p.mass,
            field,
            p.h,
            rho,
            p.kernel,
            k,
            p.boxsize,
            "interpolate",
            workers,
        )
    kernel = "cubic_spline" if kernel is None else kernel
    return _estimate(pos, mass, field, h, rho, kernel, k, boxsize, "interpolate", workers)


GRADIENT_FORMS = ("difference", "standard", "corrected")


def gradient(
    pos,
    mass,
    field,
    h=None,
    rho=None,
    kernel="cubic_spline",
    k=32,
    boxsize=None,
    *,
    form: str = "difference",
    workers=None,
):
    """SPH gradient of a scalar (n,) or vector (n, c) field: shape (n, dim) or (n, c, dim).

    ``form``:
      - ``"standard"``: ``sum_j m_j / rho_j A_j grad_i W_ij`` (the lecture notes' form);
      - ``"difference"``: ``sum_j m_j / rho_j (A_j - A_i) grad_i W_ij``, exact for constants;
      - ``"corrected"``: the difference form with the linear-exact matrix correction
        (Price 2012 Sec. 2.4; Bonet & Lok 1999), exact for linear fields.
    """
    if form not in GRADIENT_FORMS:
        raise ValueError(f"form: must be one of {', '.join(GRADIENT_FORMS)}, got {form!r}")
    _check_gradient_kernel(kernel)
    return _estimate(pos, mass, field, h, rho, kernel, k, boxsize, form, workers)


def _check_gradient_kernel(kernel):
    check_kernel_name(kernel)
    if not Kernel(kernel, 1).has_gradient:
        raise ValueError(
            f"kernel: {kernel} has zero gradient everywhere inside its support and cannot "
            "estimate gradients; use e.g. cubic_spline"
        )


def divergence(
    pos,
    mass,
    vel,
    h=None,
    rho=None,
    kernel="cubic_spline",
    k=32,
    boxsize=None,
    *,
    form: str = "difference",
    workers=None,
):
    """Divergence of a vector field ``vel`` (n, dim): the trace of its SPH gradient."""
    g = _vector_gradient(pos, mass, vel, h, rho, kernel, k, boxsize, form, workers)
    return np.trace(g, axis1=1, axis2=2)


def curl(
    pos,
    mass,
    vel,
    h=None,
    rho=None,
    kernel="cubic_spline",
    k=32,
    boxsize=None,
    *,
    form: str = "difference",
    workers=None,
):
    """Curl of a vector field ``vel`` (n, dim): (n, 3) in 3D, the scalar (n,) in 2D."""
    if as_points(pos, "pos").shape[1] == 1:
        raise ValueError("pos: the curl needs 2 or 3 dimensions, got 1")
    g = _vector_gradient(pos, mass, vel, h, rho, kernel, k, boxsize, form, workers)
    if g.shape[2] == 3:
        return np.stack(
            [g[:, 2, 1] - g[:, 1, 2], g[:, 0, 2] - g[:, 2, 0], g[:, 1, 0] - g[:, 0, 1]], axis=1
        )
    return g[:, 1, 0] - g[:, 0, 1]


def _vector_gradient(pos, mass, vel, h, rho, kernel, k, boxsize, form, workers):
    pos = as_points(pos, "pos")
    dim = pos.shape[1]
    v = np.asarray(vel)
    if v.ndim == 1 and dim == 1:
        v = v[:, None]
    if v.shape != pos.shape:
        raise ValueError(f"vel: must have the shape of pos {pos.shape}, got {v.shape}")
    return gradient(pos, mass, v, h, rho, kernel, k, boxsize, form=form, workers=workers)
