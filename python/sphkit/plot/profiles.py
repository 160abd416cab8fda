"""Profiles of a simulation against the exact solution: Sod shock tubes and Sedov blasts."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..exact import sedov as sedov_exact
from ..exact import sod as sod_exact
from ..io.atomic import save_png


def _pyplot():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def sod_l1(fields: dict, t: float, xmax: float = 0.4) -> dict:
    """L1 errors (mean over particles with |x| < xmax of |q_i - q_exact(x_i)|) of rho, vel, P, u."""
    x = fields["pos"][:, 0]
    sel = np.abs(x) < xmax
    ex = sod_exact(x[sel], t)
    return {
        "rho": float(np.mean(np.abs(fields["rho"][sel] - ex.rho))),
        "vel": float(np.mean(np.abs(fields["vel"][sel, 0] - ex.vel))),
        "P": float(np.mean(np.abs(fields["P"][sel] - ex.P))),
        "u": float(np.mean(np.abs(fields["u"][sel] - ex.u))),
    }


def plot_sod(fields: dict, t: float, path: str | Path, title: str = "Sod shock tube") -> Path:
    """Density, velocity, pressure and internal energy against x with the exact solution."""
    plt = _pyplot()
    x = fields["pos"][:, 0]
    xs = np.linspace(-0.5, 0.5, 2001)
    ex = sod_exact(xs, t)
    l1 = sod_l1(fields, t)
    panels = [
        ("rho", fields["rho"], ex.rho, "density"),
        ("vel", fields["vel"][:, 0], ex.vel, "velocity"),
        ("P", fields["P"], ex.P, "pressure"),
        ("u", fields["u"], ex.u, "internal energy"),
    ]
    fig, axes = plt.subplots(2, 2, figsize=(11, 7.5), sharex=True)
    sel = np.abs(x) < 0.5
    for ax, (key, values, exact, label) in zip(axes.flat, panels, strict=True):
        ax.plot(x[sel], values[sel], ".", ms=2, color="C0", alpha=0.5, label="sphkit")
        ax.plot(xs, exact, "-", color="k", lw=1, label="exact")
        ax.set_ylabel(label)
        ax.set_title(f"L1 = {l1[key]:.4f} over |x| < 0.4", fontsize=9)
        ax.axvspan(-0.5, -0.4, color="0.92")
        ax.axvspan(0.4, 0.5, color="0.92")
    for ax in axes[1]:
        ax.set_xlabel("x")
    axes[0, 0].legend()
    fig.suptitle(f"{title}, t = {t:g}, N = {len(x)}")
    fig.tight_layout()
    return save_png(fig, path)


def radial_profile(r: np.ndarray, values: np.ndarray, rmax: float, bins: int = 50):
    """Bin centres and mean values of ``values`` in ``bins`` radial bins up to ``rmax``."""
    edges = np.linspace(0.0, rmax, bins + 1)
    idx = np.digitize(r, edges) - 1
    ok = (idx >= 0) & (idx < bins)
    sums = np.bincount(idx[ok], weights=values[ok], minlength=bins)
    counts = np.bincount(idx[ok], minlength=bins)
    with np.errstate(invalid="ignore"):
        mean = sums / counts
    return 0.5 * (edges[1:] + edges[:-1]), mean


def sedov_peak_radius(fields: dict, rmax: float = 0.5, bins: int = 50) -> float:
    """Radius of the peak of the binned density."""
    r = np.sqrt((fields["pos"] ** 2).sum(1))
    centres, rho = radial_profile(r, fields["rho"], rmax, bins)
    return float(centres[np.nanargmax(rho)])


def plot_sedov(
    fields: dict, t: float, path: str | Path, gamma: float = 5.0 / 3.0, energy: float = 1.0
) -> Path:
    """Density, radial velocity and pressure against r with the Sedov-Taylor solution."""
    plt = _pyplot()
    pos, vel = fields["pos"], fields["vel"]
    dim = pos.shape[1]
    r = np.sqrt((pos**2).sum(1))
    vr = (pos * vel).sum(1) / np.maximum(r, 1e-300)
    rs = np.linspace(1e-4, 0.5, 1000)
    ex = sedov_exact(rs, t, E=energy, rho0=1.0, gamma=gamma, dim=dim)
    peak = sedov_peak_radius(fields)
    fig, axes = plt.subplots(1, 3, figsize=(15, 4.5))
    for ax, values, exact, label in zip(
        axes,
        (fields["rho"], vr, fields["P"]),
        (ex.rho, ex.vel, ex.P),
        ("density", "v_r", "pressure"),
        strict=True,
    ):
        sample = np.random.default_rng(0).permutation(len(r))[:20000]
        ax.plot(r[sample], values[sample], ".", ms=1, color="C0", alpha=0.3, label="particles")
        centres, mean = radial_profile(r, values, 0.5)
        ax.plot(centres, mean, "o-", ms=3, color="C1", lw=1, label="binned mean")
        ax.plot(rs, exact, "-", color="k", lw=1, label="Sedov-Taylor")
        ax.set_xlabel("r")
        ax.set_ylabel(label)
        ax.set_xlim(0, 0.5)
    axes[0].axvline(ex.shock_radius, color="k", ls=":", lw=1)
    axes[0].set_title(f"peak r = {peak:.4f}, shock radius {ex.shock_radius:.4f}", fontsize=9)
    axes[0].legend(fontsize=8)
    fig.suptitle(f"Sedov-Taylor blast, {dim}D, t = {t:g}, N = {len(r)}")
    fig.tight_layout()
    return save_png(fig, path)
