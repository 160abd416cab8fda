"""SPH kernels: ``Kernel(name, dim)`` with vectorised ``w(r, h)`` and ``dw(r, h)``.

Convention: ``h`` is the **support radius**; ``W(r, h) = sigma_d h^-d f(r/h)`` vanishes for
``r >= support * h``. ``support`` is 1 for every kernel but the Gaussian, whose ``h`` is its width
and which is truncated at ``3 h`` (``support == 3``) and renormalised.

Other conventions convert as follows: Monaghan / Phantom / pynbody smoothing length ``h_M``
(support ``2 h_M``) -> ``h = 2 h_M``; SWIFT's ``H = gamma_K h_S`` is already a support radius,
and SWIFT's snapshots store ``h_S = H / gamma_K`` (:attr:`Kernel.gamma`).
"""

from __future__ import annotations

import functools

import numpy as np

from . import _core

#: SWIFT's kernel_gamma = H / (2 sigma) (support over twice the kernel's standard deviation)
#: for its kernels, from Dehnen & Aly (2012, MNRAS 425, 1068), Table 1, by dimension 1, 2, 3.
#: Used to read SWIFT's snapshots, whose smoothing lengths are ``H / gamma``; sphkit's own
#: kernels compute gamma by quadrature (:attr:`Kernel.gamma`), checked against this table.
SWIFT_KERNEL_GAMMA = {
    "cubic_spline": (1.732051, 1.778002, 1.825742),
    "quartic_spline": (1.936492, 1.977173, 2.018932),
    "quintic": (2.121321, 2.158131, 2.195775),
    "wendland_c2": (1.620185, 1.897367, 1.936492),
    "wendland_c4": (1.936492, 2.171239, 2.207940),
    "wendland_c6": (2.207940, 2.415230, 2.449490),
}


def kernel_names() -> list[str]:
    """The names accepted by :class:`Kernel` (and every ``kernel=`` argument)."""
    return list(_core.kernel_names())


def check_kernel_name(name: str) -> str:
    """Return ``name`` if it is a known kernel, else raise ``ValueError`` listing the valid ones."""
    if not isinstance(name, str) or name not in _core.kernel_names():
        raise ValueError(f"unknown kernel {name!r}; valid kernels are: {', '.join(kernel_names())}")
    return name


class Kernel:
    """An SPH smoothing kernel in ``dim`` dimensions.

    Parameters
    ----------
    name : str
        One of :func:`kernel_names`: ``cubic_spline``, ``gaussian``, ``top_hat``,
        ``wendland_c2``, ``wendland_c4``, ``wendland_c6``, ``quintic``.
    dim : int
        1, 2 or 3.

    Examples
    --------
    >>> import sphkit
    >>> k = sphkit.Kernel("cubic_spline", 2)
    >>> round(float(k.w(0.0, 1.0)), 6)  # 40 / (7 pi)
    1.818914
    """

    def __init__(self, name: str, dim: int = 3):
        check_kernel_name(name)
        if isinstance(dim, bool) or not isinstance(dim, (int, np.integer)) or dim not in (1, 2, 3):
            raise ValueError(f"dim must be 1, 2 or 3, got {dim!r}")
        self.name = name
        self.dim = int(dim)
        self.support, self.has_gradient, self.sigma = _core.kernel_info(name, self.dim)

    def __repr__(self) -> str:
        return f"Kernel({self.name!r}, dim={self.dim})"

    @property
    def gamma(self) -> float:
        """Support over smoothing scale, ``H / h_S`` with ``h_S = 2 sigma`` and ``sigma^2 = (1/d)
        int r^2 W dV`` (Dehnen & Aly 2012, Sec. 2 and Table 1): SWIFT's ``kernel_gamma``, so
        that a SWIFT smoothing length is ``h / gamma`` for sphkit's support radius ``h``."""
        return _gamma(self.name, self.dim)

    def _evaluate(self, r, h, derivative: bool):
        r_arr = np.asarray(r, dtype=np.float64)
        h_arr = np.asarray(h, dtype=np.float64)
        try:
            rb, hb = np.broadcast_arrays(r_arr, h_arr)
        except ValueError as exc:
            raise ValueError(
                f"r and h cannot be broadcast together: shapes {r_arr.shape} and {h_arr.shape}"
            ) from exc
        flat_r = np.ascontiguousarray(rb).ravel()
        flat_h = np.ascontiguousarray(hb).ravel()
        out = _core.kernel_evaluate(self.name, self.dim, flat_r, flat_h, derivative)
        out = out.reshape(rb.shape)
        return out[()] if out.ndim == 0 else out

    def w(self, r, h):
        """Kernel value ``W(r, h)``; ``r`` and ``h`` broadcast like numpy arrays."""
        return self._evaluate(r, h, False)

    def dw(self, r, h):
        """Radial derivative ``dW/dr (r, h)``; ``r`` and ``h`` broadcast like numpy arrays."""
        return self._evaluate(r, h, True)


@functools.cache
def _gamma(name: str, dim: int) -> float:
    # Gauss-Legendre on 24 equal pieces of [0, support]: exact for the piecewise polynomial
    # kernels (their breaks at 1/3, 1/2, 2/3 fall on piece edges), 1e-15 for the Gaussian
    kernel = Kernel(name, dim)
    nodes, weights = np.polynomial.legendre.leggauss(32)
    edges = np.linspace(0.0, kernel.support, 25)
    half = 0.5 * np.diff(edges)[:, None]
    r = (edges[:-1, None] + half * (nodes + 1)).ravel()
    w = (half * weights).ravel()
    shell = {1: 2.0, 2: 2 * np.pi, 3: 4 * np.pi}[dim] * r ** (dim - 1)
    second_moment = float(np.sum(w * shell * r**2 * kernel.w(r, 1.0))) / dim
    return kernel.support / (2.0 * np.sqrt(second_moment))
