"""Write ``sod1d_ics.hdf5``: the 1D Sod tube as an initial-condition file in the SWIFT / GADGET
layout (the layout of SWIFT's examples), for ``sphkit run examples/ics/sod1d_ics.toml``.

The tube lies in the periodic box [0, 2): left state (x < 1) rho = 1, P = 1, right state
rho = 0.125, P = 0.1, gamma = 1.4, equal masses on two lattices (``sphkit.io.write_ics``).

Usage::

    .venv/bin/python examples/ics/make_ics.py [--n 800] [--out examples/ics/sod1d_ics.hdf5]
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from sphkit.io import write_ics


def sod_ics(path, n: int = 800, gamma: float = 1.4) -> Path:
    """The Sod tube with ``n`` particles per unit length on the dense side, written to ``path``."""
    dx = 1.0 / n
    left = (np.arange(n) + 0.5) * dx
    right = 1.0 + (np.arange(n // 8) + 0.5) * 8 * dx
    x = np.concatenate([left, right])
    rho = np.where(x < 1.0, 1.0, 0.125)
    pressure = np.where(x < 1.0, 1.0, 0.1)
    u = pressure / ((gamma - 1.0) * rho)
    return write_ics(path, x[:, None], None, dx, u, boxsize=2.0)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--n", type=int, default=800, help="particles per unit length (dense)")
    parser.add_argument("--out", default=str(Path(__file__).with_name("sod1d_ics.hdf5")))
    args = parser.parse_args()
    print(f"wrote {sod_ics(args.out, args.n)}")


if __name__ == "__main__":
    main()
