"""Cold compile and warm load time of the compiled controller kernels.

Runs ``python -m taskprio.priority.compiled`` in a fresh process with an empty numba cache
(a temporary ``NUMBA_CACHE_DIR``), then a second process on the same cache that loads the
kernels and takes one single step and one batch step (the cache hit), and prints CPU and wall
seconds of each, with the load average. Per-kernel figures come from ``--per-kernel`` (one
process timing the single step, the serial batch and the parallel batch in turn).

Usage: ``python benchmarks/compile_time.py [--per-kernel] [--cache DIR] [--json FILE]``
(``--cache``: compile into the new folder DIR and keep it, e.g. to time the kernels with
``NUMBA_CACHE_DIR=DIR python benchmarks/controller_step.py`` afterwards)
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import subprocess
import sys
import tempfile
import time

_WARM = """
import time, numpy as np
t0 = time.perf_counter()
from taskprio import TaskPriority
from taskprio.robots import turtlebot_swiftpro
from taskprio.tasks import PositionTask
c = TaskPriority(turtlebot_swiftpro(), [PositionTask([1.0, 0.0, -0.2])])
c.step(np.zeros(7))
c.batch(2).step(np.zeros((2, 7)))
assert c.active_backend == "compiled"
print(f"{time.perf_counter() - t0:.3f}")
"""

_PER_KERNEL = """
import resource, time, numpy as np
def cpu():
    r = resource.getrusage(resource.RUSAGE_SELF)
    return r.ru_utime + r.ru_stime
from taskprio import TaskPriority
from taskprio.priority import compiled
from taskprio.robots import turtlebot_swiftpro
from taskprio.tasks import PositionTask
out = {}
t0, c0 = time.perf_counter(), cpu()
compiled.load_kernels()  # (the single step and the step compile as the module loads)
c = TaskPriority(turtlebot_swiftpro(), [PositionTask([1.0, 0.0, -0.2])])
c.step(np.zeros(7))
out["single step"] = (cpu() - c0, time.perf_counter() - t0)
Q = np.zeros((2, 7))
for name, run in (("batch_serial", lambda: c.batch(2).step(Q)),
                  ("batch_parallel",
                   lambda: compiled.TaskPriorityBatch(c, 2, parallel_min=1).step(Q))):
    t0, c0 = time.perf_counter(), cpu()
    run()
    out[name] = (cpu() - c0, time.perf_counter() - t0)
for name, (cs, ws) in out.items():
    print(f"{name}: {cs:.1f} s CPU, {ws:.1f} s wall")
"""


def _children_cpu() -> float:
    r = resource.getrusage(resource.RUSAGE_CHILDREN)
    return r.ru_utime + r.ru_stime


def _run(args: list[str], env: dict[str, str]) -> tuple[float, float, str]:
    c0, t0 = _children_cpu(), time.perf_counter()
    done = subprocess.run(args, env=env, capture_output=True, text=True, check=True)
    return _children_cpu() - c0, time.perf_counter() - t0, done.stdout + done.stderr


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--per-kernel", action="store_true",
                        help="also time each kernel's compile in one fresh process")
    parser.add_argument("--cache", help="compile into this new (or empty) folder and keep it")
    parser.add_argument("--json", help="write the figures to this file")
    opts = parser.parse_args()
    if opts.cache and os.path.isdir(opts.cache) and os.listdir(opts.cache):
        parser.error(f"--cache {opts.cache!r} is not empty: the compile would not be cold")
    figures: dict[str, float] = {"load_average_1min": os.getloadavg()[0]}
    with tempfile.TemporaryDirectory(prefix="taskprio-numba-") as scratch:
        cache = opts.cache or scratch
        env = {**os.environ, "NUMBA_CACHE_DIR": cache}
        cpu, wall, _ = _run([sys.executable, "-m", "taskprio.priority.compiled"], env)
        figures.update(cold_cpu_s=cpu, cold_wall_s=wall)
        print(f"cold compile (python -m taskprio.priority.compiled): {cpu:.1f} s CPU, "
              f"{wall:.1f} s wall")
        cpu, wall, text = _run([sys.executable, "-c", _WARM], env)
        figures.update(warm_cpu_s=cpu, warm_wall_s=wall, warm_inner_s=float(text.split()[-1]))
        print(f"second process (cache hit, imports + one step + one batch step): "
              f"{cpu:.2f} s CPU, {wall:.2f} s wall ({text.split()[-1]} s after start)")
    if opts.per_kernel:
        with tempfile.TemporaryDirectory(prefix="taskprio-numba-") as cache:
            env = {**os.environ, "NUMBA_CACHE_DIR": cache}
            _, _, text = _run([sys.executable, "-c", _PER_KERNEL], env)
            print("per kernel, fresh cache:\n" + "\n".join(
                "  " + line for line in text.splitlines() if " s CPU" in line))
    figures["load_average_1min_after"] = os.getloadavg()[0]
    print(f"load average: {figures['load_average_1min']:.1f} before, "
          f"{figures['load_average_1min_after']:.1f} after")
    if opts.json:
        with open(opts.json, "w") as fh:
            json.dump(figures, fh, indent=2)
    return 0


if __name__ == "__main__":
    sys.exit(main())
