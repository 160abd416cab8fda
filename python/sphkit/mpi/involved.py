"""The particles of a domain (owned, then halo copies) that a pass over the computed ones can
touch. With individual time steps few particles are active in most sub-steps; handing the
core's passes only those within reach of the active ones (``_core.domain_involved``, a cell
grid) keeps a sub-step's cost near the work it does. The passes sum each particle's own
neighbours in the order of their global ids, so a superset of the reachable particles gives the
same bits as the whole domain.
"""

from __future__ import annotations

import numpy as np

from .. import _core


class Involved:
    """A pass's share of a domain of ``n_own`` owned particles and ``n_halo`` halo copies:
    the domain indices ``sel`` (ascending; None: all of them), of which ``computed`` marks the
    owned ones computed."""

    def __init__(self, sel, n_own: int, n_halo: int, computed: np.ndarray):
        self.n_own, self.n = n_own, n_own + n_halo
        self.computed = computed
        if sel is None:
            self.sel, self.own, self.away = None, None, None
            self.mine = computed
        else:
            sel = sel.astype(np.int64)
            split = int(np.searchsorted(sel, n_own))
            self.sel, self.own, self.away = sel, sel[:split], sel[split:] - n_own
            self.mine = computed[self.own]

    @classmethod
    def everything(cls, n_own: int, n_halo: int):
        """The whole domain, every owned particle computed."""
        return cls(None, n_own, n_halo, np.ones(n_own, dtype=bool))

    @classmethod
    def select(cls, dim, pos, halo_pos, computed, gather, scatter=None, boxsize=None):
        """The particles within ``gather`` (per domain particle, read where computed) of a
        computed one, or with a computed one within their ``scatter``; everything where all
        owned particles are computed."""
        n_own, n_halo = len(pos), len(halo_pos)
        if computed.all():
            return cls(None, n_own, n_halo, computed)
        if not computed.any():  # nothing to compute: one particle keeps the passes' trees whole
            return cls(np.arange(min(1, n_own + n_halo)), n_own, n_halo, computed)
        every = np.concatenate([pos, halo_pos]) if n_halo else pos
        mask = np.zeros(n_own + n_halo, dtype=bool)
        mask[:n_own] = computed
        sel = _core.domain_involved(
            dim,
            np.ascontiguousarray(every, dtype=np.float64).ravel(),
            mask,
            np.ascontiguousarray(gather, dtype=np.float64),
            None if scatter is None else np.ascontiguousarray(scatter, dtype=np.float64),
            boxsize,
        )
        return cls(sel, n_own, n_halo, computed)

    def local(self, fields: dict, halo: dict, names) -> dict:
        """The fields ``names`` of the pass's particles (flat, contiguous) and ``owned``."""
        out = {}
        for k in names:
            if self.sel is None:
                v = np.concatenate([fields[k], halo[k]]) if len(halo[k]) else fields[k]
            else:
                v = np.concatenate([fields[k][self.own], halo[k][self.away]])
            out[k] = np.ascontiguousarray(v).ravel()
        n_here = len(out["mass"])
        owned = np.zeros(n_here, dtype=bool)
        owned[: len(self.mine)] = self.mine
        out["owned"] = owned
        return out

    def of_computed(self, values: np.ndarray) -> np.ndarray:
        """A pass's per-particle result (its particles first, owned then halo, rows for
        vectors) at the computed particles, in their order."""
        n_here = self.n_own if self.sel is None else len(self.own)
        return values[:n_here][self.mine]

    def merged(self, old: np.ndarray, values: np.ndarray) -> np.ndarray:
        """``old`` (one entry per owned particle) with the computed ones from ``values``."""
        new = self.of_computed(values)
        if self.computed.all():
            return new.copy()
        out = old.copy()
        out[self.computed] = new
        return out

    def domain(self, values: np.ndarray) -> np.ndarray:
        """A per-particle result over the whole domain (zero where the pass had none)."""
        if self.sel is None:
            return values
        out = np.zeros(self.n, dtype=values.dtype)
        out[self.sel] = values
        return out

    def domain_index(self, j: np.ndarray) -> np.ndarray:
        """The pass's particle numbers ``j`` as domain indices."""
        return j.astype(np.int64) if self.sel is None else self.sel[j.astype(np.int64)]
