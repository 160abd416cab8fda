"""The ``sphkit`` command line: ``sphkit run``, ``plot``, ``movie``, ``demo``, ``homework``.

User errors (bad parameters, unreadable files, an output folder in the way) print one line,
``sphkit: error: ...``, and exit with status 2, without a traceback.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

from . import __version__, build_info


def _demo(args: argparse.Namespace) -> int:
    """The main job: the 3D Sod shock tube against the exact solution."""
    from . import problems
    from .plot import plot_kernels, plot_sod, sod_l1

    out = Path(args.out)
    print(
        f"sphkit {__version__}: 3D Sod shock tube, n = {args.n} per unit length, t = {args.t_end}"
    )
    sim = problems.sod(dim=3, n=args.n, width=args.width)
    print(f"{sim.n} particles, kernel {sim.kernel}, periodic box {sim.boxsize}")
    start = time.perf_counter()
    sim.run(args.t_end, progress=not args.quiet)
    wall = time.perf_counter() - start
    fields = sim.fields()
    l1 = sod_l1(fields, args.t_end)
    d = sim.diagnostics()
    energy = abs(d["total"][-1] / d["total"][0] - 1)
    print(
        f"{sim.steps} steps in {wall:.1f} s ({wall / sim.updates * 1e6:.2f} us per particle update)"
    )
    print("L1 errors over |x| < 0.4: " + ", ".join(f"{k} = {v:.4f}" for k, v in l1.items()))
    print(f"energy conserved to {energy:.1e}, momentum {abs(d['momentum'][-1]).max():.1e}")
    path = plot_sod(fields, args.t_end, out / "sod3d.png", title="3D Sod shock tube")
    print(f"wrote {path}")
    print(f"wrote {plot_kernels(out / 'kernels.png')}")
    return 0


def _run(args: argparse.Namespace) -> int:
    """A simulation driven by a parameter file."""
    from .sim.runner import Runner, mpi_world

    if args.restart and args.overwrite:
        raise ValueError("--restart and --overwrite exclude each other")
    progress = False if args.quiet else None
    comm = mpi_world()
    if comm is not None:
        _abort_on_error(comm)
    runner = Runner(
        args.params,
        args.set,
        restart=args.restart,
        overwrite=args.overwrite,
        progress=progress,
        comm=comm,
    )
    result = runner.run()
    if result.stopped_by is not None:
        return 128 + int(result.stopped_by)
    return 0


def _abort_on_error(comm) -> None:
    """Under MPI, an error on one rank ends the whole job (the other ranks would wait for it
    in their next collective call forever): print it, then abort every rank."""
    hook = sys.excepthook

    def abort(kind, value, tb):
        hook(kind, value, tb)
        sys.stderr.flush()
        comm.Abort(1)

    sys.excepthook = abort


def _add_run(sub) -> None:
    run = sub.add_parser(
        "run",
        help="run a simulation from a TOML parameter file",
        description="Run a simulation from a TOML parameter file: snapshots in SWIFT's HDF5 "
        "layout, restart files, statistics.csv and run.log in [run] output_dir.",
    )
    run.add_argument("params", help="the parameter file (TOML)")
    run.add_argument("--restart", action="store_true", help="continue from the newest restart file")
    run.add_argument(
        "--overwrite", action="store_true", help="replace an earlier run's output in output_dir"
    )
    run.add_argument(
        "-P",
        dest="set",
        action="append",
        default=[],
        metavar="SECTION.KEY=VALUE",
        help="override a parameter (VALUE in TOML syntax), e.g. -P run.t_end=0.05",
    )
    run.add_argument("--quiet", action="store_true", help="no progress bar")
    run.set_defaults(func=_run)


def _view(args: argparse.Namespace):
    from .plot.images import View

    axis = "xyz".index(args.projection)
    region = None if args.region is None else tuple(args.region)
    if args.resolution < 1:
        raise ValueError(f"--resolution: must be >= 1, got {args.resolution}")
    return View(
        field=args.field,
        axis=axis,
        slice_at=args.slice,
        region=region,
        resolution=args.resolution,
        log=args.log,
        cmap=args.cmap,
    )


def _plot(args: argparse.Namespace) -> int:
    """One image of one snapshot."""
    from .io import load
    from .plot.images import plot_image

    view = _view(args)
    snap = load(args.snapshot)
    out = args.out or str(Path(args.snapshot).with_suffix(".png"))
    print(f"wrote {plot_image(snap, view, out)}")
    return 0


def _movie(args: argparse.Namespace) -> int:
    """All snapshots of a run to one animation."""
    from .plot.images import make_movie

    view = _view(args)
    folder = Path(args.output_dir)
    if not folder.is_dir():
        raise ValueError(f"{folder}: no such folder")
    paths = sorted(folder.glob(args.pattern))
    if not paths:
        raise ValueError(f"{folder}: no snapshots matching {args.pattern!r}")
    out = args.out or str(folder / "movie.gif")

    def progress(k, n):
        if not args.quiet:
            print(f"\rframe {k}/{n}", end="", file=sys.stderr, flush=True)

    path = make_movie(paths, view, out, fps=args.fps, progress=progress)
    if not args.quiet:
        print(file=sys.stderr)
    print(f"wrote {path} ({len(paths)} frames)")
    return 0


def _add_view_options(p) -> None:
    p.add_argument(
        "--field",
        default="density",
        help="density (column density, or density in a slice), speed, or a scalar field of the "
        "snapshot (u, P, alpha, ...: mass-weighted projection or slice interpolant)",
    )
    p.add_argument(
        "--projection", choices=("x", "y", "z"), default="z", help="line of sight (default z)"
    )
    p.add_argument(
        "--slice", type=float, default=None, metavar="Z", help="slice at this coordinate"
    )
    p.add_argument(
        "--region", type=float, nargs=4, metavar=("X0", "X1", "Y0", "Y1"), help="image region"
    )
    p.add_argument("--resolution", type=int, default=512, help="pixels per axis (default 512)")
    p.add_argument("--log", action="store_true", help="logarithmic colour scale")
    p.add_argument("--cmap", default="viridis", help="matplotlib colour map (default viridis)")


def _add_plot(sub) -> None:
    plot = sub.add_parser(
        "plot",
        help="draw a projection or slice of a snapshot",
        description="Draw the column density (or a slice, or another field) of a snapshot with "
        "sphkit's exact SPH projection, with a colour bar, axis labels and the time.",
    )
    plot.add_argument("snapshot", help="an HDF5 snapshot (sphkit's or SWIFT's)")
    plot.add_argument("-o", dest="out", default=None, help="output PNG (default: beside the file)")
    _add_view_options(plot)
    plot.set_defaults(func=_plot)
    movie = sub.add_parser(
        "movie",
        help="animate all snapshots of a run",
        description="Draw every snapshot in OUTPUT_DIR with one colour scale and write an "
        "animation: GIF (Pillow), or MP4 where imageio-ffmpeg is installed.",
    )
    movie.add_argument("output_dir", help="the run's output folder")
    movie.add_argument("-o", dest="out", default=None, help="movie file (.gif or .mp4)")
    movie.add_argument("--pattern", default="*.hdf5", help="snapshot files (default *.hdf5)")
    movie.add_argument("--fps", type=float, default=8.0, help="frames per second (default 8)")
    movie.add_argument("--quiet", action="store_true", help="no progress")
    _add_view_options(movie)
    movie.set_defaults(func=_movie)


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="sphkit", description="Smoothed Particle Hydrodynamics")
    parser.add_argument(
        "--version", action="version", version=f"sphkit {__version__} ({build_info})"
    )
    sub = parser.add_subparsers(dest="command", required=True)
    _add_run(sub)
    _add_plot(sub)
    demo = sub.add_parser(
        "demo", help="run the 3D Sod shock tube and plot it against the exact solution"
    )
    demo.add_argument("--out", default="out", help="output folder (default: out)")
    demo.add_argument("--n", type=int, default=80, help="particles per unit length, dense side")
    demo.add_argument("--width", type=int, default=16, help="slab width in dense spacings")
    demo.add_argument("--t-end", type=float, default=0.2, help="end time (default 0.2)")
    demo.add_argument("--quiet", action="store_true", help="no progress bar")
    demo.set_defaults(func=_demo)
    from . import homework

    homework.add_parser(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        return args.func(args)
    except (ValueError, TypeError, RuntimeError, OSError) as exc:
        print(f"sphkit: error: {_one_line(exc)}", file=sys.stderr)
        _abort_other_ranks(2)
        return 2


def _abort_other_ranks(code: int) -> None:
    """Under MPI with several ranks, end every rank: the others would wait forever."""
    if "mpi4py" not in sys.modules:
        return
    from mpi4py import MPI

    if MPI.Is_initialized() and not MPI.Is_finalized() and MPI.COMM_WORLD.size > 1:
        sys.stderr.flush()
        MPI.COMM_WORLD.Abort(code)


def _one_line(exc: BaseException) -> str:
    text = " ".join(str(exc).split())
    if isinstance(exc, OSError) and exc.filename:
        text = f"{exc.filename}: {exc.strerror or text}"
    return text


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
