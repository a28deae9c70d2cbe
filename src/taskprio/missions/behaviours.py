"""The report's generic behaviours (section 4), as small py_trees classes.

Every behaviour gets the :class:`~taskprio.missions.context.MissionContext` of the run and
acts on the robot only through it. Timeouts count the robot's (simulated) time, not the wall
clock. A behaviour that fails writes why to the blackboard key ``failure_reason`` and to
the mission's log.

Blackboard keys: ``goal`` (a :class:`~taskprio.missions.context.Goal`), ``locations`` (the
list GetLocation pops from), ``failure_reason`` (str), ``marker_pose`` and
``marker_detected`` (task H).
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np
import py_trees
from py_trees.common import Access, Status

from taskprio.configuration import Configuration

from .context import Goal, MissionContext, MotionState, SubtaskRecord

__all__ = [
    "AdjustEE",
    "AtLocation",
    "FaceLocation",
    "GetLocation",
    "GoToLocation",
    "MissionBehaviour",
    "PickObject",
    "PlaceObject",
    "SetGoal",
    "SimTimeout",
    "TurnArm",
    "find_location",
]


class MissionBehaviour(py_trees.behaviour.Behaviour):
    """Base of the mission behaviours: the context, a blackboard client and a record of each
    finished run (outcome, simulated start and end time, reason)."""

    #: Whether finishing this behaviour counts as a sub-task in the summary.
    records_subtask = True
    #: Whether it commands motions (and so stops the robot when pre-empted).
    moves_robot = False

    def __init__(self, name: str, ctx: MissionContext) -> None:
        super().__init__(name)
        self.ctx = ctx
        self.blackboard = self.attach_blackboard_client(name=name)
        self.blackboard.register_key("failure_reason", access=Access.WRITE)
        self.start_time = 0.0
        self.reason = ""
        self.final_error: float | None = None

    def initialise(self) -> None:
        self.start_time = self.ctx.time
        self.reason = ""
        self.final_error = None
        if self.records_subtask:
            self.ctx.say(f"{self.name} ...")

    def motion_timeout(self, timeout: float | None) -> float:
        """``timeout`` (simulated s), or the scenario's sub-task timeout when ``None``."""
        return self.ctx.settings.subtask_timeout_s if timeout is None else timeout

    def settle(self, converged: bool, describe: Callable[[], str]) -> Status | None:
        """How a motion ends: SUCCESS (robot halted) once ``converged``, FAILURE (halted,
        with ``describe()`` in the reason) after ``self.timeout`` simulated seconds, else
        ``None`` (keep going)."""
        if converged:
            self.ctx.halt()
            return Status.SUCCESS
        if self.ctx.time - self.start_time > self.timeout:
            self.ctx.halt()
            return self.failure(f"timed out after {self.timeout:.0f} s with {describe()}")
        return None

    def failure(self, reason: str) -> Status:
        """Fail with ``reason`` (blackboard, log, summary)."""
        self.reason = reason
        self.blackboard.failure_reason = f"{self.name}: {reason}"
        self.ctx.fail(f"{self.name}: {reason}")
        return Status.FAILURE

    def terminate(self, new_status: Status) -> None:
        if new_status == Status.INVALID and self.moves_robot:
            self.ctx.halt()  # pre-empted: leave nothing moving
        if not self.records_subtask or new_status not in (Status.SUCCESS, Status.FAILURE):
            return
        record = SubtaskRecord(self.name, new_status.value, self.start_time, self.ctx.time,
                               self.reason, self.final_error)
        self.ctx.subtasks.append(record)
        if new_status == Status.SUCCESS:
            self.ctx.say(f"{self.name}: SUCCESS in {record.end_s - record.start_s:.1f} s")


