"""Diagnostics for standard SPH test problems (numpy only).

* :func:`kh_mode_amplitude`: Kelvin-Helmholtz mode amplitude of McNally et al. (2012).
* :func:`square_overlap`: intersection-over-union of a dense region with a square.
* :func:`drift_rms`: rms periodic displacement of particles.
* :func:`radial_profile`: weighted mean of a quantity in radial bins.
"""

from __future__ import annotations

import math

import numpy as np

from ._validate import as_points, per_particle
from .neighbours import KDTree

__all__ = ["drift_rms", "kh_mode_amplitude", "radial_profile", "square_overlap"]


def _points(x, name: str, dims=(1, 2, 3)) -> np.ndarray:
    arr = as_points(x, name)
    if arr.shape[1] not in dims:
        want = " or ".join(str(d) for d in dims)
        raise ValueError(f"{name}: points must have dimension {want}, got shape {arr.shape}")
    return arr


def _same_shape(x, ref: np.ndarray, name: str) -> np.ndarray:
    arr = np.asarray(x, dtype=float)
    if arr.ndim == 1 and ref.shape[1] == 1:
        arr = arr[:, None]
    if arr.shape != ref.shape:
        raise ValueError(f"{name}: must have shape {ref.shape}, got shape {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name}: must be finite")
    return arr


def _box(boxsize, dim: int) -> np.ndarray | None:
    if boxsize is None:
        return None
    b = np.asarray(boxsize, dtype=float)
    if b.ndim == 0:
        b = np.full(dim, float(b))
    if b.shape != (dim,) or not np.all(np.isfinite(b)) or np.any(b <= 0.0):
        raise ValueError(f"boxsize: must be None, a length > 0 or {dim} lengths > 0")
    return b


def _minimum_image(d: np.ndarray, box: np.ndarray | None) -> np.ndarray:
    if box is None:
        return d
    # Minimum-image convention: shift by the nearest multiple of the box length.
    return d - box * np.round(d / box)


def kh_mode_amplitude(pos, vel, mass, rho) -> float:
    """Kelvin-Helmholtz mode amplitude ``M`` of McNally, Lyra & Passy (2012, eqs. 10-13).

    With ``d_i = exp(-4 pi |y_i - 1/4|)`` for ``y_i < 1/2`` and
    ``exp(-4 pi |(1 - y_i) - 1/4|)`` otherwise, ``s_i = v_y,i V_i sin(4 pi x_i) d_i``,
    ``c_i = v_y,i V_i cos(4 pi x_i) d_i`` and ``w_i = V_i d_i``,
    ``M = 2 sqrt((sum s / sum w)^2 + (sum c / sum w)^2)``.

    The paper weights SPH particles with ``h_i^2``; here the particle volume
    ``V_i = m_i / rho_i`` is used, so that the sums are quadratures of the integrals
    that define ``M``. For ``v_y = A sin(4 pi (x - x0))`` sampled on a uniform lattice,
    ``M = A``. ``M`` is unchanged by any translation of the particles in ``x`` (the sums
    ``s`` and ``c`` rotate into each other) and by the reflection ``y -> 1 - y``.

    Parameters
    ----------
    pos, vel : array_like, shape (n, 2) or (n, 3)
        Positions in the periodic unit box (``y`` is taken modulo 1) and velocities.
    mass, rho : float or array_like, shape (n,)
        Particle masses and densities (> 0).

    Returns
    -------
    float
        The mode amplitude ``M``.
    """
    p = _points(pos, "pos", dims=(2, 3))
    v = _same_shape(vel, p, "vel")
    n = p.shape[0]
    vol = per_particle(mass, n, "mass") / per_particle(rho, n, "rho")
    x, y = p[:, 0], np.mod(p[:, 1], 1.0)
    k = 4.0 * math.pi
    # Distance weight d_i (McNally et al. 2012, eqs. 10-12).
    dist = np.where(y < 0.5, np.abs(y - 0.25), np.abs((1.0 - y) - 0.25))
    w = vol * np.exp(-k * dist)
    vy = v[:, 1]
    # s_i, c_i, d_i sums and M = 2 sqrt((S/D)^2 + (C/D)^2) (McNally et al. 2012, eqs. 10-13).
    s = np.sum(vy * np.sin(k * x) * w)
    c = np.sum(vy * np.cos(k * x) * w)
    return float(2.0 * math.hypot(s, c) / np.sum(w))


def square_overlap(pos, rho, n_grid=256, threshold=2.5, square=(0.25, 0.75)) -> float:
    """Intersection over union of the dense region with the initial square.

    The periodic unit box is covered by ``n_grid^2`` pixels; each pixel takes the
    density of the particle nearest to its centre (periodic distances, sphkit's
    :class:`~sphkit.KDTree`). The dense region is the set of pixels with
    ``rho > threshold``, the square the pixels whose centres lie in
    ``[square[0], square[1]]^2``.

    Parameters
    ----------
    pos : array_like, shape (n, 2)
        Positions (wrapped into the unit box).
    rho : array_like, shape (n,)
        Particle densities.
    n_grid : int, optional
        Pixels per side.
    threshold : float, optional
        Density above which a pixel belongs to the dense region.
    square : tuple of 2 floats, optional
        Lower and upper edge of the square (same on both axes).

    Returns
    -------
    float
        ``|dense & square| / |dense | square|`` in ``[0, 1]``.
    """
    p = _points(pos, "pos", dims=(2,))
    n = p.shape[0]
    r = np.asarray(rho, dtype=float)
    if r.shape != (n,) or not np.all(np.isfinite(r)):
        raise ValueError(f"rho: must be finite with shape ({n},), got shape {r.shape}")
    if isinstance(n_grid, bool) or int(n_grid) != n_grid or n_grid < 1:
        raise ValueError(f"n_grid: must be an integer >= 1, got {n_grid!r}")
    lo, hi = (float(s) for s in square)
    if not (0.0 <= lo < hi <= 1.0):
        raise ValueError(f"square: must satisfy 0 <= square[0] < square[1] <= 1, got {square}")
    p = np.mod(p, 1.0)
    p[p >= 1.0] = 0.0  # np.mod can round a tiny negative coordinate up to 1.0
    centres = (np.arange(int(n_grid)) + 0.5) / int(n_grid)
    gx, gy = np.meshgrid(centres, centres, indexing="ij")
    pixels = np.column_stack([gx.ravel(), gy.ravel()])
    _, nearest = KDTree(p, boxsize=1.0).query(pixels, k=1)
    dense = r[nearest] > float(threshold)
    inside = (pixels >= lo).all(axis=1) & (pixels <= hi).all(axis=1)
    union = np.count_nonzero(dense | inside)
    return float(np.count_nonzero(dense & inside) / union) if union else 1.0


