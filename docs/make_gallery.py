"""The documentation's gallery: a picture of every problem of ``sphkit.problems``, rendered with
``sphkit.render`` (one command: ``./dev gallery``, about two minutes on 2 cores).

Each problem runs at a modest resolution to a time where its flow has structure, then its
column density (2D: surface density; 3D: projection along z) is drawn to ``docs/gallery/``.
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

import numpy as np

import sphkit
from sphkit.plot.images import View, plot_image

OUT = Path(__file__).resolve().parent / "gallery"

#: name -> (problem factory, end time, log colour scale)
PROBLEMS = {
    "sedov2d": (lambda: sphkit.problems.sedov(dim=2, n=64), 0.05, True),
    "sedov3d": (lambda: sphkit.problems.sedov(dim=3, n=24), 0.05, True),
    "sod3d": (lambda: sphkit.problems.sod(dim=3, n=32, width=16), 0.15, False),
    "gresho": (lambda: sphkit.problems.gresho(n=48), 0.3, False),
    "kelvin_helmholtz": (lambda: sphkit.problems.kelvin_helmholtz(n=48), 1.0, False),
    "noh2d": (lambda: sphkit.problems.noh(dim=2, n=32), 0.4, False),
    "square": (lambda: sphkit.problems.square(n=32), 1.0, False),
}


def main(names: list[str]) -> None:
    OUT.mkdir(exist_ok=True)
    for name in names or PROBLEMS:
        make, t_end, log = PROBLEMS[name]
        start = time.perf_counter()
        sim = make()
        sim.run(t_end, progress=False)
        field = "density"
        view = View(field=field, axis=2, resolution=400, log=log)
        if name == "gresho":
            view = View(field="speed", axis=2, resolution=400)
        path = plot_image(sim, view, OUT / f"{name}.png")
        f = sim.fields()
        print(
            f"{name}: {sim.n} particles to t = {t_end} in {time.perf_counter() - start:.1f} s, "
            f"rho {np.min(f['rho']):.3g}..{np.max(f['rho']):.3g} -> {path}",
            flush=True,
        )


if __name__ == "__main__":
    main(sys.argv[1:])