class GoToLocation(MissionBehaviour):
    """Run the task-priority controller until every error of the EE task is below the
    tolerance (SUCCESS), RUNNING meanwhile; FAILURE after ``timeout`` simulated seconds.

    The goal is read from the blackboard key ``goal_key`` when the behaviour starts. A goal
    with ``controller="arm"`` runs the arm-alone controller (the base stays still).

    Args:
        name: sub-task name (e.g. ``"Move Down to Pick"``).
        ctx: the mission context.
        goal_key: blackboard key of the :class:`Goal`.
        timeout: simulated seconds before giving up; default the scenario's.
        tolerance: error threshold (m and rad); default the scenario's (0.01).
    """

    moves_robot = True

    def __init__(self, name: str, ctx: MissionContext, goal_key: str = "goal",
                 timeout: float | None = None, tolerance: float | None = None) -> None:
        super().__init__(name, ctx)
        self.goal_key = goal_key
        self.blackboard.register_key(goal_key, access=Access.READ)
        self.timeout = self.motion_timeout(timeout)
        self.tolerance = ctx.settings.tolerance if tolerance is None else tolerance
        self.goal: Goal | None = None
        self.state: MotionState | None = None

    def read_goal(self) -> Goal:
        """The goal this run drives to."""
        return self.blackboard.get(self.goal_key)

    def initialise(self) -> None:
        super().initialise()
        self.goal = self.read_goal()
        self.goal_tolerance = (self.tolerance if self.goal.tolerance is None
                               else self.goal.tolerance)
        controller, self.ee_task = self.ctx.make_controller(self.goal)
        self.state = MotionState(self.goal, controller)
        self.ctx.motion = self.state

    def update(self) -> Status:
        assert self.goal is not None and self.state is not None
        ctx, goal, state = self.ctx, self.goal, self.state
        controller = state.controller
        if goal.controller == "arm":
            ctx.command_arm_only(controller.step(ctx.arm_q))
        else:
            ctx.controllers.update_clearance(controller)  # the latest scan (mission I)
            zeta = controller.step(ctx.q)
            ctx.command_whole(zeta if ctx.base_guard is None else ctx.base_guard(zeta))
        err = controller.last.error_of(self.ee_task.name)
        e = err[:3]
        # np.linalg.norm's own arithmetic (sqrt of the dot product), without its checks
        state.position_error = (math.sqrt(float(e.dot(e)))
                                if type(e) is np.ndarray and e.dtype == np.float64
                                else float(np.linalg.norm(e)))
        state.yaw_error = float(abs(err[3])) if err.shape[0] == 4 else 0.0
        self.final_error = state.position_error
        distance = self.obstacle_distance()
        if distance is not None:
            ctx.min_obstacle_distance = min(ctx.min_obstacle_distance, distance)

        def describe() -> str:
            what = f"position error {state.position_error:.3f} m"
            if goal.yaw is not None:
                what += f", yaw error {state.yaw_error:.3f} rad"
            active = [n for n, a in zip(controller.last.names, controller.last.activations,
                                        strict=True) if a != 0 and n.startswith("JointLimit")]
            return what + (f"; joint limits active: {', '.join(active)}" if active else "")

        tol = self.goal_tolerance
        done = self.settle(state.position_error < tol and state.yaw_error < tol, describe)
        return Status.RUNNING if done is None else done

    def obstacle_distance(self) -> float | None:
        """Distance of the base from the obstacle of task H, if there is one."""
        if self.ctx.obstacle is None or self.goal is None or self.goal.controller != "whole":
            return None
        return self.ctx.obstacle.distance(Configuration(self.ctx.whole, self.ctx.q))

    def terminate(self, new_status: Status) -> None:
        if self.ctx.motion is self.state and new_status != Status.RUNNING:
            self.ctx.motion = None
        super().terminate(new_status)


class AdjustEE(GoToLocation):
    """Move the cup to the home position with the arm-alone controller (the base stays).

    The home position is the cup position of the scenario's ``home_arm`` joints.
    """

    def read_goal(self) -> Goal:
        home = self.ctx.arm.ee_position(np.array(self.ctx.scenario.home_arm))
        return Goal(tuple(self.ctx.arm_to_world(home)), controller="arm", label="home")


class AtLocation(MissionBehaviour):
    """SUCCESS if the cup is already within the tolerance of the blackboard goal (forward
    kinematics of the estimated configuration), FAILURE otherwise."""

    records_subtask = False

    def __init__(self, name: str, ctx: MissionContext, goal_key: str = "goal",
                 tolerance: float | None = None) -> None:
        super().__init__(name, ctx)
        self.goal_key = goal_key
        self.blackboard.register_key(goal_key, access=Access.READ)
        self.tolerance = ctx.settings.tolerance if tolerance is None else tolerance

    def update(self) -> Status:
        goal: Goal = self.blackboard.get(self.goal_key)
        err = float(np.linalg.norm(np.array(goal.position) - self.ctx.ee_position()))
        if goal.yaw is not None:
            yaw_err = abs(math.remainder(goal.yaw - self.ctx.ee_yaw(), 2 * math.pi))
            if yaw_err >= self.tolerance:
                return Status.FAILURE
        return Status.SUCCESS if err < self.tolerance else Status.FAILURE


