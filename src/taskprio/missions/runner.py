"""Run a mission: build the world and the tree, tick it at the control rate, log everything.

Each run leaves a folder with ``run.mcap`` (ROS 2 message types), ``summary.json``, the
report's three plots (``errors.png``, ``velocities.png``, ``xy_path.png``), the tree
(``tree.txt``, ``tree.dot``) and, on request, ``video.mp4``. Ctrl-C and SIGTERM halt the
robot and end the run with a complete log and summary, also during start-up (see
:mod:`~taskprio.missions.interrupts`); the log survives even SIGKILL up to about the last
second (see :mod:`taskprio.logging`).
"""

from __future__ import annotations

import contextlib
import json
import math
import signal
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass
from datetime import datetime
from pathlib import Path
from typing import Any, TextIO

import numpy as np
import py_trees
from py_trees.common import Status

from taskprio.interface import RobotInterface
from taskprio.logging import RunLogger, topics
from taskprio.priority import compiled
from taskprio.sim import make_sim

from .context import MissionContext
from .interrupts import Interrupted, InterruptGuard, interrupt_guard
from .outcome import ObjectMonitor, placed_targets
from .scenario import Scenario
from .trees import build_tree

__all__ = ["MissionResult", "default_run_dir", "run_mission"]

_JOINT_NAMES = (*topics.ARM_JOINTS, *topics.WHEEL_JOINTS)


@dataclass(frozen=True)
class MissionResult:
    """What a run produced: the summary (also in ``summary.json``) and its folder."""

    summary: dict[str, Any]
    run_dir: Path

    @property
    def success(self) -> bool:
        return bool(self.summary["success"])


def default_run_dir(mission: str, root: Path = Path("runs")) -> Path:
    """``runs/<mission>-<date>-<time>`` (``D*`` becomes ``Dstar``)."""
    stamp = datetime.now().strftime("%Y%m%d-%H%M%S")
    return root / f"{mission.replace('*', 'star')}-{stamp}"


def run_mission(
    scenario: Scenario,
    sim: str = "kinematic",
    out_dir: str | Path | None = None,
    seed: int | None = None,
    video: bool = False,
    quiet: bool = False,
    out: TextIO | None = None,
    make_plots: bool = True,
    robot: RobotInterface | None = None,
    on_tick: Callable[[MissionContext], None] | None = None,
) -> MissionResult:
    """Run ``scenario`` in simulator ``sim`` (``"kinematic"`` or ``"mujoco"``).

    Args:
        scenario: the mission's scenario (see :func:`~taskprio.missions.load_scenario`).
        sim: simulator kind.
        out_dir: run folder (created); default :func:`default_run_dir`.
        seed: overrides the scenario's random seed.
        video: also record ``video.mp4`` from a camera following the robot (MuJoCo only).
        quiet: no progress display.
        out: where the progress display goes (default stdout).
        make_plots: draw the three PNG plots at the end.
        robot: run on this robot (e.g. a :class:`~taskprio.ros.RosRobot`) instead of a new
            simulator; ``sim`` is then only its label in the log and summary.
        on_tick: called with the mission context after every tick of the tree.

    Returns:
        The :class:`MissionResult`.

    Raises:
        Interrupted: (a :class:`KeyboardInterrupt`) after Ctrl-C or SIGTERM, also during
            start-up: the robot was halted, the log and ``summary.json`` are complete (see
            :mod:`~taskprio.missions.interrupts`) and the plots are drawn.
    """
    if seed is not None:
        scenario = scenario.with_seed(seed)
    run_dir = Path(out_dir) if out_dir is not None else default_run_dir(scenario.name)
    with interrupt_guard() as guard:
        return _run(scenario, sim, run_dir, video, quiet, out, make_plots, guard, robot,
                    on_tick)


