"""Domain decomposition: a Morton key per particle, contiguous key ranges per rank split by
measured cost.

Everything here is integer arithmetic on data every rank holds alike (the keys' integer cells,
the global cost histogram summed as integers), so every rank computes the same split.
"""

from __future__ import annotations

import numpy as np

#: Bits of the key per axis (the key has ``dim * BITS[dim]`` bits).
BITS = {1: 48, 2: 31, 3: 21}
#: Bits of the key's prefix that the cost histogram bins (65536 bins).
HIST_BITS = 16
#: Re-split when the most loaded rank carries more than this fraction above the mean cost.
IMBALANCE = 0.1


def _spread2(x: np.ndarray) -> np.ndarray:
    """Bits of ``x`` (< 2^31) moved to the even positions."""
    x = x & np.uint64(0x7FFFFFFF)
    for shift, mask in (
        (16, 0x0000FFFF0000FFFF),
        (8, 0x00FF00FF00FF00FF),
        (4, 0x0F0F0F0F0F0F0F0F),
        (2, 0x3333333333333333),
        (1, 0x5555555555555555),
    ):
        x = (x | (x << np.uint64(shift))) & np.uint64(mask)
    return x


def _spread3(x: np.ndarray) -> np.ndarray:
    """Bits of ``x`` (< 2^21) moved to every third position."""
    x = x & np.uint64(0x1FFFFF)
    for shift, mask in (
        (32, 0x1F00000000FFFF),
        (16, 0x1F0000FF0000FF),
        (8, 0x100F00F00F00F00F),
        (4, 0x10C30C30C30C30C3),
        (2, 0x1249249249249249),
    ):
        x = (x | (x << np.uint64(shift))) & np.uint64(mask)
    return x


def morton_keys(pos: np.ndarray, lo: np.ndarray, length: np.ndarray) -> np.ndarray:
    """Morton (Z-order) keys of ``pos`` in the box ``[lo, lo + length)``: interleaved bits of
    the integer cells ``floor((x - lo) / length * 2^BITS)``."""
    n, dim = pos.shape
    bits = BITS[dim]
    scale = float(2**bits)
    cells = np.floor((pos - lo) / length * scale)
    cells = np.clip(cells, 0, scale - 1).astype(np.uint64)
    if dim == 1:
        return cells[:, 0]
    spread = _spread2 if dim == 2 else _spread3
    key = np.zeros(n, dtype=np.uint64)
    for a in range(dim):
        key |= spread(cells[:, a]) << np.uint64(a)
    return key


def prefix(keys: np.ndarray, dim: int) -> np.ndarray:
    """The histogram bin of each key: its leading ``HIST_BITS`` bits."""
    return (keys >> np.uint64(dim * BITS[dim] - HIST_BITS)).astype(np.int64)


def split(hist: np.ndarray, size: int) -> np.ndarray:
    """First bin of each rank (``size + 1`` edges): rank r takes the bins whose cumulative cost
    before them lies in ``[r, r + 1) * total / size``."""
    cum = np.concatenate([[0], np.cumsum(hist, dtype=np.int64)])
    total = int(cum[-1])
    edges = np.zeros(size + 1, dtype=np.int64)
    for r in range(1, size):
        # first bin b with cum[b] * size >= r * total (integers, exact)
        edges[r] = int(np.searchsorted(cum[:-1] * size, r * total, side="left"))
    edges[size] = len(hist)
    return np.maximum.accumulate(edges)


def imbalance(hist: np.ndarray, edges: np.ndarray) -> float:
    """The most loaded rank's cost over the mean, minus 1, for the split ``edges``."""
    cum = np.concatenate([[0], np.cumsum(hist, dtype=np.int64)])
    loads = cum[edges[1:]] - cum[edges[:-1]]
    mean = cum[-1] / len(loads)
    return float(loads.max() / mean - 1.0) if mean > 0 else 0.0


def owners(bins: np.ndarray, edges: np.ndarray) -> np.ndarray:
    """The rank owning each histogram bin under the split ``edges``."""
    return np.searchsorted(edges[1:], bins, side="right").astype(np.int64)