class GetLocation(MissionBehaviour):
    """Pop the next location from the blackboard list ``locations`` into ``goal``: SUCCESS,
    or FAILURE when the list is empty."""

    records_subtask = False

    def __init__(self, name: str, ctx: MissionContext, controller: str = "whole") -> None:
        super().__init__(name, ctx)
        self.controller = controller
        self.blackboard.register_key("locations", access=Access.WRITE)
        self.blackboard.register_key("goal", access=Access.WRITE)

    def update(self) -> Status:
        locations = list(self.blackboard.get("locations"))
        if not locations:
            return Status.FAILURE
        loc = locations.pop(0)
        self.blackboard.locations = locations
        yaw = loc[3] if len(loc) > 3 else None
        self.blackboard.goal = Goal(tuple(loc[:3]), yaw, self.controller, label=self.name)
        return Status.SUCCESS


class SetGoal(MissionBehaviour):
    """Write a goal computed when the behaviour runs (from the state, a detection...).

    This is the report's ``SetBlackboardVariable`` for locations that depend on run-time
    information; ``make_goal`` returns the :class:`Goal` (or raises ``ValueError`` with the
    reason, which fails the behaviour).
    """

    records_subtask = False

    def __init__(self, name: str, ctx: MissionContext, make_goal: Callable[[], Goal],
                 key: str = "goal") -> None:
        super().__init__(name, ctx)
        self.make_goal = make_goal
        self.key = key
        self.blackboard.register_key(key, access=Access.WRITE)

    def update(self) -> Status:
        try:
            goal = self.make_goal()
        except ValueError as exc:
            return self.failure(str(exc))
        self.blackboard.set(self.key, goal)
        return Status.SUCCESS


class PickObject(MissionBehaviour):
    """Switch the suction on and, until an object is held, lower the cup slowly with the
    arm-alone controller (as a real cup is pressed onto an object). SUCCESS when an object
    is held; FAILURE when the cup went ``max_depth`` lower without one, or on timeout.

    Args:
        speed: lowering speed, m/s.
        max_depth: how far below the start height to look for the object, m.
    """

    moves_robot = True

    def __init__(self, name: str, ctx: MissionContext, speed: float = 0.01,
                 max_depth: float = 0.03, timeout: float = 10.0) -> None:
        super().__init__(name, ctx)
        self.speed, self.max_depth, self.timeout = speed, max_depth, timeout

    def initialise(self) -> None:
        super().initialise()
        self.ctx.robot.set_suction(True)
        self.start = self.ctx.ee_position()
        self.depth = 0.0
        self.controller = None

    def update(self) -> Status:
        ctx = self.ctx
        if ctx.robot.object_held:
            ctx.halt()
            ctx.say(f"{self.name}: holding {ctx.robot.held_object!r}")
            ctx.object_picked(str(ctx.robot.held_object))
            return Status.SUCCESS
        if self.depth >= self.max_depth or ctx.time - self.start_time > self.timeout:
            ctx.halt()
            ctx.robot.set_suction(False)
            return self.failure(f"no object under the cup within {self.max_depth * 100:.0f} cm "
                                f"below {np.round(self.start, 3).tolist()}")
        self.depth += self.speed * ctx.dt
        target = self.start + np.array([0.0, 0.0, self.depth])  # z is down
        if self.controller is None:
            self.controller, self.task = ctx.make_controller(Goal(tuple(target),
                                                                  controller="arm"))
        self.task.target = ctx.world_to_arm(target)
        ctx.command_arm_only(self.controller.step(ctx.arm_q))
        return Status.RUNNING


class PlaceObject(MissionBehaviour):
    """Switch the suction off and wait ``settle`` simulated seconds for the object to land.

    FAILURE if no object was held (nothing to place).
    """

    def __init__(self, name: str, ctx: MissionContext, settle: float = 1.0) -> None:
        super().__init__(name, ctx)
        self.settle = settle

    def initialise(self) -> None:
        super().initialise()
        self.had_object = self.ctx.robot.held_object
        self.ctx.halt()
        self.ctx.robot.set_suction(False)

    def update(self) -> Status:
        if self.had_object is None:
            return self.failure("the cup held no object to place")
        if self.ctx.time - self.start_time < self.settle:
            return Status.RUNNING
        self.ctx.say(f"{self.name}: released {self.had_object!r}")
        self.ctx.object_placed(str(self.had_object))
        return Status.SUCCESS