def drift_rms(pos, pos0, boxsize=1.0) -> float:
    """Root-mean-square displacement ``sqrt(mean |pos - pos0|^2)``.

    Parameters
    ----------
    pos, pos0 : array_like, shape (n, dim)
        Current and initial positions.
    boxsize : float, array_like of dim floats or None, optional
        Periodic box length(s): displacements use the minimum image. None: no wrapping.

    Returns
    -------
    float
        The rms displacement.
    """
    p = _points(pos, "pos")
    p0 = _same_shape(pos0, p, "pos0")
    d = _minimum_image(p - p0, _box(boxsize, p.shape[1]))
    return float(np.sqrt(np.mean(np.sum(d * d, axis=1))))


def _bin_edges(bins, r: np.ndarray) -> np.ndarray:
    if np.ndim(bins) == 0:
        if isinstance(bins, bool) or int(bins) != bins or bins < 1:
            raise ValueError(f"bins: must be an integer >= 1 or an array of edges, got {bins!r}")
        top = float(r.max()) if r.max() > 0.0 else 1.0
        return np.linspace(0.0, top, int(bins) + 1)
    edges = np.asarray(bins, dtype=float)
    if edges.ndim != 1 or edges.size < 2 or not np.all(np.isfinite(edges)):
        raise ValueError("bins: edges must be a 1D array of at least 2 finite values")
    if np.any(np.diff(edges) <= 0.0):
        raise ValueError("bins: edges must be strictly increasing")
    return edges


def radial_profile(pos, values, centre, bins, boxsize=None, weights=None):
    """Weighted mean of ``values`` in radial bins around ``centre``.

    ``pos`` may be a snapshot (:func:`sphkit.load`) or a :class:`sphkit.Simulation`: then
    ``values`` (and ``weights``) may name its fields, the weights default to the masses (a
    mass-weighted profile) and the periodic box is the data's.

    Parameters
    ----------
    pos : array_like, shape (n, dim)
        Positions.
    values : array_like, shape (n,)
        Quantity to average.
    centre : array_like of dim floats
        Centre of the bins.
    bins : int or array_like
        Number of equal bins on ``[0, max r]``, or the bin edges (strictly increasing).
        As in :func:`numpy.histogram` the last bin includes its right edge.
    boxsize : float, array_like of dim floats or None, optional
        Periodic box length(s): distances to the nearest image of ``centre``.
    weights : array_like, shape (n,), optional
        Weights (>= 0) of the mean; default 1.

    Returns
    -------
    centres : numpy.ndarray
        Bin centres.
    means : numpy.ndarray
        ``sum(w v) / sum(w)`` per bin; NaN for empty bins (or bins of zero weight).
    counts : numpy.ndarray of int
        Number of particles per bin.
    """
    from .render import _fields_of, named, particles_of

    if _fields_of(pos) is not None:  # a snapshot or a Simulation
        data = particles_of(pos)
        values = named(data, values, "values")
        weights = data.mass if weights is None else named(data, weights, "weights")
        boxsize = data.boxsize if boxsize is None else boxsize
        pos = data.pos - data.origin if data.boxsize is not None else data.pos
        centre = np.asarray(centre, dtype=float) - (
            data.origin if data.boxsize is not None else 0.0
        )
    p = _points(pos, "pos")
    n, dim = p.shape
    v = np.asarray(values, dtype=float)
    if v.shape != (n,) or not np.all(np.isfinite(v)):
        raise ValueError(f"values: must be finite with shape ({n},), got shape {v.shape}")
    c = np.asarray(centre, dtype=float).reshape(-1)
    if c.shape != (dim,) or not np.all(np.isfinite(c)):
        raise ValueError(f"centre: must be {dim} finite numbers, got {centre!r}")
    w = np.ones(n) if weights is None else per_particle(weights, n, "weights", allow_zero=True)
    d = _minimum_image(p - c, _box(boxsize, dim))
    r = np.sqrt(np.sum(d * d, axis=1))
    edges = _bin_edges(bins, r)
    counts, _ = np.histogram(r, bins=edges)
    wsum, _ = np.histogram(r, bins=edges, weights=w)
    wvsum, _ = np.histogram(r, bins=edges, weights=w * v)
    with np.errstate(invalid="ignore", divide="ignore"):
        means = np.where(wsum > 0.0, wvsum / np.where(wsum > 0.0, wsum, 1.0), np.nan)
    return 0.5 * (edges[1:] + edges[:-1]), means, counts.astype(np.int64)
