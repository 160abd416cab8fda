"""Pictures of the flow: projections and slices of a snapshot (``sphkit plot``) and movies of a
run's snapshots (``sphkit movie``)."""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..io.atomic import save_png
from ..render import (
    AXES,
    AXIS_NAMES,
    particles_of,
    projected_mean,
    projection,
    region_of,
    slice,
)

#: Fields an image can show: density, or any per-particle scalar of the snapshot, or the speed.
DENSITY = "density"
FIELD_LABELS = {
    "density": "density",
    "u": "internal energy",
    "P": "pressure",
    "rho": "density",
    "speed": "speed",
    "alpha": "viscosity alpha",
    "h": "smoothing length",
}


@dataclass
class View:
    """What to draw: a field, projected along an axis or sliced at ``slice_at``."""

    field: str = DENSITY
    axis: int = 2
    slice_at: float | None = None
    region: tuple | None = None
    resolution: int = 512
    log: bool = False
    cmap: str = "viridis"

    @property
    def is_slice(self) -> bool:
        return self.slice_at is not None


def image_of(data, view: View) -> tuple[np.ndarray, tuple, str]:
    """The image of ``data`` (snapshot or Simulation), its region and the colour-bar label."""
    p = particles_of(data)
    if p.dim == 1:
        raise ValueError("images need 2D or 3D data (this snapshot is 1D: plot a profile)")
    axis = view.axis if p.dim == 3 else 2
    region = view.region if view.region is not None else region_of(p, axis)
    common = dict(region=region, resolution=view.resolution, axis=axis)
    unit = _units(data)
    if view.field in (DENSITY, "rho"):
        if view.is_slice:
            if p.dim != 3:
                raise ValueError("--slice needs 3D data")
            img = slice(p, z=view.slice_at, **common)
            label = f"density [{unit('mass', 'length^-3')}]"
        else:
            img = projection(p, **common)
            what = "surface density" if p.dim == 2 else "column density"
            label = f"{what} [{unit('mass', 'length^-2')}]"
        return img, region, label
    values = _field_values(p, view.field)
    name = FIELD_LABELS.get(view.field, view.field)
    if view.is_slice:
        img = slice(p, z=view.slice_at, values=values, normalise=True, **common)
        return img, region, f"{name} (slice)"
    img = projected_mean(p, values, **common)
    return img, region, f"{name} (mass-weighted projection)"


def _field_values(p, field: str) -> np.ndarray:
    if field == "speed":
        return np.sqrt(np.sum(p.fields["vel"] ** 2, axis=1))
    if field not in p.fields:
        have = sorted(k for k, v in p.fields.items() if np.ndim(v) == 1)
        raise ValueError(
            f"--field: unknown field {field!r}; have density, speed, {', '.join(have)}"
        )
    v = np.asarray(p.fields[field], dtype=float)
    if v.ndim != 1:
        raise ValueError(f"--field: {field!r} is a vector; use speed or a scalar field")
    return v


def _units(data):
    """A formatter of code units: ``[mass length^-2]`` with the cgs values where they are set."""
    units = getattr(data, "units", None) or {}
    cgs = {"mass": units.get("mass_cgs", 1.0), "length": units.get("length_cgs", 1.0)}

    def fmt(*parts: str) -> str:
        if all(v == 1.0 for v in cgs.values()):
            return "code units: " + " ".join(parts)
        out = []
        for part in parts:
            base, _, power = part.partition("^")
            cgs_unit = "g" if base == "mass" else "cm"
            out.append(f"({cgs[base]:.3g} {cgs_unit})" + (f"^{power}" if power else ""))
        return " ".join(out)

    return fmt


def _pyplot():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _norm(img: np.ndarray, log: bool, vmin=None, vmax=None):
    from matplotlib.colors import LogNorm, Normalize

    finite = img[np.isfinite(img)]
    if log:
        pos = finite[finite > 0]
        lo = vmin if vmin is not None else (pos.min() if pos.size else 1e-30)
        hi = vmax if vmax is not None else (pos.max() if pos.size else 1.0)
        return LogNorm(vmin=lo, vmax=max(hi, lo * 1.0001))
    lo = vmin if vmin is not None else (finite.min() if finite.size else 0.0)
    hi = vmax if vmax is not None else (finite.max() if finite.size else 1.0)
    return Normalize(vmin=lo, vmax=hi if hi > lo else lo + 1.0)