def _run(scenario: Scenario, sim: str, run_dir: Path, video: bool, quiet: bool,
         out: TextIO | None, make_plots: bool, guard: InterruptGuard,
         given_robot: RobotInterface | None = None,
         on_tick: Callable[[MissionContext], None] | None = None) -> MissionResult:
    run_dir.mkdir(parents=True, exist_ok=True)
    wall0 = time.monotonic()
    stream = None if quiet else (out or sys.stdout)
    robot = ctx = logger = root = recorder = monitor = None
    interrupted: Interrupted | None = None
    crashed: Exception | None = None
    final_status = Status.INVALID
    try:
        guard.check()
        py_trees.blackboard.Blackboard.clear()
        robot = make_sim(sim, scenario.world) if given_robot is None else given_robot
        guard.check()
        ctx = MissionContext(robot, scenario, out=stream)
        logger = RunLogger(run_dir / "run.mcap")
        ctx.run_logger = logger  # type: ignore[attr-defined]  # for a mission's own topics
        ctx.event_sink = lambda t, text: logger.text(t, topics.MISSION_EVENTS, text)
        ctx.detection_sink = lambda t, marker_id, pose, distance: _log_detection(
            logger, t, marker_id, pose, distance)
        root = build_tree(ctx)
        tree = py_trees.trees.BehaviourTree(root)
        tree.setup()
        (run_dir / "tree.txt").write_text(py_trees.display.unicode_tree(root) + "\n")
        (run_dir / "tree.dot").write_text(py_trees.display.dot_tree(root).to_string())
        if compiled.available():  # load (or compile) the controller kernels before the loop
            compiled.load_kernels()
        guard.check()
        where = f"in the {sim} simulator" if given_robot is None else f"on {sim}"
        ctx.say(f"mission {scenario.name} {where}, seed {scenario.world.seed}, "
                f"log in {run_dir}")
        recorder = _Recorder(ctx, logger, scenario, video and sim == "mujoco")
        nodes = list(root.iterate())  # the tree's shape is fixed once built
        statuses: list[Status | None] = [None] * len(nodes)
        monitor = ObjectMonitor(robot, [b.name for b in scenario.world.boxes], robot.params)
        recorder.start()
        step = 0
        while True:
            guard.check()
            ctx.update_state()
            # BehaviourTree.tick less its visitors and handlers (this tree has none): the
            # same tick of the root without walking the whole tree once more.
            for _ in root.tick():
                pass
            tree.count += 1
            _log_status_changes(ctx, logger, nodes, statuses)
            if on_tick is not None:
                on_tick(ctx)
            recorder.record(step)
            monitor.sample(ctx.time)
            _log_sim_warnings(ctx, logger)
            if root.status in (Status.SUCCESS, Status.FAILURE):
                break
            if ctx.time >= scenario.timeout_s:
                ctx.fail(f"mission timed out after {scenario.timeout_s:.0f} s of simulated time")
                break
            robot.advance(ctx.dt)
            step += 1
    except Interrupted as exc:
        interrupted = exc
    except KeyboardInterrupt:  # raised by code of the user's, or with no guard installed
        interrupted = Interrupted(signal.SIGINT)
    except Exception as exc:  # a bug or a simulator error: still finish the log and summary
        crashed = exc
    finally:
        guard.finishing = True  # from here on, further signals are ignored
        if robot is not None:
            with contextlib.suppress(Exception):  # never let cleanup hide the real error
                robot.stop()
        if root is not None:
            final_status = root.status
            with contextlib.suppress(Exception):
                root.stop(Status.INVALID)
        if ctx is not None and interrupted is not None:
            ctx.failure_reason = ""  # the interruption is the reason
            ctx.fail(interrupted.reason)
        if ctx is not None and crashed is not None:
            ctx.failure_reason = ""
            ctx.fail(_crash_reason(crashed))
        if recorder is not None:
            with contextlib.suppress(Exception):
                _log_sim_warnings(ctx, logger)
            recorder.finish()
        if ctx is not None:
            ctx.event_sink = ctx.detection_sink = None
        if logger is not None:
            logger.close()
    wall = time.monotonic() - wall0
    if ctx is None or recorder is None:  # stopped during start-up
        summary = _startup_summary(scenario, sim, interrupted, crashed, wall)
    else:
        summary = _summary(ctx, scenario, sim, final_status, recorder, wall, interrupted,
                           crashed, monitor)
    (run_dir / "summary.json").write_text(json.dumps(summary, indent=2) + "\n")
    # The log and summary are complete; what follows only adds to the folder.
    if ctx is not None and recorder is not None and crashed is None:
        if make_plots:
            from taskprio.plots import plot_run

            try:
                plot_run(run_dir, run_dir)
            except (ValueError, FileNotFoundError) as exc:
                ctx.say(f"plots not drawn: {exc}")
        if recorder.frames:
            recorder.write_video(run_dir)
        for hook in getattr(ctx, "run_dir_hooks", ()):  # a mission's own outputs (map.png)
            try:
                hook(run_dir)
            except Exception as exc:  # an output not drawn never hides the outcome
                ctx.say(f"output not written: {type(exc).__name__}: {exc}")
    if robot is not None:
        with contextlib.suppress(Exception):
            robot.close()
    if crashed is not None:
        raise crashed
    if interrupted is not None:
        if stream is not None:
            print(f"mission {scenario.name}: stopped ({summary['failure_reason']}); the log "
                  f"and summary are complete", file=stream)
        interrupted.run_dir = run_dir
        interrupted.summary_written = True
        raise interrupted
    assert ctx is not None
    ctx.say(f"mission {scenario.name}: {'SUCCESS' if summary['success'] else 'FAILURE'}"
            + ("" if summary["success"] else f" ({summary['failure_reason']})"))
    return MissionResult(summary, run_dir)


