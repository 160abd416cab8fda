"""sphkit: Smoothed Particle Hydrodynamics with a Rust core.

Convention: a kernel's ``h`` is its support radius (``W = 0`` for ``r >= support * h``, with
``support == 1`` for the compact kernels); see :mod:`sphkit.kernels` for conversions.
"""

__version__ = "0.1.0"

try:
    from . import _core
except ImportError as exc:  # pragma: no cover - only without a build
    raise ImportError(
        "sphkit's compiled core (sphkit._core) is missing: build it with "
        "`maturin develop --release` or `pip install .`"
    ) from exc

if _core.__version__ != __version__:  # pragma: no cover - only with a stale build
    raise ImportError(
        f"sphkit._core is version {_core.__version__} but the sphkit package is {__version__}: "
        "rebuild the compiled module (`maturin develop --release`)"
    )

from . import analysis, exact, ics, plot, problems, render  # noqa: E402
from ._core import SmoothingLengthNotConverged, TimestepTooSmall  # noqa: E402
from .io import load, write_snapshot  # noqa: E402
from .kernels import Kernel, kernel_names  # noqa: E402
from .neighbours import KDTree  # noqa: E402
from .sim import Simulation  # noqa: E402
from .sph import (  # noqa: E402
    curl,
    density,
    divergence,
    gradient,
    interpolate,
    smoothing_length,
)

build_info = _core.build_info()

__all__ = [
    "KDTree",
    "Kernel",
    "Simulation",
    "SmoothingLengthNotConverged",
    "TimestepTooSmall",
    "analysis",
    "__version__",
    "build_info",
    "curl",
    "density",
    "divergence",
    "exact",
    "ics",
    "plot",
    "problems",
    "render",
    "gradient",
    "interpolate",
    "kernel_names",
    "load",
    "write_snapshot",
    "smoothing_length",
]
