"""``python -m taskprio.priority.compiled``: compile every kernel ahead (single step and
batch) and say where they are cached; ``make setup`` runs it."""

import sys
import time

import numpy as np

from taskprio.priority import compiled

if __name__ == "__main__":
    if not compiled.available():
        print("taskprio: numba is not installed; the Python controller runs", file=sys.stderr)
        sys.exit(0)
    t0 = time.perf_counter()
    compiled.load_kernels()
    from taskprio import TaskPriority
    from taskprio.robots import turtlebot_swiftpro
    from taskprio.tasks import PositionTask

    controller = TaskPriority(turtlebot_swiftpro(), [PositionTask([1.0, 0.0, -0.2])])
    Q = np.zeros((2, 7))
    controller.batch(2).step(Q)
    compiled.TaskPriorityBatch(controller, 2, parallel_min=1).step(Q)
    print(f"taskprio: controller kernels ready in {time.perf_counter() - t0:.1f} s "
          f"(cache: {compiled.cache_dir()})")
    from taskprio.priority.compiled import aot

    if aot.module_path(compiled.cache_dir()).is_file():
        sys.exit(0)
    t0 = time.perf_counter()
    print("taskprio: compiling the single step ahead of time (about 15-30 s), so that a new "
          "process needs no numba to start", file=sys.stderr, flush=True)
    try:
        path = aot.build(compiled.cache_dir())
    except Exception as exc:  # no C compiler, an old numba: the JIT kernels serve
        print(f"taskprio: not built ({type(exc).__name__}: {exc}); the JIT kernels are used",
              file=sys.stderr)
    else:
        print(f"taskprio: {path.name} built in {time.perf_counter() - t0:.1f} s")
