"""sphkit on many ranks with MPI (``pip install sphkit[mpi]``: mpi4py and an MPI library).

Run a script with ``mpiexec -n 4 python -m mpi4py script.py``; :class:`Simulation` takes the
arguments of :class:`sphkit.Simulation` and a communicator, and gives the same bits on any
number of ranks.
"""

from .simulation import Simulation

__all__ = ["Simulation"]
