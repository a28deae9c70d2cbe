"""Controller benchmarks, side by side in one run: the Python reference, the compiled backend,
a textbook Algorithm 2, a batch of 10,000 robots and mink on the nearest equivalent problem.

Hierarchy (the report's task H): an obstacle on the base (active), four joint limits, the EE
position. One step includes forward kinematics, every Jacobian, activations, the recursive
solve and the velocity scaling, through the public API (``TaskPriority.step``).

mink (``pip install 'taskprio[bench]'``) solves its QP on a holonomic stand-in of this robot:
planar base joints x, y, yaw and a serial arm with the Swift Pro's link lengths and joint
limits; an EE position task, configuration and velocity limits (``daqp``). One mink step is
``Configuration.update(q)`` (MuJoCo forward kinematics) + ``solve_ik``.

Run ``taskprio bench`` or::

    python benchmarks/controller_step.py [--json FILE] [--repeat N]
    python benchmarks/compare_mink.py [--json FILE] [--repeat N]

Figures (JSON keys): ``step_us`` (Python reference), ``compiled_step_us``, ``textbook_us``,
``mink_step_us`` (``null`` without mink), ``batch_robot_steps_per_s`` (N = 10,000; also
``batch_serial_robot_steps_per_s``; ``batch_serial_cpu_robot_steps_per_s`` counts CPU
time instead of wall time: what one core does, whatever else the machine runs), and the
ratios ``speedup`` (textbook / reference),
``compiled_speedup`` (reference / compiled) and ``mink_ratio`` (mink / the compiled step
``compiled_beside_mink_us`` timed in turn with it), ``load_average_before`` / ``_after``. Each
time is the median of ``repeat`` batches; ``*_range`` gives the fastest and slowest batch.
The batches of the figures compared (reference, compiled and textbook; parallel and
one-thread batch; mink and compiled) are taken in turn, so that each sees the same load of
a shared machine.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import sys
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np

from taskprio import TaskPriority
from taskprio.priority import textbook_step
from taskprio.robots import turtlebot_swiftpro
from taskprio.tasks import JointLimitTask, ObstacleTask, PositionTask

BATCH_N = 10_000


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


def time_us(fn: Callable[[], object], repeat: int, number: int) -> tuple[float, float, float]:
    """(median, fastest, slowest) over ``repeat`` batches of the time of one call, us."""
    fn()
    samples = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        for _ in range(number):
            fn()
        samples.append((time.perf_counter() - t0) / number * 1e6)
    return statistics.median(samples), min(samples), max(samples)


def time_interleaved(
    fns: dict[str, tuple[Callable[[], object], int]], repeat: int,
    cpu_us: dict[str, float] | None = None,
) -> dict[str, tuple[float, float, float]]:
    """:func:`time_us` of several functions (name: (function, calls per batch)), their
    batches taken in turn so that each sees the same load of a shared machine. ``cpu_us``,
    if given, receives the median CPU time of this process per call (all its threads)."""
    samples: dict[str, list[float]] = {name: [] for name in fns}
    cpu: dict[str, list[float]] = {name: [] for name in fns}
    for fn, _ in fns.values():
        fn()
    for _ in range(repeat):
        for name, (fn, number) in fns.items():
            c0 = time.process_time()
            t0 = time.perf_counter()
            for _ in range(number):
                fn()
            samples[name].append((time.perf_counter() - t0) / number * 1e6)
            cpu[name].append((time.process_time() - c0) / number * 1e6)
    if cpu_us is not None:
        cpu_us.update({name: statistics.median(v) for name, v in cpu.items()})
    return {name: (statistics.median(v), min(v), max(v)) for name, v in samples.items()}


def _put(out: dict, key: str, figures: tuple[float, float, float]) -> None:
    out[key] = figures[0]
    out[key.removesuffix("_us") + "_range_us" if key.endswith("_us") else key + "_range"] = [
        figures[1], figures[2]]


def controller_figures(repeat: int = 15) -> dict[str, object]:
    """Reference, compiled and textbook steps of the task-H hierarchy."""
    robot = turtlebot_swiftpro()
    tasks, q = task_h_hierarchy()
    reference = TaskPriority(robot, tasks, damping=0.05, backend="python")
    zeta = reference.step(q)
    if reference.last.activations[0] != 1.0:
        raise RuntimeError("benchmark configuration should activate the obstacle task")
    out: dict[str, object] = {}
    fns: dict[str, tuple[Callable[[], object], int]] = {
        "step_us": (lambda: reference.step(q), 400),
        "textbook_us": (lambda: textbook_step(robot, tasks, q, 0.05, reference.max_velocity),
                        100),
    }
    from taskprio.priority import compiled

    if compiled.available():
        fast = TaskPriority(robot, tasks, damping=0.05)
        if fast.active_backend != "compiled":
            raise RuntimeError("the compiled backend should run the task-H hierarchy")
        if not np.allclose(fast.step(q), zeta, rtol=1e-9, atol=1e-9):
            raise RuntimeError("compiled and reference steps differ")
        fns["compiled_step_us"] = (lambda: fast.step(q), 20_000)
    for key, figures in time_interleaved(fns, repeat).items():
        _put(out, key, figures)
    out["speedup"] = out["textbook_us"] / out["step_us"]
    if "compiled_step_us" in out:
        out["compiled_speedup"] = out["step_us"] / out["compiled_step_us"]
    else:
        out["compiled_step_us"] = None
    if not np.all(np.isfinite(zeta)):
        raise RuntimeError("non-finite controller output")
    return out


def batch_figures(n: int = BATCH_N, repeat: int = 7) -> dict[str, object]:
    """Robot-steps per second of a batch of ``n`` task-H robots (each its own state)."""
    from taskprio.priority import compiled

    if not compiled.available():
        return {"batch_robot_steps_per_s": None}
    robot = turtlebot_swiftpro()
    tasks, q = task_h_hierarchy()
    controller = TaskPriority(robot, tasks, damping=0.05)
    rng = np.random.default_rng(0)
    Q = q + rng.normal(0.0, 0.05, (n, 7))
    out: dict[str, object] = {"batch_n": n}
    targets = q[:3] + rng.uniform(-0.5, 0.5, (n, 3)) * [1, 1, 0.1]
    fns = {}
    for key, parallel_min in (("batch_robot_steps_per_s", compiled.batch.PARALLEL_MIN),
                              ("batch_serial_robot_steps_per_s", 10**12)):
        batch = compiled.TaskPriorityBatch(controller, n, parallel_min=parallel_min)
        batch.set_target("ee_position", targets)
        Z = np.empty((n, robot.nv))
        fns[key] = (lambda b=batch, Z=Z: b.step(Q, out=Z), max(1, 100_000 // n))
    # parallel and one-thread batches taken in turn: the same load for both
    cpu: dict[str, float] = {}
    for key, (med, fast, slow) in time_interleaved(fns, repeat, cpu).items():
        out[key] = n / med * 1e6
        out[key.removesuffix("_per_s") + "_range_per_s"] = [n / slow * 1e6, n / fast * 1e6]
    # what one core does when it runs only this (CPU time, not wall time: the figure a
    # busy machine's other processes do not change)
    out["batch_serial_cpu_robot_steps_per_s"] = n / cpu["batch_serial_robot_steps_per_s"] * 1e6
    from numba import get_num_threads, threading_layer

    out["batch_threads"] = get_num_threads()
    out["batch_threading_layer"] = threading_layer()
    return out


def mink_available() -> bool:
    import importlib.util

    return importlib.util.find_spec("mink") is not None


def standin_mjcf() -> str:
    """MJCF of the holonomic stand-in: planar base joints, the Swift Pro as a serial chain
    with the report's link lengths and joint limits, the cup tip as site ``ee`` (z up)."""
    from taskprio.robots.params import TURTLEBOT

    p, a = TURTLEBOT, TURTLEBOT.arm
    lo, hi = a.lower_limits, a.upper_limits
    return f"""
<mujoco model="turtlebot_swiftpro_standin">
  <compiler angle="radian"/>
  <worldbody>
    <body name="base">
      <joint name="x" type="slide" axis="1 0 0"/>
      <joint name="y" type="slide" axis="0 1 0"/>
      <joint name="yaw" type="hinge" axis="0 0 1"/>
      <geom type="cylinder" size="{p.body_radius} 0.05" mass="2"/>
      <body name="arm_base" pos="{p.arm_mount_x} 0 {p.arm_mount_height}">
        <joint name="q1" type="hinge" axis="0 0 1" range="{lo[0]} {hi[0]}"/>
        <geom type="cylinder" size="0.04 0.02" mass="0.3"/>
        <body name="shoulder" pos="{a.shoulder_offset} 0 {a.base_height}">
          <joint name="q2" type="hinge" axis="0 1 0" range="{lo[1]} {hi[1]}"/>
          <geom type="capsule" fromto="0 0 0 0 0 {a.lower_arm}" size="0.01" mass="0.2"/>
          <body name="elbow" pos="0 0 {a.lower_arm}">
            <joint name="q3" type="hinge" axis="0 1 0" range="{lo[2]} {hi[2]}"/>
            <geom type="capsule" fromto="0 0 0 {a.upper_arm} 0 0" size="0.01" mass="0.2"/>
            <body name="wrist" pos="{a.upper_arm + a.wrist_offset} 0 0">
              <joint name="q4" type="hinge" axis="0 0 1" range="{lo[3]} {hi[3]}"/>
              <geom type="cylinder" size="0.01 {a.cup_drop / 2}" pos="0 0 {-a.cup_drop / 2}"
                    mass="0.05"/>
              <site name="ee" pos="0 0 {-a.cup_drop}"/>
            </body>
          </body>
        </body>
      </body>
    </body>
  </worldbody>
</mujoco>
"""


