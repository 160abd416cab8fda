"""The progress bar of a run (tqdm): simulation time as the measure of progress, with the step
count, dt and tqdm's estimate of the time left."""

from __future__ import annotations

import contextlib
import sys
from collections.abc import Iterator


class _Bar:
    def __init__(self, bar, t_start: float):
        self._bar, self._shown = bar, t_start

    def show(self, time: float, steps: int, dt: float) -> None:
        """Move the bar to ``time`` and show the step count and next dt."""
        if self._bar is None:
            return
        self._bar.set_postfix_str(f"t = {time:.5g}, steps = {steps}, dt = {dt:.3g}", refresh=False)
        self._bar.update(time - self._shown)
        self._shown = time

    def write(self, line: str) -> None:
        """Print a line above the bar (or plainly, without one)."""
        if self._bar is None:
            print(line)
        else:
            self._bar.write(line)


@contextlib.contextmanager
def progress_bar(
    t_start: float, t_end: float, enabled: bool | None = True, file=None
) -> Iterator[_Bar]:
    """A tqdm bar over simulation time ``[t_start, t_end]``; ``enabled=None`` shows it only on a
    terminal, ``False`` never."""
    if enabled is False:
        yield _Bar(None, t_start)
        return
    from tqdm import tqdm

    bar = tqdm(
        total=t_end,
        initial=t_start,
        file=file or sys.stderr,
        disable=None if enabled is None else False,
        bar_format="{l_bar}{bar}| {elapsed}<{remaining}, {postfix}",
        mininterval=0.5,
        desc="sphkit",
        dynamic_ncols=True,
    )
    try:
        yield _Bar(None if bar.disable else bar, t_start)
    finally:
        bar.close()
