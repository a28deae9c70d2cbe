"""What every behaviour of a mission shares: a thin context over three concerns.

* :attr:`MissionContext.estimation`: state estimation
  (:class:`~taskprio.missions.estimation.StateEstimation`: the base pose from dead
  reckoning or SLAM behind one :class:`~taskprio.navigation.estimator.StateEstimator`
  interface, the arm joints, the frames);
* :attr:`MissionContext.controllers`: controller construction
  (:class:`~taskprio.missions.controllers.ControllerBuilder`: the task-priority
  hierarchies, with the scoped obstacle task and weighting);
* :attr:`MissionContext.report`: run reporting
  (:class:`~taskprio.missions.reporting.RunReport`: events, failures, sub-tasks, summary
  entries).

Behaviours keep a simple access path: ``ctx.base_pose``, ``ctx.make_controller(goal)``,
``ctx.say(text)`` and the like forward to the part that owns them. Behaviours talk to the
robot only through :class:`~taskprio.interface.RobotInterface` (via this context) and to the
controller through :class:`~taskprio.TaskPriority`.
"""

from __future__ import annotations

import math
import sys
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any, TextIO

import numpy as np

from taskprio import TaskPriority
from taskprio.interface import RobotInterface
from taskprio.navigation.estimator import StateEstimator
from taskprio.navigation.footprint import Disc
from taskprio.robots import SwiftPro, TurtlebotSwiftPro
from taskprio.tasks import Task

from .controllers import ControllerBuilder
from .estimation import StateEstimation
from .goal import YAW_BLEND, Goal
from .reporting import RunReport, SubtaskRecord
from .scenario import ControllerSettings, Scenario

__all__ = ["YAW_BLEND", "Goal", "MissionContext", "MotionState", "SubtaskRecord"]


@dataclass
class MotionState:
    """The motion in progress, for logging: its goal, controller and last errors."""

    goal: Goal
    controller: TaskPriority
    position_error: float = math.inf
    yaw_error: float = 0.0


class _Forward:
    """An attribute of the context that is ``ctx.<part>.<name>`` (read and write)."""

    def __init__(self, part: str, name: str | None = None) -> None:
        self.part, self.name = part, name

    def __set_name__(self, owner: type, name: str) -> None:
        self.name = self.name or name

    def __get__(self, obj: Any, owner: type | None = None) -> Any:
        if obj is None:
            return self
        return getattr(getattr(obj, self.part), self.name)  # type: ignore[arg-type]

    def __set__(self, obj: Any, value: Any) -> None:
        setattr(getattr(obj, self.part), self.name, value)  # type: ignore[arg-type]


