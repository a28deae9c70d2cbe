"""``python -m taskprio.priority.compiled``: compile the kernels ahead and say where they are
cached (``make setup`` runs it)."""

import sys
import time

from taskprio.priority import compiled

if __name__ == "__main__":
    if not compiled.available():
        print("taskprio: numba is not installed; the Python controller runs", file=sys.stderr)
        sys.exit(0)
    t0 = time.perf_counter()
    compiled.load_kernels()
    print(f"taskprio: controller kernels ready in {time.perf_counter() - t0:.1f} s "
          f"(cache: {compiled.cache_dir()})")
