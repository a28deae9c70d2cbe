"""mink (``pip install 'taskprio[bench]'``) on the nearest equivalent problem, against the
compiled and Python controllers in the same run: a holonomic stand-in of this robot with the
same arm, an EE position task and the same limits.

Usage: ``python benchmarks/compare_mink.py [--json FILE] [--repeat N]``; the implementation
is :mod:`taskprio.benchmark`.
"""

import sys

from taskprio.benchmark import main, mink_available

if __name__ == "__main__":
    if not mink_available():
        print("mink is not installed: pip install 'taskprio[bench]'", file=sys.stderr)
    sys.exit(main(sections=("controller", "mink")))
