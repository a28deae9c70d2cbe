"""Controller construction of a mission run: the task-priority hierarchies of its motions.

Every motion builds a fresh :class:`~taskprio.TaskPriority` from the scenario's
:class:`~taskprio.missions.scenario.ControllerSettings`: set-based joint limits first, the
obstacle task on the base above them while an obstacle-avoidance scope is on, the EE task,
and the solution weighting of the whole robot while a weighting scope is on (see
:mod:`~taskprio.missions.switches`). Where the mission gives obstacle points
(:attr:`ControllerBuilder.clearance_points`: mission I's lidar scan and known boxes), every
whole-robot hierarchy starts with the set-based :class:`~taskprio.tasks.BaseClearanceTask`,
which keeps the base's footprint off them; :meth:`ControllerBuilder.update_clearance`
hands it the latest points before each step. (That task has no compiled kernel: the
``"auto"`` backend runs those controllers on the reference solver.)
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

import numpy as np

from taskprio import TaskPriority
from taskprio.robots import SwiftPro, TurtlebotSwiftPro
from taskprio.tasks import (
    BaseClearanceTask,
    BaseOrientationTask,
    ConfigurationTask,
    JointLimitTask,
    ObstacleTask,
    PositionTask,
    Task,
)

from .estimation import StateEstimation
from .goal import YAW_BLEND, Goal
from .scenario import ControllerSettings

__all__ = ["ControllerBuilder"]


class ControllerBuilder:
    """Builds the controllers of a mission's motions.

    Attributes:
        settings: gains and limits.
        whole, arm: kinematic models of the whole robot and of the arm alone.
        arm_mount_yaw: yaw of the arm frame in the base frame, rad.
        weights: solution weighting of whole-robot motions (a weighting scope), or ``None``.
        obstacle: the set-based obstacle task on the base (an obstacle-avoidance scope),
            or ``None``.
        clearance_points: ``None``, or a function giving the obstacle points (world x-y,
            ``n x 2``, m; the estimated pose's frame) that whole-robot motions keep the
            base's footprint :attr:`clearance_distance` from (the base-clearance task,
            highest priority).
        clearance_distance: the least clearance of the footprint from those points, m.
    """

    def __init__(self, settings: ControllerSettings, whole: TurtlebotSwiftPro, arm: SwiftPro,
                 arm_mount_yaw: float) -> None:
        self.settings = settings
        self.whole, self.arm = whole, arm
        self.arm_mount_yaw = float(arm_mount_yaw)
        self.weights: np.ndarray | None = None
        self.obstacle: ObstacleTask | None = None
        self.clearance_points: Callable[[], np.ndarray] | None = None
        self.clearance_distance = 0.03

    def base_clearance(self) -> list[Task]:
        """A fresh base-clearance task in a list, or an empty list without
        :attr:`clearance_points`."""
        if self.clearance_points is None:
            return []
        task = BaseClearanceTask(self.whole.params.footprint_circles,
                                 minimum_distance=self.clearance_distance,
                                 name="base_clearance")
        task.points = self.clearance_points()
        return [task]

    def update_clearance(self, controller: TaskPriority) -> None:
        """Give the base-clearance task of ``controller`` (if it has one) the latest
        obstacle points; call before each step."""
        source = self.clearance_points
        if source is None:
            return
        for task in controller.tasks:
            if type(task) is BaseClearanceTask:
                task.points = source()

    def obstacle_around(self, centre: np.ndarray) -> ObstacleTask:
        """The set-based obstacle task on the base: a vertical cylinder at ``centre`` (world
        x-y, m) with the settings' activation, release and gain."""
        s = self.settings
        c = np.asarray(centre, dtype=float)
        return ObstacleTask([c[0], c[1], 0.0], s.obstacle_activation, s.obstacle_release,
                            point="base", shape="cylinder", gain=s.obstacle_gain,
                            name="obstacle")

    def describe_obstacle(self, task: ObstacleTask) -> str:
        """``"obstacle avoidance on around [x, y] (activation .., release ..)"``."""
        s = self.settings
        c = np.asarray(task.centre, dtype=float)
        return (f"obstacle avoidance on around {np.round(c[:2], 3).tolist()} "
                f"(activation {s.obstacle_activation} m, release {s.obstacle_release} m)")

    def joint_limits(self) -> list[Task]:
        """Fresh set-based joint-limit tasks for the four arm joints."""
        s = self.settings
        return [
            JointLimitTask(j, activation=s.joint_limit_activation, release=s.joint_limit_release,
                           gain=s.joint_limit_gain)
            for j in ("q1", "q2", "q3", "q4")
        ]

    def arm_controller(self, tasks: Sequence[Task]) -> TaskPriority:
        """The arm alone: joint limits, then ``tasks`` (the base does not move)."""
        s = self.settings
        return TaskPriority(self.arm, [*self.joint_limits(), *tasks], damping=s.damping,
                            damping_region=s.damping_region,
                            max_velocity=np.array(s.max_velocity[2:]))

    def whole_controller(self, tasks: Sequence[Task],
                         weights: np.ndarray | None = None) -> TaskPriority:
        """The whole robot: (base clearance), joint limits, then ``tasks``, with
        ``weights`` (or none)."""
        s = self.settings
        return TaskPriority(self.whole, [*self.base_clearance(), *self.joint_limits(), *tasks],
                            damping=s.damping,
                            damping_region=s.damping_region,
                            max_velocity=np.array(s.max_velocity), weights=weights)

    def for_goal(self, goal: Goal, state: StateEstimation) -> tuple[TaskPriority, Task]:
        """The task hierarchy of ``goal``: (base clearance), (obstacle on the base), joint
        limits, EE task, (base heading); returns the controller and its EE task.

        For an arm-only goal the target is expressed in the arm frame of the base's current
        (estimated) pose, and the controller is the arm-alone one.
        """
        s = self.settings
        if goal.controller == "arm":
            target = state.world_to_arm(np.array(goal.position))
            model = self.arm
            yaw = None if goal.yaw is None else goal.yaw - (state.base_pose[2]
                                                            + self.arm_mount_yaw)
            max_velocity = np.array(s.max_velocity[2:])
            tasks: list[Task] = self.joint_limits()
        else:
            target = np.array(goal.position)
            model = self.whole
            yaw = goal.yaw
            max_velocity = np.array(s.max_velocity)
            tasks = (self.base_clearance()
                     + ([self.obstacle] if self.obstacle is not None else [])
                     + self.joint_limits())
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
