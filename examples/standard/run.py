"""The standard tests where SPH is weak, at full resolution, each against its exact solution:
the Gresho-Chan vortex, the Kelvin-Helmholtz instability of McNally et al. (2012), the Noh
implosion (2D) and the Saitoh & Makino (2013) square test.

Usage (from the repository root, after ``./dev build``)::

    .venv/bin/python examples/standard/run.py gresho [--n 64] [--out out/standard]
    .venv/bin/python examples/standard/run.py noh    [--n 64] [--dim 1|2|3]
    .venv/bin/python examples/standard/run.py square [--n 64]
    .venv/bin/python examples/standard/run.py kh     [--n 128]
    .venv/bin/python examples/standard/run.py all    # the gallery: every problem at its default n

Each run prints the numbers the validation table of the README reports and writes
``{problem}_{n}.png``. See ``examples/standard/README.md`` for the set-ups and measured values.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np

import sphkit
from sphkit.io.atomic import save_png

DEFAULT_N = {"gresho": 64, "noh": 64, "square": 64, "kh": 128}


def _pyplot():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _timed_run(sim, t, quiet):
    start = time.perf_counter()
    sim.run(t, progress=not quiet)
    return time.perf_counter() - start


def gresho(n: int, out: Path, quiet: bool) -> None:
    sim = sphkit.problems.gresho(n)
    wall = _timed_run(sim, 1.0, quiet)
    f = sim.fields()
    l1 = sphkit.exact.gresho_l1(f["pos"], f["vel"])
    ke = 0.5 * np.sum(f["mass"] * (f["vel"] ** 2).sum(1)) / sphkit.exact.GRESHO_KINETIC_ENERGY
    print(f"Gresho n = {n}, t = 1: L1(v_phi) = {l1:.4f}, kinetic energy / exact = {ke:.4f}")
    print(f"{sim.steps} steps, {wall:.0f} s wall")
    d = f["pos"] - 0.5
    r = np.sqrt((d**2).sum(1))
    v_phi = (d[:, 0] * f["vel"][:, 1] - d[:, 1] * f["vel"][:, 0]) / np.maximum(r, 1e-12)
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(6, 4))
    ax.plot(r, v_phi, ",", color="0.4", label="particles")
    grid = np.linspace(0.0, 0.7, 400)
    ax.plot(grid, sphkit.exact.gresho(grid).v_phi, "r-", label="exact")
    ax.set(xlabel="r", ylabel="v_phi", xlim=(0, 0.7), title=f"Gresho vortex, n = {n}, t = 1")
    ax.text(0.45, 0.85, f"L1 = {l1:.4f}", transform=ax.transAxes)
    ax.legend()
    print(f"wrote {save_png(fig, out / f'gresho_{n}.png')}")


def _shock_radius(pos: np.ndarray, v_r: np.ndarray, rs: float, bins: int = 160) -> float:
    """The outermost radius where the radial velocity's profile (``bins`` bins over ``2 rs``)
    rises through -1/2, half-way from the inflow's -1 to the shocked gas at rest, linearly
    interpolated between bin centres."""
    edges = np.linspace(0.0, 2.0 * rs, bins + 1)
    centres, mean, _ = sphkit.analysis.radial_profile(pos, v_r, np.zeros(pos.shape[1]), edges)
    excess = mean + 0.5
    k = np.nonzero(excess > 0)[0].max()
    a, b = excess[k], excess[k + 1]
    return float(centres[k] + (centres[k + 1] - centres[k]) * a / (a - b))


def noh(n: int, out: Path, quiet: bool, dim: int = 2) -> None:
    sim = sphkit.problems.noh(dim, n)
    wall = _timed_run(sim, 0.6, quiet)
    f = sim.fields()
    r = np.sqrt((f["pos"] ** 2).sum(1))
    rs = sphkit.exact.noh_shock_radius(0.6)
    post = 4.0**dim  # the exact post-shock density
    plateau = f["rho"][(r > 0.3 * rs) & (r < 0.8 * rs)].mean() / post
    core = f["rho"][r < 0.15 * rs].mean() / post
    total = sim.diagnostics()["total"]
    energy = np.max(np.abs(total - total[0])) / total[0]
    v_r = (f["vel"] * f["pos"]).sum(1) / np.maximum(r, 1e-300)
    radius = _shock_radius(f["pos"], v_r, rs)
    print(
        f"Noh {dim}D n = {n}, t = 0.6: plateau {plateau:.3f} x {post:g}, "
        f"core {core:.3f} x {post:g}, shock (v_r = -1/2) at {radius:.4f} "
        f"({radius / rs - 1:+.2%} of t/3), energy {energy:.1e}"
    )
    print(f"{sim.steps} steps, {wall:.0f} s wall")
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(6, 4))
    ax.plot(r, f["rho"], ",", color="0.4", label="particles")
    grid = np.linspace(1e-3, 0.6, 600)
    ax.plot(grid, sphkit.exact.noh(grid, 0.6, dim).density, "r-", label="exact")
    ax.set(xlabel="r", ylabel="density", xlim=(0, 0.6), title=f"Noh {dim}D, n = {n}, t = 0.6")
    ax.legend()
    name = f"noh_{n}.png" if dim == 2 else f"noh{dim}d_{n}.png"
    print(f"wrote {save_png(fig, out / name)}")


def square(n: int, out: Path, quiet: bool) -> None:
    sim = sphkit.problems.square(n)
    f0 = sim.fields()
    dense = f0["rho"] > 2.5
    plt = _pyplot()
    fig, axes = plt.subplots(1, 5, figsize=(20, 4.4))
    for t, ax in zip(range(5), axes, strict=True):
        if t:
            _timed_run(sim, float(t), quiet)
        f = sim.fields()
        iou = sphkit.analysis.square_overlap(f["pos"], f["rho"])
        drift = sphkit.analysis.drift_rms(f["pos"][dense], f0["pos"][dense]) * 2 * n
        print(
            f"square n = {n}, t = {t}: IoU {iou:.3f}, "
            f"dense particles drifted {drift:.2f} inner spacings"
        )
        ax.scatter(f["pos"][:, 0], f["pos"][:, 1], c=f["rho"], s=1, vmin=1, vmax=4)
        ax.set(aspect="equal", xlim=(0, 1), ylim=(0, 1), title=f"t = {t}, IoU {iou:.3f}")
    print(f"wrote {save_png(fig, out / f'square_{n}.png')}")


def kh(n: int, out: Path, quiet: bool) -> None:
    sim = sphkit.problems.kelvin_helmholtz(n)
    times, amps = [0.0], []
    f = sim.fields()
    amps.append(sphkit.analysis.kh_mode_amplitude(f["pos"], f["vel"], f["mass"], f["rho"]))
    for t in np.arange(0.1, 1.01, 0.1):
        _timed_run(sim, float(t), quiet)
        f = sim.fields()
        times.append(float(t))
        amps.append(sphkit.analysis.kh_mode_amplitude(f["pos"], f["vel"], f["mass"], f["rho"]))
    times, amps = np.array(times), np.array(amps)
    late = times >= 0.6 - 1e-9
    linear = sphkit.exact.kh_linear_amplitude(times[late])
    for t, m, lin in zip(times[late], amps[late], linear, strict=True):
        print(f"KH n = {n}, t = {t:.1f}: M = {m:.5f}, M / M_linear = {m / lin:.3f}")
    slope = np.polyfit(times[late], np.log(amps[late]), 1)[0]
    slope_lin = np.polyfit(times[late], np.log(linear), 1)[0]
    print(f"ln M slope over 0.6-1.0: {slope:.3f} (linear theory {slope_lin:.3f})")
    plt = _pyplot()
    fig, (a, b) = plt.subplots(1, 2, figsize=(12, 5))
    a.semilogy(times, amps, "ko-", label="sphkit")
    a.semilogy(
        sphkit.exact.KH_LINEAR_TIMES,
        sphkit.exact.KH_LINEAR_AMPLITUDES,
        "r--",
        label="linear theory",
    )
    a.set(xlabel="t", ylabel="mode amplitude M", title=f"Kelvin-Helmholtz, n = {n}")
    a.legend()
    b.scatter(f["pos"][:, 0], f["pos"][:, 1], c=f["rho"], s=0.5, vmin=1, vmax=2)
    b.set(aspect="equal", xlim=(0, 1), ylim=(0, 1), title="density, t = 1")
    print(f"wrote {save_png(fig, out / f'kh_{n}.png')}")


PROBLEMS = {"gresho": gresho, "noh": noh, "square": square, "kh": kh}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("problem", choices=[*PROBLEMS, "all"])
    parser.add_argument("--n", type=int, help="resolution (default: 64, KH 128)")
    parser.add_argument("--out", default="out/standard", help="output folder")
    parser.add_argument("--quiet", action="store_true", help="no progress bars")
    parser.add_argument("--dim", type=int, default=2, choices=(1, 2, 3), help="Noh: dimension")
    args = parser.parse_args()
    names = list(PROBLEMS) if args.problem == "all" else [args.problem]
    for name in names:
        extra = {"dim": args.dim} if name == "noh" else {}
        PROBLEMS[name](args.n or DEFAULT_N[name], Path(args.out), args.quiet, **extra)


if __name__ == "__main__":
    main()
