"""Moving particles between ranks: migration to their owners and halo copies, as dicts of
numpy arrays (one entry per field) sent with one all-to-all each."""

from __future__ import annotations

import numpy as np

from .. import _core


def subset(fields: dict, index) -> dict:
    """The particles ``index`` of every field."""
    return {k: v[index] for k, v in fields.items()}


def concat(parts: list[dict], template: dict) -> dict:
    """The fields of ``parts`` one after another (the field set and dtypes of ``template``)."""
    out = {}
    for k, v in template.items():
        chunks = [p[k] for p in parts if len(p[k])]
        out[k] = np.concatenate(chunks) if chunks else v[:0].copy()
    return out


def alltoall(comm, outgoing: list[dict], template: dict) -> dict:
    """Send ``outgoing[r]`` to rank r; the particles received, in rank order."""
    return concat(comm.alltoall(outgoing), template)


def migrate(comm, fields: dict, dest: np.ndarray) -> dict:
    """Particles to the ranks ``dest``: each rank keeps its own and receives the others'."""
    if comm.size == 1:
        return fields
    order = np.argsort(dest, kind="stable")
    bounds = np.searchsorted(dest[order], np.arange(comm.size + 1))
    out = [subset(fields, order[bounds[r] : bounds[r + 1]]) for r in range(comm.size)]
    return alltoall(comm, out, fields)


def box_box_gap2(a, b, boxsize) -> float:
    """Squared distance between the boxes ``a`` and ``b`` (periodic: nearest images)."""
    (alo, ahi), (blo, bhi) = a, b
    g = np.maximum(np.maximum(blo - ahi, alo - bhi), 0.0)
    if boxsize is not None:
        length = np.asarray(boxsize)
        for shift in (length, -length):
            g = np.minimum(g, np.maximum(np.maximum(blo + shift - ahi, alo - bhi - shift), 0.0))
    return float((g * g).sum())


def halo(comm, fields: dict, boxes: list, reach: np.ndarray, own_reach=None, boxsize=None) -> dict:
    """The halo of this rank: every other rank's particles within ``reach[r]`` of that rank's
    box ``boxes[r] = (lo, hi)`` (or, with ``own_reach``, within their own reach of it).
    Particles may go to several ranks; none is sent to its own. Only ranks whose boxes come
    within reach of this rank's box are tested particle by particle (the others are far)."""
    empty = subset(fields, slice(0, 0))
    if comm.size == 1:
        return empty
    out = []
    pos = fields["pos"]
    dim = pos.shape[1]
    flat = np.ascontiguousarray(pos, dtype=np.float64).ravel()
    # the box of what this rank sends (its boxes[rank] may hold only the particles it
    # computes now)
    bounds = _core.domain_bounds(dim, flat)
    mine = None if bounds is None else (np.array(bounds[0]), np.array(bounds[1]))
    own_max = float(own_reach.max()) if own_reach is not None and len(own_reach) else 0.0
    if own_reach is not None:
        own_reach = np.ascontiguousarray(own_reach, dtype=np.float64)
    for r in range(comm.size):
        lo, hi = boxes[r]
        if r == comm.rank or not np.all(lo <= hi) or mine is None:
            out.append(empty)
            continue
        far = max(reach[r], own_max)
        if box_box_gap2(mine, boxes[r], boxsize) >= far * far:
            out.append(empty)
            continue
        # (in the core: numpy's passes over the (n, dim) rows cost more than the exchange)
        near = _core.domain_near_box(
            dim,
            flat,
            list(map(float, lo)),
            list(map(float, hi)),
            float(reach[r]),
            own_reach,
            boxsize,
        )
        out.append(subset(fields, near))
    return alltoall(comm, out, fields)
