"""``taskprio ros mission``: any mission on whatever serves the robot's topics, with the same
progress display, ``run.mcap``, ``summary.json`` and plots as in simulation.

The mission also publishes its own state on ROS for rqt_plot / PlotJuggler, under the
names of the MCAP log (``/taskprio`` replaced by ``[ros] state_namespace``):

* ``/taskprio/cmd/zeta`` (std_msgs/Float64MultiArray): ``[v, w, dq1..dq4]`` commanded;
* ``/taskprio/ee_pose``, ``/taskprio/ee_target`` (geometry_msgs/PoseStamped, world NED);
* ``/taskprio/ee_error_norm`` (std_msgs/Float64), the end-effector task error norm;
* ``/taskprio/tasks/<task>/error`` (Float64MultiArray) and ``.../activation`` (Float64);
* ``/taskprio/mission/events`` (std_msgs/String): the progress lines.
"""

from __future__ import annotations

import contextlib
import json
import math
import signal
from collections import deque
from pathlib import Path
from typing import Any, TextIO

import numpy as np
import rosgraph
import rospy
from geometry_msgs.msg import PoseStamped
from std_msgs.msg import Float64, String

from taskprio.logging import topics
from taskprio.missions.context import MissionContext
from taskprio.missions.interrupts import Interrupted, interrupt_guard
from taskprio.missions.runner import MissionResult, default_run_dir, run_mission
from taskprio.missions.scenario import Scenario

from .messages import float_array, quaternion_from_yaw
from .robot import RosRobot
from .settings import RosSettings

__all__ = ["StatePublisher", "run_ros_mission"]


class StatePublisher:
    """Publishes the mission's state at the scenario's log rate (see the module docstring)
    and hands the watchdog's events to the mission log from the control thread."""

    def __init__(self, settings: RosSettings, scenario: Scenario) -> None:
        self.ns = settings.state_namespace.rstrip("/")
        self.every = max(1, round(scenario.controller.control_rate_hz / scenario.log_rate_hz))
        self.step = 0
        self._pubs: dict[str, rospy.Publisher] = {}
        self.pending_events: deque[str] = deque()
        self._ctx: MissionContext | None = None

    def topic(self, name: str) -> str:
        """``name`` of the MCAP log moved into this namespace."""
        return self.ns + name[len("/taskprio"):] if name.startswith("/taskprio") else name

    def _pub(self, name: str, msg_type: type) -> rospy.Publisher:
        topic = self.topic(name)
        if topic not in self._pubs:
            self._pubs[topic] = rospy.Publisher(topic, msg_type, queue_size=5,
                                                latch=msg_type is String)
        return self._pubs[topic]

    def event(self, text: str) -> None:
        """A line from another thread (the watchdog): said on the next tick."""
        self.pending_events.append(text)

    def tick(self, ctx: MissionContext) -> None:
        """The runner's per-tick hook."""
        if self._ctx is not ctx:  # first tick: also publish the progress lines
            self._ctx = ctx
            sink = ctx.event_sink

            def both(t: float, text: str) -> None:
                if sink is not None:
                    sink(t, text)
                with contextlib.suppress(Exception):
                    self._pub(topics.MISSION_EVENTS, String).publish(String(data=text))
            ctx.event_sink = both
        while self.pending_events:
            ctx.say(self.pending_events.popleft())
        if self.step % self.every == 0:
            self.publish(ctx)
        self.step += 1

    def _pose(self, name: str, position: np.ndarray, yaw: float) -> None:
        msg = PoseStamped()
        msg.header.stamp = rospy.Time.now()
        msg.header.frame_id = topics.WORLD_FRAME
        msg.pose.position.x, msg.pose.position.y, msg.pose.position.z = (
            float(v) for v in position)
        msg.pose.orientation = quaternion_from_yaw(float(yaw))
        self._pub(name, PoseStamped).publish(msg)

    def publish(self, ctx: MissionContext) -> None:
        """Publish the state now."""
        self._pub(topics.CMD_ZETA, type(float_array([]))).publish(
            float_array(ctx.last_zeta, topics.DEFAULT_LABELS[topics.CMD_ZETA]))
        self._pose(topics.EE_POSE, ctx.ee_position(), ctx.ee_yaw())
        motion = ctx.motion
        if motion is None:
            return
        self._pose(topics.EE_TARGET, np.asarray(motion.goal.position), motion.goal.yaw or 0.0)
        if math.isfinite(motion.position_error):
            self._pub(topics.EE_ERROR_NORM, Float64).publish(
                Float64(data=float(motion.position_error)))
        rec = motion.controller.last
        if rec is None:
            return
        for name, err, act in zip(rec.names, rec.errors, rec.activations, strict=True):
            self._pub(topics.task_error_topic(name), type(float_array([]))).publish(
                float_array(err, "error"))
            self._pub(topics.task_activation_topic(name), Float64).publish(
                Float64(data=float(act)))