def _title(data, view: View) -> str:
    time = getattr(data, "time", None)
    axis = AXIS_NAMES[view.axis]
    how = f"slice {axis} = {view.slice_at:g}" if view.is_slice else f"projected along {axis}"
    head = f"t = {time:.4g}" if time is not None else ""
    return f"{head}, {how}" if head else how


def _draw(ax, img, region, norm, cmap):
    return ax.imshow(
        img, origin="lower", extent=region, norm=norm, cmap=cmap, interpolation="nearest"
    )


def _axis_labels(ax, data, view: View) -> None:
    ix, iy = AXES[view.axis] if data.dim == 3 else (0, 1)
    ax.set_xlabel(AXIS_NAMES[ix])
    ax.set_ylabel(AXIS_NAMES[iy])


def plot_image(data, view: View, out: str | Path) -> Path:
    """Draw ``view`` of ``data`` with a colour bar, axis labels and the time, to ``out`` (PNG)."""
    out = Path(out)
    _check_writable(out)
    img, region, label = image_of(data, view)
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(6.4, 5.4))
    im = _draw(ax, img, region, _norm(img, view.log), view.cmap)
    fig.colorbar(im, ax=ax, label=label)
    _axis_labels(ax, data, view)
    ax.set_title(_title(data, view))
    fig.tight_layout()
    return save_png(fig, out)


def make_movie(
    paths: list[Path], view: View, out: str | Path, fps: float = 8.0, progress=None
) -> Path:
    """All snapshots in ``paths`` to one animation with a fixed colour scale: GIF (Pillow) or,
    for ``.mp4``, MP4 through imageio-ffmpeg."""
    from ..io import load

    out = Path(out)
    if not paths:
        raise ValueError("no snapshots to animate")
    suffix = out.suffix.lower()
    if suffix not in (".gif", ".mp4"):
        raise ValueError(f"-o: the movie must be .gif or .mp4, got {out.name!r}")
    if suffix == ".mp4":
        try:
            import imageio_ffmpeg
        except ImportError:
            raise ValueError(
                "-o: MP4 needs imageio-ffmpeg (pip install imageio-ffmpeg); use .gif"
            ) from None
    _check_writable(out)
    snaps = [load(p) for p in paths]
    frames = []
    for k, snap in enumerate(snaps):
        frames.append(image_of(snap, view))
        if progress:
            progress(k + 1, len(snaps))
    stack = np.concatenate([f[0][np.isfinite(f[0])].ravel() for f in frames])
    norm = _norm(stack, view.log)  # one colour scale for every frame
    plt = _pyplot()
    from matplotlib import animation

    fig, ax = plt.subplots(figsize=(6.4, 5.4))
    img, region, label = frames[0]
    im = _draw(ax, img, region, norm, view.cmap)
    fig.colorbar(im, ax=ax, label=label)
    _axis_labels(ax, snaps[0], view)
    title = ax.set_title(_title(snaps[0], view))
    fig.tight_layout()

    def frame(k):
        im.set_data(frames[k][0])
        title.set_text(_title(snaps[k], view))
        return im, title

    anim = animation.FuncAnimation(fig, frame, frames=len(frames), blit=False)
    # the writers infer the format from the name: a hidden temporary with the same suffix
    tmp = out.with_name(f".{out.stem}.{os.getpid()}.partial{suffix}")
    try:
        if suffix == ".gif":
            anim.save(tmp, writer=animation.PillowWriter(fps=fps), dpi=100)
        else:
            plt.rcParams["animation.ffmpeg_path"] = imageio_ffmpeg.get_ffmpeg_exe()
            anim.save(tmp, writer=animation.FFMpegWriter(fps=fps), dpi=100)
        os.replace(tmp, out)
    finally:
        plt.close(fig)
        if tmp.exists():
            tmp.unlink()
    return out


def _check_writable(out: Path) -> None:
    """Fail before any work when the output's folder cannot be made or written."""
    folder = out.parent if str(out.parent) else Path(".")
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise OSError(
            exc.errno, f"cannot create the output folder ({exc.strerror})", str(folder)
        ) from None
    if not os.access(folder, os.W_OK):
        raise OSError(13, "the output folder is not writable", str(folder))
