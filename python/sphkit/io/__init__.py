"""Input and output: parameter files, snapshots in SWIFT's HDF5 layout, IC files, restart files,
atomic file writes."""

from .atomic import atomic_path
from .ics import write_ics
from .snapshot import Snapshot, SnapshotError, load
from .swift import write_snapshot

__all__ = ["Snapshot", "SnapshotError", "atomic_path", "load", "write_ics", "write_snapshot"]
