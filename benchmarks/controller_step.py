"""Time one controller step of the task-H hierarchy: Python reference, compiled backend and
textbook Algorithm 2 side by side, and a batch of 10,000 robots (mink too when installed).

Usage: ``python benchmarks/controller_step.py [--json FILE] [--repeat N]`` (``taskprio bench``
runs every figure); the implementation is :mod:`taskprio.benchmark`.
"""

import sys

from taskprio.benchmark import main

if __name__ == "__main__":
    sys.exit(main(sections=("controller", "batch", "mink")))
