"""What every behaviour of a mission shares: the robot, the state estimate, the controllers.

Behaviours talk to the robot only through :class:`~taskprio.interface.RobotInterface`
(via this context) and to the controller through :class:`~taskprio.TaskPriority`.
"""

from __future__ import annotations

import math
import sys
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import TextIO

import numpy as np

from taskprio import TaskPriority
from taskprio.interface import RobotInterface
from taskprio.navigation.dead_reckoning import DeadReckoning
from taskprio.navigation.footprint import Disc
from taskprio.robots import SwiftPro, TurtlebotSwiftPro
from taskprio.tasks import (
    BaseOrientationTask,
    ConfigurationTask,
    JointLimitTask,
    ObstacleTask,
    PositionTask,
    Task,
)
from taskprio.validation import short_repr

from .scenario import ControllerSettings, Scenario

__all__ = ["YAW_BLEND", "Goal", "MissionContext", "SubtaskRecord"]

#: ``ConfigurationTask.yaw_blend`` of whole-robot configuration goals: the yaw row gives
#: way beyond 0.25 m from the target and is the full yaw row within 0.03 m.
YAW_BLEND = (0.25, 0.03)


@dataclass(frozen=True)
class Goal:
    """A target of the end effector.

    Attributes:
        position: cup tip target in the world frame (NED, m).
        yaw: cup yaw target (rad, world) or ``None`` for a position-only goal.
        controller: ``"whole"`` (base + arm) or ``"arm"`` (arm alone, base still).
        label: short description for logs.
    """

    position: tuple[float, float, float]
    yaw: float | None = None
    controller: str = "whole"
    label: str = ""
    heading: float | None = None  #: optional base heading (rad), a lower-priority task
    tolerance: float | None = None  #: overrides the scenario's tolerance (e.g. a vicinity)

    def __post_init__(self) -> None:
        pos = tuple(float(v) for v in self.position)
        if len(pos) != 3 or not all(math.isfinite(v) for v in pos):
            raise ValueError("goal position must be 3 finite numbers, got "
                             f"{short_repr(self.position)}")
        object.__setattr__(self, "position", pos)
        if self.yaw is not None and not math.isfinite(self.yaw):
            raise ValueError(f"goal yaw must be finite, got {short_repr(self.yaw)}")
        if self.controller not in ("whole", "arm"):
            raise ValueError("goal controller must be 'whole' or 'arm', got "
                             f"{short_repr(self.controller)}")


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
class MotionState:
    """The motion in progress, for logging: its goal, controller and last errors."""

    goal: Goal
    controller: TaskPriority
    position_error: float = math.inf
    yaw_error: float = 0.0