@dataclass
class MissionContext:
    """State shared by the behaviours of one mission run.

    Attributes:
        robot: the robot (simulated or real), the only way to act or sense.
        scenario: the mission's scenario.
        out: where the progress display goes (``None``: nowhere).
        whole, arm: kinematic models of the whole robot (world NED) and the arm alone.
        estimation: state estimation (base pose estimator, arm joints, frames).
        controllers: controller construction (with ``weights`` and ``obstacle``).
        report: run reporting (events, failure reason, sub-tasks, summary entries).
        motion: the motion in progress, or ``None``.
        known_objects: objects the mission knows of (name -> disc around its corners,
            world x-y), which the base keeps clear of: the scenario's boxes where the
            mission believes they are (``targets.known_object_position`` for the target,
            ``targets.known_objects`` for others), without the one in the cup, with the
            ones it placed.
        last_zeta: the last quasi-velocity command ``[v, w, dq1..dq4]``.
        base_guard: ``None``, or a function that the whole-robot motions pass their
            commands through before they are sent (``zeta -> zeta``): mission I's
            navigator stops the base short of the walls its lidar sees there
            (:meth:`~taskprio.missions.navigator.Navigator.guard`).

    Forwarded (read and write): ``dead_reckoning`` (the estimator), ``weights`` and
    ``obstacle`` (the controllers' scoped switches), ``subtasks``, ``failure_reason``,
    ``extra_summary``, ``event_sink``, ``detection_sink``, ``picked`` and
    ``min_obstacle_distance`` (the report).
    """

    robot: RobotInterface
    scenario: Scenario
    out: TextIO | None = sys.stdout
    whole: TurtlebotSwiftPro = field(init=False)
    arm: SwiftPro = field(init=False)
    estimation: StateEstimation = field(init=False)
    controllers: ControllerBuilder = field(init=False)
    report: RunReport = field(init=False)
    motion: MotionState | None = None
    known_objects: dict[str, Disc] = field(default_factory=dict)
    last_zeta: np.ndarray = field(default_factory=lambda: np.zeros(6))
    base_guard: Callable[[np.ndarray], np.ndarray] | None = None

    # Forwarded to the parts (class attributes, not dataclass fields).
    weights = _Forward("controllers")
    obstacle = _Forward("controllers")
    subtasks = _Forward("report")
    failure_reason = _Forward("report")
    extra_summary = _Forward("report")
    event_sink = _Forward("report")
    detection_sink = _Forward("report")
    picked = _Forward("report")
    min_obstacle_distance = _Forward("report")

    def __post_init__(self) -> None:
        params = self.robot.params
        self.whole = TurtlebotSwiftPro(params)
        self.arm = SwiftPro(params.arm)
        self.report = RunReport(out=self.out)
        self.estimation = StateEstimation.dead_reckoning(self.robot, self.whole,
                                                         self.scenario.world.start_pose)
        self.controllers = ControllerBuilder(self.scenario.controller, self.whole, self.arm,
                                             params.arm_mount_yaw)
        t = self.scenario.targets
        priors = dict(t.get("known_objects", {}))
        if "object" in t and "known_object_position" in t:
            priors[t["object"]] = t["known_object_position"]
        for b in self.scenario.world.boxes:
            xy = priors.get(b.name, b.position[:2])
            self.known_objects[b.name] = Disc.around_box(xy[0], xy[1], b.size, b.name)

    # ------------------------------------------------------------- state estimation
    @property
    def dead_reckoning(self) -> StateEstimator:
        """The base pose estimator (dead reckoning, or SLAM in mission I); assigning one
        makes the mission use it from then on."""
        return self.estimation.estimator

    @dead_reckoning.setter
    def dead_reckoning(self, estimator: StateEstimator) -> None:
        self.estimation.use(estimator)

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
        """Read the joint states and advance the estimator (once per control tick)."""
        self.estimation.update()

    @property
    def base_pose(self) -> np.ndarray:
        """Estimated base pose ``[x, y, theta]`` (world NED)."""
        return self.estimation.estimator.pose

    @property
    def arm_q(self) -> np.ndarray:
        """Measured arm joints, rad."""
        return self.estimation.arm_q

    @property
    def q(self) -> np.ndarray:
        """Estimated whole-robot configuration ``[x, y, theta, q1..q4]``."""
        return self.estimation.q

    def ee_position(self) -> np.ndarray:
        """Estimated cup position in the world (base estimate + forward kinematics)."""
        return self.estimation.ee_position()

    def ee_yaw(self) -> float:
        """Estimated cup yaw in the world, rad."""
        return self.estimation.ee_yaw()

    def world_to_arm(self, p_world: np.ndarray) -> np.ndarray:
        """A world point in the arm frame ``A`` of the current (estimated) base pose."""
        return self.estimation.world_to_arm(p_world)

    def arm_to_world(self, p_arm: np.ndarray) -> np.ndarray:
        """A point of the arm frame ``A`` in the world."""
        return self.estimation.arm_to_world(p_arm)

    def base_to_world(self, p_base: np.ndarray) -> np.ndarray:
        """A point of the base frame ``R`` (x forward, y right, z down) in the world."""
        return self.estimation.base_to_world(p_base)

    # ------------------------------------------------------------- objects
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
        return self.controllers.joint_limits()

    def make_controller(self, goal: Goal) -> tuple[TaskPriority, Task]:
        """The task hierarchy of ``goal`` (see
        :meth:`~taskprio.missions.controllers.ControllerBuilder.for_goal`)."""
        return self.controllers.for_goal(goal, self.estimation)

    # ------------------------------------------------------------- reporting
    def say(self, text: str) -> None:
        """Report a mission event (log, progress display)."""
        self.report.say(self.time, text)

    def fail(self, reason: str) -> None:
        """Remember the first failure reason of the mission."""
        self.report.fail(self.time, reason)
