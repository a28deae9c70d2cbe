"""Run reporting: the events, failures and sub-task outcomes of a mission run
(:class:`RunReport`), the state written to the log as the run goes (:class:`Recorder`), and
the run's ``summary.json`` (:func:`summarise`).
"""

from __future__ import annotations

import contextlib
import math
import operator
import sys
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any, TextIO

import numpy as np
import py_trees
from py_trees.common import Status

from taskprio.configuration import Configuration
from taskprio.logging import RunLogger, topics
from taskprio.logging.mcap_log import _floats, _task_topics
from taskprio.logging.step import (
    FixedMessage,
    bool_message,
    float64_message,
    float_array_message,
    joint_state_message,
    odometry_message,
    pose_message,
    pose_values,
    tf_message,
    transform_values,
)

from .outcome import ObjectMonitor, placed_targets

if TYPE_CHECKING:
    from .context import MissionContext
    from .interrupts import Interrupted
    from .scenario import Scenario

__all__ = ["Recorder", "RunReport", "SubtaskRecord", "crash_reason", "log_detection",
           "log_sim_warnings", "log_status_changes", "print_outcome", "startup_summary",
           "summarise"]


_JOINT_NAMES = (*topics.ARM_JOINTS, *topics.WHEEL_JOINTS)
_STATUS = operator.attrgetter("status")
# The fixed messages of a logged state step (see taskprio.logging.step).
_JOINT_STATE_MSG = joint_state_message(topics.JOINT_STATES, "", _JOINT_NAMES)
_ODOM_MSG = odometry_message(topics.ODOM)
_ODOM_TRUTH_MSG = odometry_message(topics.ODOM_GROUND_TRUTH,
                                   child_frame_id="turtlebot/kobuki/base_footprint_ground_truth")
_TF_MSG = tf_message(topics.TF, ((topics.WORLD_FRAME, topics.BASE_FRAME),
                                 (topics.WORLD_FRAME, topics.EE_FRAME)))
_EE_POSE_MSG = pose_message(topics.EE_POSE)
_EE_TARGET_MSG = pose_message(topics.EE_TARGET)
_PUMP_MSG = bool_message(topics.PUMP_STATE)
_EE_ERROR_MSG = float64_message(topics.EE_ERROR_NORM)
_OBSTACLE_MSG = float64_message(topics.OBSTACLE_DISTANCE)


@dataclass
class SubtaskRecord:
    """Outcome of one sub-task (a motion, a pick, a place...)."""

    name: str
    outcome: str
    start_s: float
    end_s: float
    reason: str = ""
    final_error: float | None = None

    def as_dict(self) -> dict[str, object]:
        return {
            "name": self.name,
            "outcome": self.outcome,
            "start_s": round(self.start_s, 3),
            "end_s": round(self.end_s, 3),
            "duration_s": round(self.end_s - self.start_s, 3),
            "reason": self.reason,
            "final_error": None if self.final_error is None else round(self.final_error, 5),
        }


@dataclass
class RunReport:
    """What a run reports as it goes: events (display and log), the first failure, the
    finished sub-tasks and mission-specific summary entries.

    Attributes:
        out: where the progress display goes (``None``: nowhere).
        subtasks: outcomes of the finished sub-tasks, in order.
        failure_reason: why the mission failed (first failure), empty otherwise.
        extra_summary: mission-specific entries for ``summary.json``.
        event_sink: where events go besides the display (the runner logs them),
            ``f(time, text)``.
        detection_sink: where detections go (the runner logs them), ``f(time, marker_id,
            world_T_marker, range_m)``.
        picked: names of the objects the cup picked, in order.
        min_obstacle_distance: smallest distance of the base from the obstacle task's
            obstacle during whole-robot motions, m (``inf``: never used).
    """

    out: TextIO | None = sys.stdout
    subtasks: list[SubtaskRecord] = field(default_factory=list)
    failure_reason: str = ""
    extra_summary: dict[str, object] = field(default_factory=dict)
    event_sink: Callable[[float, str], None] | None = None
    detection_sink: Callable[[float, int, np.ndarray, float], None] | None = None
    picked: list[str] = field(default_factory=list)
    min_obstacle_distance: float = math.inf

    def say(self, time: float, text: str) -> None:
        """Report a mission event at ``time`` (s): log, progress display."""
        if self.event_sink is not None:
            self.event_sink(time, text)
        if self.out is not None:
            print(f"[{time:7.2f} s] {text}", file=self.out, flush=True)

    def fail(self, time: float, reason: str) -> None:
        """Remember the first failure reason of the mission (and report it)."""
        if not self.failure_reason:
            self.failure_reason = reason
        self.say(time, f"FAILURE: {reason}")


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
    now = list(map(_STATUS, nodes))  # every tick: map with attrgetter beats a comprehension
    if now == seen:  # most ticks change nothing: one comparison of two lists
        return
    for node, status, before in zip(nodes, now, seen, strict=True):
        if before is not status:
            logger.text(ctx.time, topics.MISSION_STATUS, f"{node.name}: {status.value}")
    seen[:] = now


def _yaw_transform(x: float, y: float, z: float, yaw: float) -> tuple[float, ...]:
    """The logged transform values of a frame at ``(x, y, z)`` (m) yawed by ``yaw`` (rad)
    about z: the matrix that ``TurtlebotSwiftPro.base_pose`` and ``ee_pose`` build, as
    floats (no 4 x 4 array a logged step)."""
    c, s = math.cos(yaw), math.sin(yaw)
    return transform_values([[c, -s, 0.0, x], [s, c, 0.0, y], [0.0, 0.0, 1.0, z]])


