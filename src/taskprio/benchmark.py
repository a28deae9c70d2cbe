"""Time one full controller step of the Task H hierarchy, against a textbook Algorithm 2.

Hierarchy: an obstacle on the base (active), four joint limits, the EE position. One step
includes forward kinematics, every Jacobian, activations, the recursive solve and the
velocity scaling. Run ``taskprio bench`` or::

    python benchmarks/controller_step.py [--json FILE] [--repeat N]
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import time
from pathlib import Path

import numpy as np

from taskprio import TaskPriority
from taskprio.priority import textbook_step
from taskprio.robots import turtlebot_swiftpro
from taskprio.tasks import JointLimitTask, ObstacleTask, PositionTask


def task_h_hierarchy() -> tuple[list, np.ndarray]:
    """The tasks of the report's fig. 8 and a configuration where the obstacle is active."""
    tasks = [
        ObstacleTask([1.3, 0.1, -0.03], activation_radius=0.35, release_radius=0.45,
                     point="base", name="obstacle"),
        *(JointLimitTask(j) for j in ("q1", "q2", "q3", "q4")),
        PositionTask([1.3, 0.1, -0.06], gain=1.0, name="ee_position"),
    ]
    q = np.array([1.0, 0.0, 0.05, 1.2, -0.6, -0.3, 0.0])
    return tasks, q


def median_us(fn, repeat: int, number: int) -> float:
    """Median over ``repeat`` batches of the time of one call, microseconds."""
    fn()
    samples = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        for _ in range(number):
            fn()
        samples.append((time.perf_counter() - t0) / number * 1e6)
    return statistics.median(samples)


def run(repeat: int = 15, number: int = 400) -> dict[str, float]:
    """Measure both implementations; returns ``{"step_us", "textbook_us", "speedup"}``."""
    robot = turtlebot_swiftpro()
    tasks, q = task_h_hierarchy()
    controller = TaskPriority(robot, tasks, damping=0.05)
    reference = TaskPriority(robot, tasks, damping=0.05)  # same limits for the textbook
    zeta = controller.step(q)
    if controller.last.activations[0] != 1.0:
        raise RuntimeError("benchmark configuration should activate the obstacle task")
    step_us = median_us(lambda: controller.step(q), repeat, number)
    textbook_us = median_us(
        lambda: textbook_step(robot, tasks, q, 0.05, reference.max_velocity), repeat, number
    )
    if not np.all(np.isfinite(zeta)):
        raise RuntimeError("non-finite controller output")
    return {"step_us": step_us, "textbook_us": textbook_us, "speedup": textbook_us / step_us}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=(__doc__ or "").splitlines()[0])
    parser.add_argument("--json", type=Path, help="write the figures to this JSON file")
    parser.add_argument("--repeat", type=int, default=15, help="number of timed batches")
    args = parser.parse_args(argv)
    result = run(repeat=max(1, args.repeat))
    print("controller step (Task H hierarchy: obstacle, 4 joint limits, EE position)")
    print(f"  taskprio TaskPriority.step : {result['step_us']:8.1f} us (median)")
    print(f"  textbook Algorithm 2       : {result['textbook_us']:8.1f} us (median)")
    print(f"  speed-up                   : {result['speedup']:8.1f} x")
    if args.json:
        args.json.write_text(json.dumps(result, indent=2) + "\n")
        print(f"wrote {args.json}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