def mink_figures(repeat: int = 15) -> dict[str, object]:
    """One mink IK step on the stand-in (``mink_step_us``), ``None`` without mink."""
    if not mink_available():
        return {"mink_step_us": None}
    import mink
    import mujoco

    model = mujoco.MjModel.from_xml_string(standin_mjcf())
    configuration = mink.Configuration(model)
    q = np.array([1.0, 0.0, 0.05, 1.2, -0.6, -0.3, 0.0])
    configuration.update(q)
    task = mink.FrameTask("ee", "site", position_cost=1.0, orientation_cost=0.0, gain=1.0)
    target = configuration.get_transform_frame_to_world("ee", "site").translation() + [
        0.3, 0.1, -0.05]
    task.set_target(mink.SE3.from_translation(target))
    max_velocity = dict(zip(("x", "y", "yaw", "q1", "q2", "q3", "q4"),
                            (0.5, 0.5, 1.5, 1.0, 1.0, 1.0, 1.0), strict=True))
    limits = [mink.ConfigurationLimit(model), mink.VelocityLimit(model, max_velocity)]
    dt = 0.01

    def step() -> np.ndarray:
        configuration.update(q)
        return mink.solve_ik(configuration, [task], dt, solver="daqp", damping=1e-3,
                             limits=limits)

    v = step()
    if not np.all(np.isfinite(v)):
        raise RuntimeError("mink returned a non-finite velocity")
    out: dict[str, object] = {"mink_version": _version("mink")}
    fns: dict[str, tuple[Callable[[], object], int]] = {"mink_step_us": (step, 200)}
    from taskprio.priority import compiled

    if compiled.available():  # the compiled step again, its batches between mink's
        robot = turtlebot_swiftpro()
        tasks, q_h = task_h_hierarchy()
        fast = TaskPriority(robot, tasks, damping=0.05)
        fns["compiled_beside_mink_us"] = (lambda: fast.step(q_h), 20_000)
    for key, figures in time_interleaved(fns, repeat).items():
        _put(out, key, figures)
    if "compiled_beside_mink_us" in out:
        out["mink_ratio"] = out["mink_step_us"] / out["compiled_beside_mink_us"]
    return out


