"""Time one controller step of the Task H hierarchy against textbook Algorithm 2.

Usage: ``python benchmarks/controller_step.py [--json FILE] [--repeat N]`` (the same as
``taskprio bench``); the implementation is :mod:`taskprio.benchmark`.
"""

import sys

from taskprio.benchmark import main

if __name__ == "__main__":
    sys.exit(main())
