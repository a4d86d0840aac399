"""A finite journal bearing with an axial feed groove and JFO cavitation.

The setup lives in taichi_lube.demo (it is also what ``taichi-lube run`` shows until the
engine cycle exists); this script runs it on a grid of your choice:

    python examples/journal_bearing.py [NX NY]
"""

import sys

from taichi_lube.demo import CASE, main, run, setup  # noqa: F401

if __name__ == "__main__":
    nx, ny = (int(a) for a in sys.argv[1:3]) if len(sys.argv) >= 3 else (128, 33)
    main(nx, ny)