class Recorder:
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
        worst = self.max_violation
        for lo, q, hi in zip(self.lo_list, q_arm, self.hi_list, strict=True):
            if lo - q > worst:
                worst = lo - q
            if q - hi > worst:
                worst = q - hi
        self.max_violation = worst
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
        """One logged state step: every state topic at ``ctx.time``, packed and written in
        one :meth:`~taskprio.logging.RunLogger.write_step` call (the same bytes as the
        typed helpers of :class:`~taskprio.logging.RunLogger`, one a topic)."""
        ctx = self.ctx
        t, robot = ctx.time, ctx.robot
        messages: list[FixedMessage] = [_JOINT_STATE_MSG, _ODOM_MSG]
        values: list[Any] = [
            ([*robot.arm_joint_positions().tolist(), *robot.wheel_joint_positions().tolist()],
             [*robot.arm_joint_velocities().tolist(),
              *robot.wheel_joint_velocities().tolist()])]
        q = ctx.q  # the estimated configuration, once for every topic below
        q_list = q.tolist()
        x, y, th = q_list[:3]
        v, w = _floats(ctx.dead_reckoning.velocity)[:2]
        values.append((pose_values(x, y, 0.0, th), (v, 0.0, 0.0, 0.0, 0.0, w)))
        if robot.is_simulated:
            gx, gy, gth = _floats(robot.ground_truth_pose())[:3]
            messages.append(_ODOM_TRUTH_MSG)
            values.append((pose_values(gx, gy, 0.0, gth), (0.0, 0.0, 0.0, 0.0, 0.0, 0.0)))
        whole = ctx.whole
        if len(q_list) != whole.nq or not all(map(math.isfinite, q_list)):
            whole.check_configuration(q)  # raises, naming the bad entries
        ee_yaw = float(whole._finite_yaw(q))  # q checked above, for the kernels here
        ee = whole._ee_position(q).tolist()
        zeta = _floats(ctx.last_zeta)
        wheels = _floats(robot.last_wheel_command)
        arm = _floats(robot.last_arm_command)
        messages += (_TF_MSG, float_array_message(topics.CMD_ZETA, len(zeta)),
                     float_array_message(topics.CMD_WHEELS, len(wheels)),
                     float_array_message(topics.CMD_ARM, len(arm)), _EE_POSE_MSG, _PUMP_MSG)
        values += ((_yaw_transform(x, y, 0.0, th), _yaw_transform(*ee, ee_yaw)), zeta, wheels,
                   arm, pose_values(*ee, ee_yaw), robot.suction_on)
        motion = ctx.motion
        if motion is not None:
            rec = motion.controller.last
            if rec is not None:
                if not len(rec.names) == len(rec.errors) == len(rec.activations):
                    raise ValueError("names, errors and activations must have the same length")
                for name, err, act in zip(rec.names, rec.errors, rec.activations, strict=True):
                    error_topic, activation_topic = _task_topics(name)
                    e = _floats(err)
                    messages += (float_array_message(error_topic, len(e), "error"),
                                 float64_message(activation_topic))
                    values += (e, float(act))
            px, py, pz = _floats(motion.goal.position)[:3]
            messages.append(_EE_TARGET_MSG)
            values.append(pose_values(px, py, pz, float(motion.goal.yaw or 0.0)))
            if math.isfinite(motion.position_error):
                messages.append(_EE_ERROR_MSG)
                values.append(float(motion.position_error))
        if ctx.obstacle is not None:
            messages.append(_OBSTACLE_MSG)
            values.append(float(ctx.obstacle.distance(Configuration(whole, q))))
        self.logger.write_step(t, tuple(messages), values)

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


def print_outcome(summary: dict[str, Any], run_dir: Path | str) -> None:
    """Print the end of a run as ``taskprio mission`` and ``taskprio ros mission`` do:
    ``SUCCESS``/``FAILURE``, the mission, its simulated and wall time and the run folder on
    one line, and the failure's reason on a second. A run over ROS (its summary has a
    ``ros`` section) adds the control loop's rate and p99 jitter (``nan`` if not measured).
    """
    head = f"{'SUCCESS' if summary['success'] else 'FAILURE'}: mission {summary['mission']}"
    times = f"{summary['sim_time_s']:.1f} s"
    wall = f"({summary['wall_time_s']:.1f} s wall)"
    if "ros" in summary:
        timing = summary["ros"].get("timing", {})
        print(f"{head} over ROS in {times} {wall}; loop "
              f"{timing.get('rate_hz', math.nan):.1f} Hz, p99 jitter "
              f"{timing.get('jitter_ms_p99', math.nan):.2f} ms; run folder {run_dir}")
    else:
        print(f"{head} in {times} simulated {wall}; run folder {run_dir}")
    if not summary["success"]:
        print(f"reason: {summary['failure_reason']}")


def _summary(ctx: MissionContext, scenario: Scenario, sim: str, final_status: Status,
             recorder: Recorder, wall: float, interrupted: Interrupted | None,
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


# Public names (the runner's private names stay importable from it).
crash_reason = _crash_reason
startup_summary = _startup_summary
log_sim_warnings = _log_sim_warnings
log_detection = _log_detection
log_status_changes = _log_status_changes
summarise = _summary
