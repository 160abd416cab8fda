"""The lecture homework: SPH densities with the Monaghan cubic spline and with the top-hat kernel.

The notes (week 3) ask to calculate rho_i = sum_j m_j W(|x_i - x_j|, h_i) with the Monaghan
cubic spline, h_i the distance to the 32nd nearest neighbour, to compare it with the top-hat
kernel's result, and: *does the top-hat kernel fulfil all requirements?*

:func:`run_homework` does that on four particle sets whose true density is known:

- ``uniform``: ``n`` uniform random points in the periodic unit box, mass 1/n (rho = 1);
- ``lattice``: a periodic simple cubic lattice of ``round(n^(1/3))^3`` points with spacing 1 and
  unit masses (rho = 1), in integer coordinates so that its many equal distances are exact;
- ``jittered``: that lattice with every point moved by a Gaussian of 0.03 spacings per axis
  (rho = 1 on average), a stand-in for the nearly regular (glass-like) order of SPH particles;
- ``plummer``: a Plummer sphere of ``n`` particles, a = M = 1, open boundaries, with
  rho(r) = 3 M / (4 pi a^3) (1 + r^2/a^2)^(-5/2) (Plummer 1911).

Both kernels use the same h (the notes' kNN rule, k = 32, the particle itself counted), so their
difference is the kernel alone. It writes three PNGs (cubic vs top-hat per particle, histograms
of the relative errors, the Plummer profile), prints a summary table and returns the numbers.
It also measures the two requirements of the notes for both kernels (normalisation and the
delta-function limit) and the one SPH adds (a smooth kernel with a usable gradient).

Run it as ``sphkit homework [--out DIR] [--n N]`` or ``python examples/homework/run.py``.
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path

import numpy as np

from .io.atomic import save_png
from .kernels import Kernel
from .sph import density

KERNELS = ("cubic_spline", "top_hat")
LABELS = {"cubic_spline": "cubic spline (Monaghan)", "top_hat": "top-hat"}
DISTRIBUTIONS = ("uniform", "lattice", "jittered", "plummer")
#: Displacements of the jittered lattice, in lattice spacings (standard deviation per axis).
JITTER = 0.03
#: The notes' rule: h = distance to the 32nd nearest neighbour (the particle itself counted).
K_NEIGHBOURS = 32
DEFAULT_N = 100_000
DEFAULT_SEED = 42


# --------------------------------------------------------------------------------------------
# particle sets with a known density


def uniform_box(n: int, rng: np.random.Generator) -> dict:
    """``n`` uniform random points in the periodic unit box, total mass 1: rho = 1."""
    pos = rng.random((n, 3))
    return dict(pos=pos, mass=1.0 / n, true=np.ones(n), boxsize=1.0)


def cubic_lattice(n: int) -> dict:
    """A periodic simple cubic lattice of ``round(n^(1/3))^3`` points, spacing 1, unit masses."""
    side = max(4, round(n ** (1 / 3)))
    g = np.arange(side, dtype=np.float64)
    pos = np.stack(np.meshgrid(g, g, g, indexing="ij"), -1).reshape(-1, 3)
    return dict(pos=pos, mass=1.0, true=np.ones(len(pos)), boxsize=float(side))


def jittered_lattice(n: int, rng: np.random.Generator, jitter: float = JITTER) -> dict:
    """:func:`cubic_lattice` with Gaussian displacements of ``jitter`` spacings, wrapped."""
    s = cubic_lattice(n)
    side = s["boxsize"]
    pos = np.mod(s["pos"] + jitter * rng.standard_normal(s["pos"].shape), side)
    pos[pos >= side] = 0.0
    return dict(s, pos=pos)


def plummer_density(r, a: float = 1.0, total_mass: float = 1.0):
    """rho(r) = 3 M / (4 pi a^3) (1 + r^2 / a^2)^(-5/2)."""
    return 3.0 * total_mass / (4.0 * np.pi * a**3) * (1.0 + (np.asarray(r) / a) ** 2) ** -2.5


def plummer_sphere(n: int, rng: np.random.Generator, a: float = 1.0, total_mass: float = 1.0):
    """A Plummer sphere: radii from inverting M(<r)/M = r^3 / (r^2 + a^2)^(3/2), isotropic."""
    u = rng.random(n)
    r = a / np.sqrt(u ** (-2.0 / 3.0) - 1.0)
    direction = rng.standard_normal((n, 3))
    direction /= np.linalg.norm(direction, axis=1)[:, None]
    pos = r[:, None] * direction
    return dict(pos=pos, mass=total_mass / n, true=plummer_density(r, a, total_mass), r=r)


def make_sets(n: int, seed: int) -> dict[str, dict]:
    rng = np.random.default_rng(seed)
    return {
        "uniform": uniform_box(n, rng),
        "lattice": cubic_lattice(n),
        "jittered": jittered_lattice(n, rng),
        "plummer": plummer_sphere(n, rng),
    }


# --------------------------------------------------------------------------------------------
# the estimates and their statistics


def both_densities(pos, mass, boxsize=None) -> tuple[dict[str, np.ndarray], np.ndarray]:
    """Cubic-spline and top-hat densities with the same kNN h (k = 32): ``({kernel: rho}, h)``."""
    rho_cubic, h = density(
        pos, mass, kernel="cubic_spline", k=K_NEIGHBOURS, boxsize=boxsize, return_h=True
    )
    rho_top = density(pos, mass, h, kernel="top_hat", boxsize=boxsize)
    return {"cubic_spline": rho_cubic, "top_hat": rho_top}, h


def stats(x: np.ndarray) -> dict[str, float]:
    """Mean, median, standard deviation, and half the 16-84 % range (a spread that a few
    outliers, e.g. far-out Plummer particles, do not dominate)."""
    p16, p84 = np.percentile(x, [16, 84])
    return {
        "mean": float(np.mean(x)),
        "median": float(np.median(x)),
        "std": float(np.std(x)),
        "half_68": float(0.5 * (p84 - p16)),
    }


def poisson_bias(kernel: str, k: int = K_NEIGHBOURS) -> float:
    """Expected rho / rho_true - 1 of the kNN-h estimate for random (Poisson) points.

    With h the distance to the k-th particle (itself counted), the k - 2 particles strictly
    inside are uniform in the support and add (k - 2) m / V on average; the particle itself adds
    m W(0, h) = c m / V (c = W(0) V: 32/3 for the 3D cubic spline, 1 for the top-hat). As
    E[1 / V] = n / (k - 2) for a Poisson process, E[rho] / rho_true = (k - 2 + c) / (k - 2).
    """
    c = float(Kernel(kernel, 3).w(0.0, 1.0)) * 4.0 / 3.0 * math.pi
    return (k - 2 + c) / (k - 2) - 1.0


def kernel_requirements(kernel: str) -> dict:
    """The notes' requirements, measured in 3D: normalisation, the delta-function limit, and
    the smoothness SPH needs for gradients."""
    k = Kernel(kernel, 3)
    m = 200_000
    # midpoint rule in r on [0, h] (exact for the top-hat's constant, O(1/m^2) for the spline)
    q = (np.arange(m) + 0.5) / m
    shell = 4.0 * np.pi * q**2 / m
    norm = float(np.sum(k.w(q, 1.0) * shell))
    # delta limit: int W(|x|, h) f(x) dV -> f(0) = 1 for f(x) = exp(-|x|^2)
    delta = {}
    for h in (0.5, 0.1, 0.02):
        r = q * h
        delta[h] = float(np.sum(k.w(r, h) * np.exp(-(r**2)) * shell * h**3) - 1.0)
    inside = np.linspace(0.01, 0.99, 99)
    w0 = float(k.w(0.0, 1.0))
    return {
        "integral_minus_1": norm - 1.0,
        "delta_limit_error": delta,
        "max_abs_dw_inside": float(np.abs(k.dw(inside, 1.0)).max()),
        # W just inside the support edge over W(0): the jump to W = 0 at r = h
        "jump_at_support": float(k.w(1.0 - 1e-9, 1.0)) / w0,
        "has_gradient": bool(k.has_gradient),
    }


def radial_profile(r, rho_by_kernel, true, edges):
    """Binned means of each density (and of the truth over the same particles)."""
    which = np.digitize(r, edges) - 1
    keep = [b for b in range(len(edges) - 1) if np.count_nonzero(which == b) >= 20]
    out = {"r": [float(np.mean(r[which == b])) for b in keep]}
    out["analytic"] = [float(np.mean(true[which == b])) for b in keep]
    for name, rho in rho_by_kernel.items():
        out[name] = [float(np.mean(rho[which == b])) for b in keep]
    return out


# --------------------------------------------------------------------------------------------
# plots


def _plots(out_dir: Path, results: dict, sets: dict, profile: dict) -> list[Path]:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    files = []
    titles = {
        "uniform": "uniform random, periodic",
        "lattice": "cubic lattice, periodic",
        "jittered": f"lattice jittered by {JITTER} spacings",
        "plummer": "Plummer sphere",
    }
    # 1) cubic spline vs top-hat, per particle, both over the true density
    fig, axes = plt.subplots(1, 4, figsize=(18, 4.6))
    for ax, dist in zip(axes, DISTRIBUTIONS, strict=True):
        rho, true = results[dist]["rho"], sets[dist]["true"]
        x, y = rho["top_hat"] / true, rho["cubic_spline"] / true
        step = max(1, len(x) // 20_000)
        ax.scatter(x[::step], y[::step], s=2, alpha=0.3, lw=0)
        # axes over the central 99.8 % (a few far-out Plummer particles reach 40)
        lo = min(np.percentile(x, 0.1), np.percentile(y, 0.1), 1.0) - 0.05
        hi = max(np.percentile(x, 99.9), np.percentile(y, 99.9), 1.0) + 0.05
        ax.plot([lo, hi], [lo, hi], "k--", lw=0.8, label="cubic = top-hat")
        ax.axhline(1, color="grey", lw=0.6)
        ax.axvline(1, color="grey", lw=0.6)
        ax.set_xlim(lo, hi)
        ax.set_ylim(lo, hi)
        ax.set_xlabel("top-hat rho / rho_true")
        ax.set_ylabel("cubic spline rho / rho_true")
        ax.set_title(titles[dist], fontsize=10)
        if np.ptp(x) == 0 and np.ptp(y) == 0:
            ax.plot(x[:1], y[:1], "o", color="C0")
            ax.text(
                0.35,
                0.3,
                f"all {len(x)} particles at one point:\ntop-hat {x[0]:.4f}, cubic {y[0]:.5f}",
                transform=ax.transAxes,
                fontsize=8,
            )
        ax.legend(fontsize=8, loc="upper left")
    fig.suptitle(
        f"SPH density with the same h (distance to the {K_NEIGHBOURS}nd neighbour, itself counted)"
    )
    fig.tight_layout()
    files.append(save_png(fig, out_dir / "homework_scatter.png"))

    # 2) histograms of the relative errors against the true density
    fig, axes = plt.subplots(1, 4, figsize=(18, 4.2))
    for ax, dist in zip(axes, DISTRIBUTIONS, strict=True):
        rho, true = results[dist]["rho"], sets[dist]["true"]
        errors = {name: rho[name] / true - 1.0 for name in KERNELS}
        lo = min(e.min() for e in errors.values())
        hi = max(e.max() for e in errors.values())
        bins = np.linspace(max(lo, -1.0), min(hi, 2.0), 120) if hi > lo else 20
        for name, e in errors.items():
            s = results[dist]["summary"][name]
            label = f"{LABELS[name]}: mean {s['mean']:+.3f}, std {s['std']:.3f}"
            if np.ptp(e) == 0:
                ax.axvline(e[0], lw=2, label=label, color="C0" if name == "cubic_spline" else "C1")
            else:
                ax.hist(e, bins=bins, histtype="step", density=True, label=label)
        ax.axvline(0, color="k", lw=0.6)
        if hi - lo < 0.5:
            ax.set_xlim(lo - 0.05, hi + 0.05)
        ax.set_xlabel("(rho - rho_true) / rho_true")
        ax.set_title(titles[dist], fontsize=10)
        ax.legend(fontsize=7, loc="upper right")
    axes[0].set_ylabel("probability density")
    fig.tight_layout()
    files.append(save_png(fig, out_dir / "homework_errors.png"))

    # 3) the Plummer profile
    fig, (top, bottom) = plt.subplots(
        2, 1, figsize=(7, 7), sharex=True, gridspec_kw={"height_ratios": [3, 1.4]}
    )
    r_curve = np.geomspace(profile["r"][0], profile["r"][-1], 300)
    top.loglog(r_curve, plummer_density(r_curve), "k-", lw=1, label="analytic Plummer")
    r = np.asarray(profile["r"])
    for name, marker in zip(KERNELS, ("o", "s"), strict=True):
        top.loglog(r, profile[name], marker, ms=4, mfc="none", label=LABELS[name])
        bottom.semilogx(r, np.asarray(profile[name]) / profile["analytic"], marker, ms=4)
    bottom.axhline(1, color="k", lw=0.8)
    for name in KERNELS:
        bottom.axhline(1 + poisson_bias(name), color="grey", ls=":", lw=0.8)
    top.set_ylabel("rho (binned mean)")
    top.set_title(f"Plummer sphere, a = M = 1, N = {len(sets['plummer']['true'])}")
    top.legend(fontsize=8)
    bottom.set_xlabel("r / a")
    bottom.set_ylabel("rho / rho_analytic")
    fig.tight_layout()
    files.append(save_png(fig, out_dir / "homework_plummer.png"))
    return files


# --------------------------------------------------------------------------------------------
# the run


def run_homework(out_dir="out/homework", n: int = DEFAULT_N, seed: int = DEFAULT_SEED) -> dict:
    """Densities of uniform random points, a cubic lattice and a Plummer sphere with the cubic
    spline and the top-hat (same kNN h, k = 32), against the true densities.

    Writes ``homework_scatter.png``, ``homework_errors.png`` and ``homework_plummer.png`` into
    ``out_dir`` (atomically), prints the summary table and returns a dict: ``summary``
    (``{distribution: {kernel: {mean, median, std}}}`` of (rho - rho_true) / rho_true),
    ``ratio`` (cubic over top-hat per distribution), ``poisson_bias`` (the expected mean error
    on random points), ``requirements`` (per kernel), ``plummer_profile``, ``n``, ``files``.
    """
    if isinstance(n, bool) or int(n) != n or n < 2 * K_NEIGHBOURS:
        raise ValueError(f"n: must be an integer >= {2 * K_NEIGHBOURS}, got {n!r}")
    n = int(n)
    out_dir = Path(out_dir)
    sets = make_sets(n, seed)
    results = {}
    for dist, s in sets.items():
        rho, h = both_densities(s["pos"], s["mass"], s.get("boxsize"))
        kernels = {name: Kernel(name, 3) for name in KERNELS}
        summary = {name: stats(rho[name] / s["true"] - 1.0) for name in KERNELS}
        # the same without the particle's own term m W(0, h) (the bias on random points)
        self_removed = {
            name: stats((rho[name] - s["mass"] * k.w(0.0, h)) / s["true"] - 1.0)
            for name, k in kernels.items()
        }
        # what one neighbour crossing r = h does to rho: m W(h-, h) / rho
        edge = {
            name: float(np.median(s["mass"] * k.w(h * (1 - 1e-12), h) / rho[name]))
            for name, k in kernels.items()
        }
        # with the kNN h, the top-hat sees the k - 1 particles strictly inside: (k - 1) m / V
        volume = 4.0 / 3.0 * np.pi * h**3
        knn_estimator = (K_NEIGHBOURS - 1) * np.asarray(s["mass"]) / volume
        results[dist] = {
            "top_hat_vs_knn_estimator": float(np.abs(rho["top_hat"] / knn_estimator - 1).max()),
            "rho": rho,
            "h": h,
            "summary": summary,
            "ratio": stats(rho["cubic_spline"] / rho["top_hat"]),
            "self_removed": self_removed,
            "edge_jump": edge,
        }
    plummer = sets["plummer"]
    profile = radial_profile(
        plummer["r"], results["plummer"]["rho"], plummer["true"], np.geomspace(0.03, 10.0, 25)
    )
    files = _plots(out_dir, results, sets, profile)
    report = {
        "n": {dist: len(s["true"]) for dist, s in sets.items()},
        "k": K_NEIGHBOURS,
        "seed": seed,
        "summary": {dist: results[dist]["summary"] for dist in DISTRIBUTIONS},
        "ratio": {dist: results[dist]["ratio"] for dist in DISTRIBUTIONS},
        "self_removed": {dist: results[dist]["self_removed"] for dist in DISTRIBUTIONS},
        "edge_jump": {dist: results[dist]["edge_jump"] for dist in DISTRIBUTIONS},
        "top_hat_vs_knn_estimator": {
            dist: results[dist]["top_hat_vs_knn_estimator"] for dist in DISTRIBUTIONS
        },
        "poisson_bias": {name: poisson_bias(name) for name in KERNELS},
        "requirements": {name: kernel_requirements(name) for name in KERNELS},
        "plummer_profile": profile,
        "files": [str(f) for f in files],
    }
    print(format_report(report))
    return report


def format_report(report: dict) -> str:
    """The summary table and the requirement checks as text."""
    lines = [
        f"relative error (rho - rho_true) / rho_true, h = distance to the {report['k']}nd "
        f"neighbour (itself counted), seed {report['seed']}",
        f"{'distribution':<13}{'N':>8}  {'kernel':<14}{'mean':>9}{'median':>9}{'std':>8}"
        f"{'68%/2':>8}   cubic/top-hat mean (std)",
    ]
    for dist, by_kernel in report["summary"].items():
        for name, s in by_kernel.items():
            ratio = report["ratio"][dist]
            extra = f"   {ratio['mean']:.4f} ({ratio['std']:.4f})" if name == KERNELS[0] else ""
            lines.append(
                f"{dist:<13}{report['n'][dist]:>8}  {name:<14}{s['mean']:>+9.4f}"
                f"{s['median']:>+9.4f}{s['std']:>8.4f}{s['half_68']:>8.4f}{extra}"
            )
    bias = report["poisson_bias"]
    lines.append(
        "expected mean error on random points from the self-contribution: "
        + ", ".join(f"{name} {b:+.4f}" for name, b in bias.items())
    )
    for dist in ("uniform", "plummer"):
        lines.append(
            f"without the self-contribution m W(0, h), {dist}: "
            + ", ".join(
                f"{name} mean {st['mean']:+.4f} std {st['std']:.4f}"
                for name, st in report["self_removed"][dist].items()
            )
        )
    lines.append(
        "max |top-hat rho / ((k - 1) m / V(h)) - 1|: "
        + ", ".join(f"{d} {v:.1e}" for d, v in report["top_hat_vs_knn_estimator"].items())
    )
    lines.append(
        "change of rho when one neighbour crosses r = h at fixed h (uniform, median): "
        + ", ".join(f"{name} {v:.2e}" for name, v in report["edge_jump"]["uniform"].items())
    )
    lines.append("requirements (3D):")
    for name, req in report["requirements"].items():
        delta = ", ".join(f"h={h}: {e:+.1e}" for h, e in req["delta_limit_error"].items())
        lines.append(
            f"  {name:<13} int W dV - 1 = {req['integral_minus_1']:+.1e}; "
            f"int W f dV - f(0) -> 0: {delta}; max |dW/dr| inside = "
            f"{req['max_abs_dw_inside']:.3g}; W(h-)/W(0) = {req['jump_at_support']:.3g}; "
            f"gradients: {'yes' if req['has_gradient'] else 'no'}"
        )
    lines.append("wrote " + ", ".join(report["files"]))
    return "\n".join(lines)


# --------------------------------------------------------------------------------------------
# command line


def _count(text: str) -> int:
    value = float(text)
    if value != int(value):
        raise argparse.ArgumentTypeError(f"not a whole number: {text}")
    return int(value)


def _main(args: argparse.Namespace) -> int:
    run_homework(args.out, n=args.n, seed=args.seed)
    return 0


def add_parser(subparsers) -> argparse.ArgumentParser:
    """Register ``sphkit homework [--out DIR] [--n N] [--seed S]``."""
    p = subparsers.add_parser(
        "homework", help="the lecture homework: cubic spline vs top-hat densities"
    )
    p.add_argument("--out", default="out/homework", help="output folder (default: out/homework)")
    p.add_argument(
        "--n", type=_count, default=DEFAULT_N, help=f"particles per set (default: {DEFAULT_N})"
    )
    p.add_argument("--seed", type=int, default=DEFAULT_SEED, help="random seed (default: 42)")
    p.set_defaults(func=_main)
    return p
