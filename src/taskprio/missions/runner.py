"""Run a mission: build the world and the tree, tick it at the control rate, log everything.

Each run leaves a folder with ``run.mcap`` (ROS 2 message types), ``summary.json``, the
report's three plots (``errors.png``, ``velocities.png``, ``xy_path.png``), the tree
(``tree.txt``, ``tree.dot``) and, on request, ``video.mp4``. The log is closed properly
even when the run is interrupted (Ctrl-C), so it stays readable.
"""

from __future__ import annotations

import contextlib
import json
import math
import sys
import time
from dataclasses import dataclass
from datetime import datetime
from pathlib import Path
from typing import Any, TextIO

import numpy as np
import py_trees
from py_trees.common import Status

from taskprio.logging import RunLogger, topics
from taskprio.sim import make_sim

from .context import MissionContext
from .outcome import ObjectMonitor, placed_targets
from .scenario import Scenario
from .trees import build_tree

__all__ = ["MissionResult", "default_run_dir", "run_mission"]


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

    Returns:
        The :class:`MissionResult`; ``KeyboardInterrupt`` ends the run early with a complete
        log and summary, and is re-raised afterwards.
    """
    if seed is not None:
        scenario = scenario.with_seed(seed)
    run_dir = Path(out_dir) if out_dir is not None else default_run_dir(scenario.name)
    run_dir.mkdir(parents=True, exist_ok=True)
    py_trees.blackboard.Blackboard.clear()
    wall0 = time.monotonic()
    robot = make_sim(sim, scenario.world)
    stream = None if quiet else (out or sys.stdout)
    ctx = MissionContext(robot, scenario, out=stream)
    logger = RunLogger(run_dir / "run.mcap")
    ctx.event_sink = lambda t, text: logger.text(t, topics.MISSION_EVENTS, text)
    ctx.detection_sink = lambda t, marker_id, pose, distance: _log_detection(
        logger, t, marker_id, pose, distance)
    root = build_tree(ctx)
    tree = py_trees.trees.BehaviourTree(root)
    tree.setup()
    (run_dir / "tree.txt").write_text(py_trees.display.unicode_tree(root) + "\n")
    (run_dir / "tree.dot").write_text(py_trees.display.dot_tree(root).to_string())
    ctx.say(f"mission {scenario.name} in the {sim} simulator, seed {scenario.world.seed}, "
            f"log in {run_dir}")

    recorder = _Recorder(ctx, logger, scenario, video and sim == "mujoco")
    monitor = ObjectMonitor(robot, [b.name for b in scenario.world.boxes], robot.params)
    interrupted = False
    statuses: dict[str, Status] = {}
    try:
        recorder.start()
        step = 0
        while True:
            ctx.update_state()
            tree.tick()
            _log_status_changes(ctx, logger, root, statuses)
            recorder.record(step)
            monitor.sample(ctx.time)
            if root.status in (Status.SUCCESS, Status.FAILURE):
                break
            if ctx.time >= scenario.timeout_s:
                ctx.fail(f"mission timed out after {scenario.timeout_s:.0f} s of simulated time")
                break
            robot.advance(ctx.dt)
            step += 1
    except KeyboardInterrupt:
        interrupted = True
        ctx.fail("interrupted by the user (Ctrl-C)")
    finally:
        with contextlib.suppress(Exception):  # never let cleanup hide the real error
            robot.stop()
        final_status = root.status
        root.stop(Status.INVALID)
        recorder.finish()
        ctx.event_sink = ctx.detection_sink = None
        logger.close()
    summary = _summary(ctx, scenario, sim, final_status, recorder, time.monotonic() - wall0,
                       interrupted, monitor)
    (run_dir / "summary.json").write_text(json.dumps(summary, indent=2) + "\n")
    if make_plots:
        from taskprio.plots import plot_run

        try:
            plot_run(run_dir, run_dir)
        except (ValueError, FileNotFoundError) as exc:
            ctx.say(f"plots not drawn: {exc}")
    if recorder.frames:
        recorder.write_video(run_dir)
    robot.close()
    ctx.say(f"mission {scenario.name}: {'SUCCESS' if summary['success'] else 'FAILURE'}"
            + ("" if summary["success"] else f" ({summary['failure_reason']})"))
    if interrupted:
        raise KeyboardInterrupt
    return MissionResult(summary, run_dir)


def _log_detection(logger: RunLogger, t: float, marker_id: int, pose: np.ndarray,
                   distance: float) -> None:
    """A marker detection: its world pose (PoseStamped) and a line of text."""
    yaw = math.atan2(pose[1, 2], pose[0, 2])  # heading of the face normal
    logger.pose(t, topics.ARUCO_POSE, pose[:3, 3], yaw)
    logger.text(t, topics.ARUCO_DETECTIONS,
                f"id={marker_id} position={np.round(pose[:3, 3], 4).tolist()} "
                f"range={distance:.3f}")


def _log_status_changes(ctx: MissionContext, logger: RunLogger,
                        root: py_trees.behaviour.Behaviour, seen: dict[str, Status]) -> None:
    for node in root.iterate():
        key = f"{node.id}"
        if seen.get(key) != node.status:
            seen[key] = node.status
            logger.text(ctx.time, topics.MISSION_STATUS, f"{node.name}: {node.status.value}")


class _Recorder:
    """Writes the state to the log at the log rate, camera images at the camera rate and
    video frames; keeps the run's statistics."""

    def __init__(self, ctx: MissionContext, logger: RunLogger, scenario: Scenario,
                 video: bool) -> None:
        self.ctx, self.logger, self.scenario = ctx, logger, scenario
        rate = scenario.controller.control_rate_hz
        self.log_every = max(1, round(rate / scenario.log_rate_hz))
        self.camera_every = (max(1, round(rate / scenario.camera_rate_hz))
                             if scenario.camera_rate_hz > 0 else 0)
        self.video_every = max(1, round(rate / 10.0)) if video else 0
        self.frames: list[np.ndarray] = []
        self.max_violation = 0.0
        self.lo, self.hi = ctx.whole.joint_limits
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
        q_arm = ctx.robot.arm_joint_positions()
        self.max_violation = max(self.max_violation, float(np.max(self.lo - q_arm)),
                                 float(np.max(q_arm - self.hi)), 0.0)
        if step % self.log_every == 0:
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
        names = [*topics.ARM_JOINTS, *topics.WHEEL_JOINTS]
        log.joint_states(t, names,
                         [*robot.arm_joint_positions(), *robot.wheel_joint_positions()],
                         [*robot.arm_joint_velocities(), *robot.wheel_joint_velocities()])
        pose = ctx.base_pose
        log.odometry(t, topics.ODOM, pose, ctx.dead_reckoning.velocity)
        if robot.is_simulated:
            log.odometry(t, topics.ODOM_GROUND_TRUTH, robot.ground_truth_pose(),
                         child_frame_id="turtlebot/kobuki/base_footprint_ground_truth")
        T_base = ctx.whole.base_pose(ctx.q)
        T_ee = ctx.whole.ee_pose(ctx.q)
        log.transforms(t, [(topics.WORLD_FRAME, topics.BASE_FRAME, T_base),
                           (topics.WORLD_FRAME, topics.EE_FRAME, T_ee)])
        log.float_array(t, topics.CMD_ZETA, ctx.last_zeta)
        log.float_array(t, topics.CMD_WHEELS, robot.last_wheel_command)
        log.float_array(t, topics.CMD_ARM, robot.last_arm_command)
        log.pose(t, topics.EE_POSE, T_ee[:3, 3], ctx.ee_yaw())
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

            d = ctx.obstacle.distance(Configuration(ctx.whole, ctx.q))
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
             recorder: _Recorder, wall: float, interrupted: bool,
             monitor: ObjectMonitor | None = None) -> dict[str, Any]:
    success = final_status == Status.SUCCESS and not interrupted and not ctx.failure_reason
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
    summary.update(ctx.extra_summary)
    return summary
