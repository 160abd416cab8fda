"""Plot every kernel and its derivative in 1, 2 and 3 dimensions."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..io.atomic import save_png
from ..kernels import Kernel, kernel_names


def plot_kernels(path: str | Path) -> Path:
    """Write a PNG of ``W(r, 1)`` and ``dW/dr`` for every kernel in 1, 2, 3D; returns the path."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(2, 3, figsize=(13, 7), sharex=True)
    for col, dim in enumerate((1, 2, 3)):
        for name in kernel_names():
            k = Kernel(name, dim)
            r = np.linspace(0.0, 1.1 * k.support if k.support > 1 else 1.1, 400)
            axes[0, col].plot(r, k.w(r, 1.0), label=name)
            axes[1, col].plot(r, k.dw(r, 1.0), label=name)
        axes[0, col].set_title(f"{dim}D, support radius h = 1")
        axes[1, col].set_xlabel("r / h")
    axes[0, 0].set_ylabel("W(r, h)")
    axes[1, 0].set_ylabel("dW/dr")
    axes[0, 2].legend(fontsize=8)
    fig.tight_layout()
    return save_png(fig, path)