def _crash_reason(exc: Exception) -> str:
    text = str(exc)
    if len(text) > 300:
        text = text[:297] + "..."
    return f"the run stopped on an error: {type(exc).__name__}: {text}"


def _startup_summary(scenario: Scenario, sim: str, interrupted: Interrupted | None,
                     crashed: Exception | None, wall: float) -> dict[str, Any]:
    """The summary of a run stopped before its first tick."""
    if interrupted is not None:
        reason, signal_name = f"{interrupted.reason} during start-up", interrupted.signal_name
    else:
        reason = _crash_reason(crashed) if crashed is not None else "start-up failed"
        signal_name = None
    return {
        "mission": scenario.name,
        "success": False,
        "failure_reason": reason,
        "interrupted_by": signal_name,
        "simulator": sim,
        "seed": scenario.world.seed,
        "scenario": str(scenario.source or ""),
        "sim_time_s": 0.0,
        "wall_time_s": round(wall, 3),
        "subtasks": [],
    }


def _log_sim_warnings(ctx: MissionContext, logger: RunLogger) -> None:
    """Move the simulator's warnings (MuJoCo's) into the log and the progress display."""
    pop = getattr(ctx.robot, "pop_warnings", None)
    if pop is None:
        return
    for text in pop():
        count = int(ctx.extra_summary.get("simulator_warnings", 0)) + 1  # type: ignore[arg-type]
        ctx.extra_summary["simulator_warnings"] = count
        logger.text(ctx.time, topics.SIM_WARNINGS, text)
        if count <= 3:
            ctx.say(f"simulator warning: {text}")


def _log_detection(logger: RunLogger, t: float, marker_id: int, pose: np.ndarray,
                   distance: float) -> None:
    """A marker detection: its world pose (PoseStamped) and a line of text."""
    yaw = math.atan2(pose[1, 2], pose[0, 2])  # heading of the face normal
    logger.pose(t, topics.ARUCO_POSE, pose[:3, 3], yaw)
    logger.text(t, topics.ARUCO_DETECTIONS,
                f"id={marker_id} position={np.round(pose[:3, 3], 4).tolist()} "
                f"range={distance:.3f}")


def _log_status_changes(ctx: MissionContext, logger: RunLogger,
                        nodes: list[py_trees.behaviour.Behaviour],
                        seen: list[Status | None]) -> None:
    """Log each node whose status changed since the last call (``seen``: the statuses
    then, one per node, updated)."""
    now = [node.status for node in nodes]
    if now == seen:  # most ticks change nothing: one comparison of two lists
        return
    for node, status, before in zip(nodes, now, seen, strict=True):
        if before is not status:
            logger.text(ctx.time, topics.MISSION_STATUS, f"{node.name}: {status.value}")
    seen[:] = now


