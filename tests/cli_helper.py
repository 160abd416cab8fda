"""The ``sphkit`` command line run as a user runs it, for the CLI tests."""

import subprocess
import sys


def cli(*args, cwd):
    """``python -m sphkit.cli ARGS`` in ``cwd``; the completed process (text output)."""
    return subprocess.run(
        [sys.executable, "-m", "sphkit.cli", *map(str, args)],
        cwd=cwd,
        capture_output=True,
        text=True,
    )
