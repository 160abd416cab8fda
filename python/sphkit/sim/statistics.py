"""The record of a run: ``statistics.csv`` (one row per step) and the short log ``run.log``."""

from __future__ import annotations

import csv
import time as _time
from pathlib import Path

from ..io.atomic import atomic_path

#: Columns of statistics.csv, in order.
COLUMNS = (
    "step",
    "time",
    "dt",
    "active",
    "updates",
    "kinetic",
    "internal",
    "total",
    "momentum_x",
    "momentum_y",
    "momentum_z",
    "mass",
    "wall_seconds",
    "bins",
)


def block_share(hist) -> float:
    """The share of particle updates that block (power-of-two) time steps would need, relative
    to a global step, for a histogram of particles per bin (the last bin the global step's)."""
    deepest = len(hist) - 1
    return float(sum(int(c) * 2.0 ** (k - deepest) for k, c in enumerate(hist)))


def diagnostics_row(sim, dt: float, wall: float, hist, active: int) -> list:
    """A row of :data:`COLUMNS` for the state of ``sim`` now: ``active`` particles were updated
    in the step; ``hist`` is the bin histogram (``bins``: particles per time bin, longest steps
    first, space-separated)."""
    time, mass, momentum, kinetic, internal = sim._core.last_diagnostics()
    return [
        sim.steps,
        time,
        dt,
        active,
        sim.updates,
        kinetic,
        internal,
        kinetic + internal,
        *momentum,
        mass,
        wall,
        " ".join(str(int(c)) for c in hist),
    ]


class Statistics:
    """Appends one row per step to ``statistics.csv``; floats are written exactly (repr)."""

    def __init__(self, path: Path, rows: int = 0):
        self.path = Path(path)
        if rows == 0:
            with atomic_path(self.path) as tmp:
                tmp.write_text(",".join(COLUMNS) + "\n")
        else:
            self._truncate(rows)
        self.rows = rows
        self._file = self.path.open("a", newline="")
        self._writer = csv.writer(self._file)

    def _truncate(self, rows: int) -> None:
        """Keep the header and the first ``rows`` rows (a restart continues from there)."""
        lines = self.path.read_text().splitlines(keepends=True) if self.path.exists() else []
        if len(lines) < rows + 1:
            raise ValueError(
                f"{self.path}: has {max(len(lines) - 1, 0)} rows, the restart file expects {rows}"
            )
        with atomic_path(self.path) as tmp:
            tmp.write_text("".join(lines[: rows + 1]))

    def append(self, row: list) -> None:
        """One row (see :func:`diagnostics_row`)."""
        self._writer.writerow([repr(v) if isinstance(v, float) else v for v in row])
        self.rows += 1

    def flush(self) -> None:
        """Put the rows so far on disk (before a restart file records their number)."""
        self._file.flush()

    def close(self) -> None:
        """Flush and close."""
        self._file.close()


class Log:
    """``run.log``: a line per event, time-stamped, appended (kept across restarts)."""

    def __init__(self, path: Path, echo=print):
        self.path, self.echo = Path(path), echo

    def __call__(self, message: str, echo: bool = True) -> None:
        stamp = _time.strftime("%Y-%m-%d %H:%M:%S")
        with self.path.open("a") as f:
            f.write(f"{stamp}  {message}\n")
        if echo and self.echo is not None:
            self.echo(message)