class _Recorder:
    """Writes the state to the log at the log rate, camera images at the camera rate and
    video frames; keeps the run's statistics."""

    def __init__(self, ctx: MissionContext, logger: RunLogger, scenario: Scenario,
                 video: bool) -> None:
        self.ctx, self.logger, self.scenario = ctx, logger, scenario
        rate = scenario.controller.control_rate_hz
        # The state is logged at the control tick nearest after each multiple of the log
        # period: 20 Hz of a 50 Hz control is every 2.5 ticks on average (3, 2, 3, 2...).
        self.log_rate, self.control_rate = float(scenario.log_rate_hz), float(rate)
        self.logged = 0
        self.camera_every = (max(1, round(rate / scenario.camera_rate_hz))
                             if scenario.camera_rate_hz > 0 else 0)
        self.video_every = max(1, round(rate / 10.0)) if video else 0
        self.frames: list[np.ndarray] = []
        self.max_violation = 0.0
        self.lo, self.hi = ctx.whole.joint_limits
        self.lo_list, self.hi_list = np.asarray(self.lo).tolist(), np.asarray(self.hi).tolist()
        self.has_camera = True

    def start(self) -> None:
        ctx, log = self.ctx, self.logger
        log.metadata("mission", {"name": self.scenario.name,
                                 "scenario": str(self.scenario.source or ""),
                                 "seed": str(self.scenario.world.seed)})
        log.joint_limits(self.lo, self.hi)
        try:
            cam = ctx.robot.camera_info()
            log.static_transforms(0.0, [(topics.BASE_FRAME, "realsense_color_optical",
                                         cam.base_T_camera)])
        except Exception:  # robots without a camera
            self.has_camera = False

    def record(self, step: int) -> None:
        ctx = self.ctx
        q_arm = ctx.robot.arm_joint_positions().tolist()  # floats: this runs every tick
        self.max_violation = max(self.max_violation,
                                 *(lo - q for lo, q in zip(self.lo_list, q_arm, strict=True)),
                                 *(q - hi for q, hi in zip(q_arm, self.hi_list, strict=True)))
        if step * self.log_rate >= self.logged * self.control_rate:
            self.logged += 1
            self.log_state()
        if self.has_camera and self.camera_every and step % self.camera_every == 0:
            self.log_camera()
        if self.video_every and step % self.video_every == 0:
            render = getattr(ctx.robot, "render_follow", None)
            if render is not None:
                self.frames.append(render(480, 360))

    def log_state(self) -> None:
        ctx, log = self.ctx, self.logger
        t, robot = ctx.time, ctx.robot
        log.joint_states(t, _JOINT_NAMES,
                         [*robot.arm_joint_positions().tolist(),
                          *robot.wheel_joint_positions().tolist()],
                         [*robot.arm_joint_velocities().tolist(),
                          *robot.wheel_joint_velocities().tolist()])
        q = ctx.q  # the estimated configuration, once for every topic below
        log.odometry(t, topics.ODOM, q[:3], ctx.dead_reckoning.velocity)
        if robot.is_simulated:
            log.odometry(t, topics.ODOM_GROUND_TRUTH, robot.ground_truth_pose(),
                         child_frame_id="turtlebot/kobuki/base_footprint_ground_truth")
        T_base = ctx.whole.base_pose(q)
        T_ee = ctx.whole.ee_pose(q)
        log.transforms(t, [(topics.WORLD_FRAME, topics.BASE_FRAME, T_base),
                           (topics.WORLD_FRAME, topics.EE_FRAME, T_ee)])
        log.float_array(t, topics.CMD_ZETA, ctx.last_zeta)
        log.float_array(t, topics.CMD_WHEELS, robot.last_wheel_command)
        log.float_array(t, topics.CMD_ARM, robot.last_arm_command)
        log.pose(t, topics.EE_POSE, T_ee[:3, 3], ctx.whole.ee_yaw(q))
        log.flag(t, topics.PUMP_STATE, robot.suction_on)
        motion = ctx.motion
        if motion is not None:
            rec = motion.controller.last
            if rec is not None:
                log.tasks(t, rec.names, rec.errors, rec.activations)
            log.pose(t, topics.EE_TARGET, motion.goal.position, motion.goal.yaw or 0.0)
            if math.isfinite(motion.position_error):
                log.scalar(t, topics.EE_ERROR_NORM, motion.position_error)
        if ctx.obstacle is not None:
            from taskprio import Configuration

            d = ctx.obstacle.distance(Configuration(ctx.whole, q))
            log.scalar(t, topics.OBSTACLE_DISTANCE, d)

    def log_camera(self) -> None:
        try:
            image = self.ctx.robot.camera_image()
        except Exception:  # no renderer here: stop asking
            self.has_camera = False
            return
        self.logger.compressed_image(self.ctx.time, topics.CAMERA_COMPRESSED, image)

    def finish(self) -> None:
        with contextlib.suppress(Exception):  # the run may have died mid-way
            self.log_state()

    def write_video(self, run_dir: Path) -> None:
        import imageio.v2 as imageio

        try:
            imageio.mimsave(run_dir / "video.mp4", self.frames, fps=10, macro_block_size=8)
        except Exception:  # no ffmpeg: fall back to a GIF
            imageio.mimsave(run_dir / "video.gif", self.frames[::2], duration=0.2)