def run_ros_mission(
    scenario: Scenario,
    settings: RosSettings,
    out_dir: str | Path | None = None,
    quiet: bool = False,
    out: TextIO | None = None,
    make_plots: bool = True,
) -> MissionResult:
    """Connect a :class:`RosRobot` and run ``scenario`` on it.

    Ctrl-C and SIGTERM stop the robot at the next tick (:meth:`RosRobot.abort`, which also
    switches the pump off with ``pump_off_on_abort``) and end the run as in simulation
    (:mod:`~taskprio.missions.interrupts`: ``Interrupted`` after the log and summary are
    complete). The summary gets a ``ros`` entry with the loop timing, the latency, the
    watchdog's events and how the run ended.

    Raises:
        RosTopicError: a required topic or service is missing (see :class:`RosRobot`).
    """
    out_dir = Path(out_dir) if out_dir is not None else default_run_dir(scenario.name)
    publisher = StatePublisher(settings, scenario)
    with interrupt_guard() as guard:
        robot = RosRobot(settings, on_event=publisher.event)

        def pending_signal() -> str | None:
            """A signal the runner will act on at its next safe point: stop the robot now."""
            return signal.Signals(guard.signum).name if guard.pending else None  # type: ignore[arg-type]

        robot.stop_request = pending_signal

        def tick(ctx: MissionContext) -> None:
            reason = pending_signal()
            if reason:
                robot.abort(reason)
            publisher.tick(ctx)

        try:
            result = run_mission(scenario, sim="ros", out_dir=out_dir, quiet=quiet, out=out,
                                 make_plots=make_plots, robot=robot, on_tick=tick)
        except BaseException as exc:
            if robot.abort_reason is not None:
                why = robot.abort_reason
            elif isinstance(exc, Interrupted):
                why = exc.signal_name
            elif isinstance(exc, KeyboardInterrupt):
                why = "Ctrl-C"
            else:
                why = f"{type(exc).__name__}: {exc}"
            robot.abort(why)
            robot.close()
            _add_ros_summary(out_dir, robot, why)
            raise
    robot.close()
    _add_ros_summary(result.run_dir, robot, None)
    result.summary["ros"] = _ros_summary(robot, None)
    return result


def _ros_summary(robot: RosRobot, abort: str | None) -> dict[str, Any]:
    return {
        "master_uri": rosgraph.get_master_uri(),
        "use_sim_time": bool(rospy.get_param("/use_sim_time", False)),
        "ground_truth": robot.is_simulated,
        "abort": abort,
        "timing": robot.timing(),
        "watchdog_events": [e.reason for e in robot.watchdog.events],
    }


def _add_ros_summary(run_dir: Path, robot: RosRobot, abort: str | None) -> None:
    path = Path(run_dir) / "summary.json"
    with contextlib.suppress(OSError, ValueError):
        summary = json.loads(path.read_text())
        summary["ros"] = _ros_summary(robot, abort)
        path.write_text(json.dumps(summary, indent=2) + "\n")
