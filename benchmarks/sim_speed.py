"""Real-time factor of the simulators and the cost of one camera image.

Runs a 10 Hz control loop (a zeta command, then ``advance(0.1)``) on a small world with
boxes and walls and reports:

* ``mujoco_rtf``: simulated / wall-clock time of :class:`MujocoSim` without images,
* ``mujoco_rtf_camera``: the same with one 640 x 480 camera image per control step,
* ``kinematic_rtf``: the kinematic simulator (``None`` when it is not available),
* ``render_ms``: wall-clock milliseconds of one 640 x 480 camera image.

Usage::

    python benchmarks/sim_speed.py [--seconds 20] [--json FILE]
"""

from __future__ import annotations

import argparse
import json
import math
import time
from collections.abc import Callable

import numpy as np

from taskprio.sim.world import Box, Wall, World

CONTROL_DT = 0.1


def bench_world() -> World:
    """Three marked boxes and a square room of 4 walls (NED)."""
    boxes = tuple(
        Box.on_floor(f"box{i}", 1.0 + 0.5 * i, 0.4 * (-1) ** i, marker_id=i) for i in range(3)
    )
    walls = (
        Wall((-2.0, -3.0), (4.0, -3.0)),
        Wall((4.0, -3.0), (4.0, 3.0)),
        Wall((4.0, 3.0), (-2.0, 3.0)),
        Wall((-2.0, 3.0), (-2.0, -3.0)),
    )
    return World(boxes=boxes, walls=walls, seed=1)


def run_loop(sim: object, seconds: float, per_step: Callable[[object], None] | None = None
             ) -> float:
    """Real-time factor of ``seconds`` of simulated time at 10 Hz control."""
    steps = round(seconds / CONTROL_DT)
    t0 = time.perf_counter()
    for k in range(steps):
        t = k * CONTROL_DT
        zeta = np.array([0.2, 0.5 * math.sin(0.5 * t), 0.3 * math.sin(t), 0.2 * math.cos(t),
                         -0.2 * math.cos(t), 0.0])
        sim.command_zeta(zeta)  # type: ignore[attr-defined]
        sim.advance(CONTROL_DT)  # type: ignore[attr-defined]
        if per_step is not None:
            per_step(sim)
    return steps * CONTROL_DT / (time.perf_counter() - t0)


def main(argv: list[str] | None = None) -> dict[str, float | None]:
    """Run the benchmark, print the numbers and return them."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--seconds", type=float, default=20.0, help="simulated time per run, s")
    parser.add_argument("--json", metavar="FILE", help="also write the numbers to FILE")
    args = parser.parse_args(argv)
    if not args.seconds > 0:
        parser.error(f"--seconds must be positive, got {args.seconds}")

    from taskprio.sim.mujoco import MujocoSim

    world = bench_world()
    results: dict[str, float | None] = {}
    sim = MujocoSim(world, render=False)
    results["mujoco_rtf"] = run_loop(sim, args.seconds)
    sim.close()

    sim = MujocoSim(world, render=True)
    sim.camera_image()  # create the renderer outside the timing
    results["mujoco_rtf_camera"] = run_loop(sim, args.seconds / 4, lambda s: s.camera_image())
    n = 30
    t0 = time.perf_counter()
    for _ in range(n):
        sim.camera_image()
    results["render_ms"] = 1000 * (time.perf_counter() - t0) / n
    sim.close()

    try:
        from taskprio.sim.kinematic import KinematicSim
    except ImportError:
        results["kinematic_rtf"] = None
    else:
        results["kinematic_rtf"] = run_loop(KinematicSim(world), args.seconds)

    for key in ("mujoco_rtf", "mujoco_rtf_camera", "kinematic_rtf", "render_ms"):
        value = results[key]
        unit = " ms" if key == "render_ms" else "x real time"
        print(f"{key:18s} {'n/a' if value is None else f'{value:10.1f}{unit}'}")
    if args.json:
        with open(args.json, "w", encoding="utf-8") as fh:
            json.dump(results, fh, indent=2)
    return results


if __name__ == "__main__":
    main()