def _summary(ctx: MissionContext, scenario: Scenario, sim: str, final_status: Status,
             recorder: _Recorder, wall: float, interrupted: Interrupted | None,
             crashed: Exception | None = None,
             monitor: ObjectMonitor | None = None) -> dict[str, Any]:
    success = (final_status == Status.SUCCESS and interrupted is None and crashed is None
               and not ctx.failure_reason)
    outcome: dict[str, Any] = {}
    if monitor is not None:  # honest outcome: where the objects really are (ground truth)
        t = scenario.targets
        bad, outcome = monitor.judge(placed_targets(scenario, ctx.robot.params),
                                     float(t.get("push_tolerance", 0.01)))
        if bad and success:
            success = False
            ctx.failure_reason = f"outcome: {bad}"
        elif bad:
            outcome["outcome_problems"] = bad
    errors = [r.final_error for r in ctx.subtasks if r.final_error is not None]
    summary: dict[str, Any] = {
        "mission": scenario.name,
        "success": success,
        "failure_reason": "" if success else (ctx.failure_reason or "the tree did not finish"),
        "simulator": sim,
        "seed": scenario.world.seed,
        "scenario": str(scenario.source or ""),
        "sim_time_s": round(ctx.time, 3),
        "wall_time_s": round(wall, 3),
        "final_ee_error_m": None if not errors else round(errors[-1], 5),
        "max_joint_limit_violation_rad": round(recorder.max_violation, 6),
        "clipped_commands": ctx.robot.clipped_commands,
        "subtasks": [r.as_dict() for r in ctx.subtasks],
    }
    if math.isfinite(ctx.min_obstacle_distance):  # the obstacle task was used
        summary["min_obstacle_distance_m"] = round(ctx.min_obstacle_distance, 4)
    if "place" in scenario.targets and ctx.robot.is_simulated:
        box = ctx.robot.object_position(scenario.targets["object"])
        summary["placed_error_m"] = round(float(np.linalg.norm(
            box[:2] - np.array(scenario.targets["place"]))), 4)
    if ctx.robot.is_simulated:  # ground truth, for evaluation
        summary["final_object_positions"] = {
            b.name: [round(float(v), 4) for v in ctx.robot.object_position(b.name)]
            for b in scenario.world.boxes
        }
    summary["picked_objects"] = list(ctx.picked)
    summary.update(outcome)
    if interrupted is not None:
        summary["interrupted_by"] = interrupted.signal_name
    summary.update(ctx.extra_summary)
    return summary