def _version(package: str) -> str:
    from importlib.metadata import version

    return version(package)


def run(repeat: int = 15, sections: tuple[str, ...] = ("controller", "batch", "mink"),
        ) -> dict[str, object]:
    """Every figure of the chosen sections, measured in this one run."""
    out: dict[str, object] = {"load_average_before": list(os.getloadavg())}
    if "controller" in sections:
        out.update(controller_figures(repeat))
    if "batch" in sections:
        out.update(batch_figures(repeat=max(3, repeat // 2)))
    if "mink" in sections:
        out.update(mink_figures(repeat))
    out["load_average_after"] = list(os.getloadavg())
    return out


def report(result: dict[str, object]) -> str:
    """The figures as the lines ``taskprio bench`` prints."""
    def us(key: str) -> str:
        value = result.get(key)
        if value is None:
            return "n/a"
        lo, hi = result.get(key.removesuffix("_us") + "_range_us", [value, value])
        return f"{value:8.2f} us (median; {lo:.2f}-{hi:.2f})"

    lines = ["controller step, task-H hierarchy (obstacle, 4 joint limits, EE position):"]
    if "step_us" in result:
        lines += [f"  reference TaskPriority.step (Python) : {us('step_us')}",
                  f"  compiled  TaskPriority.step (numba)  : {us('compiled_step_us')}",
                  f"  textbook Algorithm 2                 : {us('textbook_us')}"]
        if result.get("compiled_speedup"):
            lines.append(f"  compiled speed-up over the reference : "
                         f"{result['compiled_speedup']:8.1f} x")
    if "mink_step_us" in result:
        version = result.get("mink_version", "not installed: pip install 'taskprio[bench]'")
        lines.append(f"  mink {version} (7-DoF stand-in, daqp) : {us('mink_step_us')}")
        if result.get("mink_ratio"):
            lines.append(f"  compiled is {result['mink_ratio']:.0f} x faster than mink (compiled "
                         f"{result['compiled_beside_mink_us']:.2f} us, timed in turn with mink)")
    if result.get("batch_robot_steps_per_s"):
        lo, hi = result["batch_robot_steps_range_per_s"]
        lines.append(f"batch of {result['batch_n']:,} robots "
                     f"({result['batch_threads']} threads, {result['batch_threading_layer']}): "
                     f"{result['batch_robot_steps_per_s'] / 1e6:.2f} M robot-steps/s "
                     f"({lo / 1e6:.2f}-{hi / 1e6:.2f}); one thread "
                     f"{result['batch_serial_robot_steps_per_s'] / 1e6:.2f} M, "
                     f"{result['batch_serial_cpu_robot_steps_per_s'] / 1e6:.2f} M per CPU second")
    if "load_average_before" in result:
        before, after = result["load_average_before"], result["load_average_after"]
        lines.append(f"load average (1, 5, 15 min) before {before[0]:.2f} {before[1]:.2f} "
                     f"{before[2]:.2f}, after {after[0]:.2f} {after[1]:.2f} {after[2]:.2f}")
    return "\n".join(lines)


def main(argv: list[str] | None = None, sections: tuple[str, ...] = ("controller", "batch",
                                                                      "mink")) -> int:
    parser = argparse.ArgumentParser(description=(__doc__ or "").splitlines()[0])
    parser.add_argument("--json", type=Path, help="write the figures to this JSON file")
    parser.add_argument("--repeat", type=int, default=15, help="number of timed batches")
    args = parser.parse_args(argv)
    result = run(repeat=max(1, args.repeat), sections=sections)
    print(report(result))
    if args.json:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps(result, indent=2) + "\n")
        print(f"wrote {args.json}")
    return 0


if __name__ == "__main__":
    sys.exit(main())