class TurnArm(MissionBehaviour):
    """Turn the arm's base joint q1 to ``q1_target`` keeping q2 and q3 as they are (the
    report's "turn the EE to the platform while holding the object")."""

    moves_robot = True

    def __init__(self, name: str, ctx: MissionContext, q1_target: float,
                 timeout: float | None = None) -> None:
        super().__init__(name, ctx)
        self.q1_target = q1_target
        self.timeout = self.motion_timeout(timeout)

    def initialise(self) -> None:
        super().initialise()
        from taskprio.tasks import JointPositionTask

        q = self.ctx.arm_q
        s = self.ctx.settings
        self.tasks = [
            JointPositionTask("q1", self.q1_target, gain=s.position_gain, name="q1"),
            JointPositionTask("q2", float(q[1]), gain=s.position_gain, name="q2"),
            JointPositionTask("q3", float(q[2]), gain=s.position_gain, name="q3"),
        ]
        self.controller = self.ctx.controllers.arm_controller(self.tasks)

    def update(self) -> Status:
        ctx = self.ctx
        dq = self.controller.step(ctx.arm_q)
        err = abs(float(self.controller.last.error_of("q1")[0]))
        self.final_error = err
        done = self.settle(err < ctx.settings.tolerance, lambda: f"q1 error {err:.3f} rad")
        if done is None:
            ctx.command_arm_only(dq)
            return Status.RUNNING
        return done


class FaceLocation(MissionBehaviour):
    """Turn the base in place towards a world point (``target()``, x-y) with the
    whole-robot controller: the base heading task, the arm held where it is. SUCCESS when
    the heading error is below ``tolerance`` rad. Drives to far or rear goals start with it,
    so that the EE task then pulls the non-holonomic base forwards."""

    moves_robot = True

    def __init__(self, name: str, ctx: MissionContext, target: Callable[[], np.ndarray],
                 tolerance: float = 0.05, timeout: float | None = None) -> None:
        super().__init__(name, ctx)
        self.target = target
        self.tolerance = tolerance
        self.timeout = self.motion_timeout(timeout)

    def initialise(self) -> None:
        super().initialise()
        from taskprio.tasks import BaseOrientationTask, JointPositionTask

        s = self.ctx.settings
        xy = np.asarray(self.target(), dtype=float)[:2]
        d = xy - self.ctx.base_pose[:2]
        heading = math.atan2(d[1], d[0]) if float(np.hypot(*d)) > 1e-6 else self.ctx.base_pose[2]
        self.heading_task = BaseOrientationTask(heading, gain=s.yaw_gain, name="heading")
        holds = [JointPositionTask(j, float(qj), gain=s.position_gain, name=f"hold {j}")
                 for j, qj in zip(("q1", "q2", "q3", "q4"), self.ctx.arm_q, strict=True)]
        self.controller = self.ctx.controllers.whole_controller([self.heading_task, *holds])

    def update(self) -> Status:
        ctx = self.ctx
        ctx.controllers.update_clearance(self.controller)
        zeta = self.controller.step(ctx.q)
        last = self.controller.last
        if not any(a != 0.0 for n, a in zip(last.names, last.activations, strict=True)
                   if n == "base_clearance"):
            # In place: the heading task alone asks for no forward motion (the base
            # clearance, when on, may back the base off a wall as it turns).
            zeta[0] = 0.0
        err = abs(float(self.controller.last.error_of("heading")[0]))
        self.final_error = err
        done = self.settle(err < self.tolerance, lambda: f"heading error {err:.3f} rad")
        if done is None:
            ctx.command_whole(zeta if ctx.base_guard is None else ctx.base_guard(zeta))
            return Status.RUNNING
        return done


class SimTimeout(py_trees.decorators.Decorator):
    """Fail the child when it has been RUNNING for ``duration`` seconds of the robot's
    clock (py_trees' own ``Timeout`` counts wall time)."""

    def __init__(self, name: str, child: py_trees.behaviour.Behaviour, ctx: MissionContext,
                 duration: float) -> None:
        super().__init__(name=name, child=child)
        self.ctx = ctx
        self.duration = duration
        self.start = 0.0

    def initialise(self) -> None:
        self.start = self.ctx.time

    def update(self) -> Status:
        if self.decorated.status == Status.RUNNING and self.ctx.time - self.start > self.duration:
            self.ctx.fail(f"{self.decorated.name}: no result within {self.duration:.0f} s")
            return Status.FAILURE
        return self.decorated.status


def find_location(name: str, ctx: MissionContext, goal_key: str = "goal",
                  timeout: float | None = None) -> py_trees.composites.Selector:
    """The report's FindLocation selector: AtLocation, else GoToLocation."""
    return py_trees.composites.Selector(
        name=f"FindLocation: {name}", memory=True,
        children=[AtLocation(f"AtLocation: {name}", ctx, goal_key),
                  GoToLocation(name, ctx, goal_key, timeout=timeout)],
    )
