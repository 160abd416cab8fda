"""``python -m sphkit``: the command line (``python -m mpi4py -m sphkit run ...`` under MPI)."""

import sys

from .cli import main

sys.exit(main())