@dataclass
class MissionContext:
    """State shared by the behaviours of one mission run.

    Attributes:
        robot: the robot (simulated or real), the only way to act or sense.
        scenario: the mission's scenario.
        whole, arm: kinematic models of the whole robot (world NED) and the arm alone.
        dead_reckoning: odometry from the wheel joint states (eq. 25).
        weights: solution weighting of the whole-robot controller, or ``None`` (SendFlag).
        obstacle: the set-based obstacle task on the base (task H), or ``None``.
        motion: the motion in progress, or ``None``.
        subtasks: outcomes of the finished sub-tasks, in order.
        failure_reason: why the mission failed (first failure), empty otherwise.
    """

    robot: RobotInterface
    scenario: Scenario
    out: TextIO | None = sys.stdout
    whole: TurtlebotSwiftPro = field(init=False)
    arm: SwiftPro = field(init=False)
    dead_reckoning: DeadReckoning = field(init=False)
    weights: np.ndarray | None = None
    obstacle: ObstacleTask | None = None
    motion: MotionState | None = None
    subtasks: list[SubtaskRecord] = field(default_factory=list)
    failure_reason: str = ""
    last_zeta: np.ndarray = field(default_factory=lambda: np.zeros(6))
    min_obstacle_distance: float = math.inf
    #: Mission-specific entries for ``summary.json`` (e.g. ``detection_error_m``).
    extra_summary: dict[str, object] = field(default_factory=dict)
    #: Where events go besides the display (the runner logs them), ``f(time, text)``.
    event_sink: Callable[[float, str], None] | None = None
    #: Where detections go (the runner logs them), ``f(time, marker_id, world_T_marker,
    #: range_m)``.
    detection_sink: Callable[[float, int, np.ndarray, float], None] | None = None
    #: Names of the objects the cup picked, in order.
    picked: list[str] = field(default_factory=list)
    #: Objects the mission knows of (name -> disc around its corners, world x-y), which
    #: the base keeps clear of: the scenario's boxes where the mission believes they are
    #: (``targets.known_object_position`` for the target, ``targets.known_objects`` for
    #: others), without the one in the cup, with the ones it placed.
    known_objects: dict[str, Disc] = field(default_factory=dict)

    def __post_init__(self) -> None:
        params = self.robot.params
        self.whole = TurtlebotSwiftPro(params)
        self.arm = SwiftPro(params.arm)
        self.dead_reckoning = DeadReckoning(params, initial_pose=self.scenario.world.start_pose,
                                            method="exact")
        self._wheels = self.robot.wheel_joint_positions()
        self.dead_reckoning.update(self._wheels, self.robot.time)
        self._arm_q = self.robot.arm_joint_positions()
        t = self.scenario.targets
        priors = dict(t.get("known_objects", {}))
        if "object" in t and "known_object_position" in t:
            priors[t["object"]] = t["known_object_position"]
        for b in self.scenario.world.boxes:
            xy = priors.get(b.name, b.position[:2])
            self.known_objects[b.name] = Disc.around_box(xy[0], xy[1], b.size, b.name)

    def object_picked(self, name: str) -> None:
        """The cup holds ``name``: it is no longer an obstacle on the floor."""
        self.known_objects.pop(name, None)
        self.picked.append(name)

    def object_placed(self, name: str) -> None:
        """``name`` was released where the cup is now (estimate): an obstacle there, unless
        it went onto the robot's own platform."""
        cup = self.ee_position()
        x, y, th = self.base_pose
        c, s = math.cos(th), math.sin(th)
        lx = c * (cup[0] - x) + s * (cup[1] - y)
        if lx < 0.0:  # behind the base centre: on the platform, it rides along
            return
        size = next((b.size for b in self.scenario.world.boxes if b.name == name),
                    (0.1, 0.1, 0.1))
        self.known_objects[name] = Disc.around_box(cup[0], cup[1], size, name)

    # ------------------------------------------------------------- time and state
    @property
    def time(self) -> float:
        """Robot (simulated) time, s."""
        return self.robot.time

    @property
    def settings(self) -> ControllerSettings:
        """The scenario's :class:`~taskprio.missions.scenario.ControllerSettings`."""
        return self.scenario.controller

    @property
    def dt(self) -> float:
        """Control period, s."""
        return 1.0 / self.scenario.controller.control_rate_hz

    def update_state(self) -> None:
        """Read the joint states and advance dead reckoning (once per control tick)."""
        self._wheels = self.robot.wheel_joint_positions()
        self.dead_reckoning.update(self._wheels, self.robot.time)
        self._arm_q = self.robot.arm_joint_positions()

    @property
    def base_pose(self) -> np.ndarray:
        """Dead-reckoned base pose ``[x, y, theta]`` (world NED)."""
        return self.dead_reckoning.pose

    @property
    def arm_q(self) -> np.ndarray:
        """Measured arm joints, rad."""
        return self._arm_q

    @property
    def q(self) -> np.ndarray:
        """Estimated whole-robot configuration ``[x, y, theta, q1..q4]``."""
        return np.concatenate([self.base_pose, self._arm_q])

    def ee_position(self) -> np.ndarray:
        """Estimated cup position in the world (dead reckoning + forward kinematics)."""
        return self.whole.ee_position(self.q)

    def ee_yaw(self) -> float:
        """Estimated cup yaw in the world, rad."""
        return self.whole.ee_yaw(self.q)

    def world_to_arm(self, p_world: np.ndarray) -> np.ndarray:
        """A world point in the arm frame ``A`` of the current (estimated) base pose."""
        T = self.whole.arm_frame(self.q)
        return T[:3, :3].T @ (np.asarray(p_world, dtype=float) - T[:3, 3])

    def arm_to_world(self, p_arm: np.ndarray) -> np.ndarray:
        """A point of the arm frame ``A`` in the world."""
        T = self.whole.arm_frame(self.q)
        return T[:3, :3] @ np.asarray(p_arm, dtype=float) + T[:3, 3]

    def base_to_world(self, p_base: np.ndarray) -> np.ndarray:
        """A point of the base frame ``R`` (x forward, y right, z down) in the world."""
        x, y, th = self.base_pose
        c, s = math.cos(th), math.sin(th)
        px, py, pz = (float(v) for v in p_base)
        return np.array([x + c * px - s * py, y + s * px + c * py, pz])

    # ------------------------------------------------------------- commands
    def command_arm_only(self, dq: np.ndarray) -> None:
        """Arm joint rates with the base held still (the arm-alone controller's output)."""
        self.robot.command_base_velocity(0.0, 0.0)
        self.robot.command_arm_velocities(dq)
        self.last_zeta = np.concatenate([[0.0, 0.0], dq])

    def command_whole(self, zeta: np.ndarray) -> None:
        """Quasi-velocities ``[v, w, dq1..dq4]`` of the whole robot."""
        self.robot.command_zeta(zeta)
        self.last_zeta = np.asarray(zeta, dtype=float)

    def halt(self) -> None:
        """Stop every motion."""
        self.robot.stop()
        self.last_zeta = np.zeros(6)

    # ------------------------------------------------------------- controllers
    def joint_limits(self) -> list[Task]:
        """Fresh set-based joint-limit tasks for the four arm joints."""
        s = self.settings
        return [
            JointLimitTask(j, activation=s.joint_limit_activation, release=s.joint_limit_release,
                           gain=s.joint_limit_gain)
            for j in ("q1", "q2", "q3", "q4")
        ]

    def make_controller(self, goal: Goal) -> tuple[TaskPriority, Task]:
        """The task hierarchy of ``goal``: (obstacle on the base), joint limits, EE task.

        For an arm-only goal the target is expressed in the arm frame of the base's current
        pose, and the controller is the arm-alone one (the base does not move).
        """
        s = self.settings
        if goal.controller == "arm":
            target = self.world_to_arm(np.array(goal.position))
            model = self.arm
            yaw = None if goal.yaw is None else goal.yaw - (self.base_pose[2]
                                                            + self.robot.params.arm_mount_yaw)
            max_velocity = np.array(s.max_velocity[2:])
            tasks: list[Task] = self.joint_limits()
        else:
            target = np.array(goal.position)
            model = self.whole
            yaw = goal.yaw
            max_velocity = np.array(s.max_velocity)
            tasks = ([self.obstacle] if self.obstacle is not None else []) + self.joint_limits()
        if yaw is None:
            ee_task: Task = PositionTask(target, gain=s.position_gain, name="ee_position")
        else:
            gains = [s.position_gain] * 3 + [s.yaw_gain]
            # The yaw row gives way while the cup is far and is corrected close in.
            blend = YAW_BLEND if goal.controller == "whole" else None
            ee_task = ConfigurationTask([*target, yaw], gain=gains, name="ee_configuration",
                                        yaw_blend=blend)
        tasks.append(ee_task)
        if goal.heading is not None and goal.controller == "whole":
            tasks.append(BaseOrientationTask(goal.heading, gain=s.yaw_gain, name="heading"))
        weights = self.weights if goal.controller == "whole" else None
        controller = TaskPriority(model, tasks, damping=s.damping,
                                  damping_region=s.damping_region, max_velocity=max_velocity,
                                  weights=weights)
        return controller, ee_task

    # ------------------------------------------------------------- reporting
    def say(self, text: str) -> None:
        """Report a mission event (log, progress display)."""
        if self.event_sink is not None:
            self.event_sink(self.time, text)
        if self.out is not None:
            print(f"[{self.time:7.2f} s] {text}", file=self.out, flush=True)

    def fail(self, reason: str) -> None:
        """Remember the first failure reason of the mission."""
        if not self.failure_reason:
            self.failure_reason = reason
        self.say(f"FAILURE: {reason}")
