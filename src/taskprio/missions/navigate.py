"""Moving the base among known objects: approach poses and a turn-drive-turn behaviour.

* :func:`approach_pose`: where the base stands to reach a target from a chosen side (the
  robot's side of the target, or the nearest free side), the cup ``distance`` short of it;
* :func:`configuration_base_pose`: where the base stands so that the arm, in its home
  posture, points along a configuration target's yaw (task D);
* :class:`DriveBase`: turn in place, drive straight, turn in place along a detour planned
  by :func:`taskprio.navigation.detour.plan_detour`, with the arm held; the footprint
  (platform included) keeps clear of every known object, it backs off first when it cannot
  turn where it stands, and it fails with the reason when no way exists.

The known objects are :attr:`MissionContext.known_objects` (what the mission believes, never
the simulator's ground truth).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence

import numpy as np
from py_trees.common import Status

from taskprio.navigation.detour import plan_detour
from taskprio.navigation.footprint import Disc, Footprint

from .behaviours import MissionBehaviour
from .context import MissionContext

__all__ = ["DriveBase", "approach_pose", "configuration_base_pose"]

#: Clearance the base keeps from known objects while it drives and turns, m.
DRIVE_MARGIN = 0.03


def home_ee_offset(ctx: MissionContext) -> np.ndarray:
    """Cup position in the base frame (x forward, y right) with the arm at ``home_arm``."""
    q = np.array([0.0, 0.0, 0.0, *ctx.scenario.home_arm])
    return ctx.whole.ee_position(q)[:2]


def _base_for_ee(ee_xy: np.ndarray, heading: float, offset: np.ndarray) -> np.ndarray:
    c, s = math.cos(heading), math.sin(heading)
    return ee_xy - np.array([c * offset[0] - s * offset[1], s * offset[0] + c * offset[1]])


def approach_pose(ctx: MissionContext, target_xy: Sequence[float], distance: float,
                  side: str = "robot", exclude: Sequence[str] = ()
                  ) -> tuple[np.ndarray, float, np.ndarray]:
    """``(base_xy, heading, cup_xy)``: the base faces ``target_xy`` with the cup (home
    posture) ``distance`` short of it, approaching from ``side``.

    ``side``: ``"robot"`` (the side facing the robot now; if that pose is not clear of the
    known objects, the nearest free one), ``"free"`` (the same), or a world direction
    ``"+x"``, ``"-x"``, ``"+y"``, ``"-y"`` (the cup on that side of the target).

    Raises:
        ValueError: no side leaves the footprint clear of the known objects.
    """
    target = np.asarray(target_xy, dtype=float)[:2]
    offset = home_ee_offset(ctx)
    fp = Footprint(ctx.robot.params)
    objects = [d for n, d in ctx.known_objects.items() if n not in exclude]
    fixed = {"+x": math.pi, "-x": 0.0, "+y": -math.pi / 2, "-y": math.pi / 2}
    if side in fixed:
        candidates = [fixed[side]]
    else:
        d = target - ctx.base_pose[:2]
        base_dir = math.atan2(d[1], d[0]) if float(np.hypot(*d)) > 1e-6 else ctx.base_pose[2]
        steps = [0.0]
        for k in range(1, 7):
            steps += [k * math.pi / 6, -k * math.pi / 6]
        candidates = [base_dir + s for s in steps[:12]]
    for heading in candidates:
        u = np.array([math.cos(heading), math.sin(heading)])
        cup = target - distance * u
        # The base faces the target: the heading is that of the cup's approach line, so
        # the final whole-robot motion pulls it straight forwards.
        base = _base_for_ee(cup, heading, offset)
        if fp.clearance((base[0], base[1], heading), objects) >= DRIVE_MARGIN:
            return base, heading, cup
    raise ValueError(f"no free side to approach {np.round(target, 3).tolist()} from: the "
                     f"known objects {[o.name for o in objects]} block every one")


def configuration_base_pose(ctx: MissionContext, target: Sequence[float], distance: float
                            ) -> tuple[np.ndarray, float]:
    """``(base_xy, heading)`` for a configuration target ``[x, y, z, yaw]``: the arm in its
    home posture points along ``yaw`` (so the wrist q4 ends near 0, mid-range) with the cup
    ``distance`` short of the target along that direction."""
    x, y, _, yaw = (float(v) for v in target)
    q1 = float(ctx.scenario.home_arm[0])
    mount = ctx.robot.params.arm_mount_yaw
    heading = math.remainder(yaw - (q1 + mount) - float(ctx.scenario.home_arm[3]), 2 * math.pi)
    arm_dir = heading + q1 + mount
    u = np.array([math.cos(arm_dir), math.sin(arm_dir)])
    cup = np.array([x, y]) - distance * u
    return _base_for_ee(cup, heading, home_ee_offset(ctx)), heading


class DriveBase(MissionBehaviour):
    """Drive the base to ``goal()`` = ``(xy, heading or None)`` by turn-drive-turn legs
    around the known objects, the arm held. FAILURE (with the reason) when no path exists
    or after the sub-task timeout.

    Args:
        goal: computed when the behaviour starts.
        exclude: names of known objects not to avoid (none by default).
        margin: clearance kept from the objects, m.
    """

    moves_robot = True

    def __init__(self, name: str, ctx: MissionContext,
                 goal: Callable[[], tuple[Sequence[float], float | None]],
                 exclude: Sequence[str] = (), margin: float = DRIVE_MARGIN,
                 timeout: float | None = None) -> None:
        super().__init__(name, ctx)
        self.goal = goal
        self.exclude = tuple(exclude)
        self.margin = margin
        self.timeout = self.motion_timeout(timeout)
        self.legs: list[tuple[str, object]] = []

    def objects(self) -> list[Disc]:
        return [d for n, d in self.ctx.known_objects.items() if n not in self.exclude]

    def initialise(self) -> None:
        super().initialise()
        self.legs = []
        try:
            xy, heading = self.goal()
        except ValueError as exc:
            self.plan_error = str(exc)
            return
        self.plan_error = ""
        fp = Footprint(self.ctx.robot.params)
        objects = self.objects()
        pose = self.ctx.base_pose.copy()
        goal = np.asarray(xy, dtype=float)[:2]
        legs: list[tuple[str, object]] = []
        plan = None
        if float(np.hypot(*(goal - pose[:2]))) < 0.02:
            plan_pose, waypoints = pose, []
        else:
            for back in (0.0, 0.1, 0.2, 0.3, 0.4):
                u = np.array([math.cos(pose[2]), math.sin(pose[2])])
                start = pose[:2] - back * u
                if back and not fp.drive_clear(pose[:2], start, objects, self.margin,
                                               reverse=True):
                    break
                plan = plan_detour((start[0], start[1], pose[2]), goal, objects, fp,
                                   self.margin)
                if plan is not None:
                    if back:
                        legs.append(("drive", (start, True)))
                    break
            if plan is None:
                self.plan_error = (
                    f"no collision-free way for the base from "
                    f"{np.round(pose[:2], 3).tolist()} to {np.round(goal, 3).tolist()} "
                    f"among the known objects {[o.name for o in objects]}")
                return
            waypoints = list(plan.waypoints)
            prev = legs[-1][1][0] if legs else pose[:2]  # type: ignore[index]
            last_heading = pose[2]
            for wp in waypoints:
                d = np.asarray(wp) - prev
                heading_k = math.atan2(d[1], d[0])
                way = fp.turn_direction((prev[0], prev[1], last_heading), heading_k, objects,
                                        self.margin)
                legs.append(("turn", (heading_k, way or 0)))
                legs.append(("drive", (np.asarray(wp), False)))
                prev = np.asarray(wp)
                last_heading = heading_k
            plan_pose = np.array([goal[0], goal[1], last_heading])
        if heading is not None:
            way = fp.turn_direction(plan_pose, heading, objects, self.margin)
            if way == 0:
                self.plan_error = (f"cannot turn in place at {np.round(goal, 3).tolist()} "
                                   f"to heading {heading:.2f} rad: a known object is in the "
                                   "platform's way")
                return
            legs.append(("turn", (heading, way)))
        self.legs = legs
        if plan is not None and not plan.direct:
            self.ctx.say(f"{self.name}: detour via "
                         f"{[list(np.round(w, 2)) for w in plan.waypoints[:-1]]}")

    def update(self) -> Status:
        ctx = self.ctx
        if self.plan_error:
            ctx.halt()
            return self.failure(self.plan_error)
        if ctx.time - self.start_time > self.timeout:
            ctx.halt()
            return self.failure(f"timed out after {self.timeout:.0f} s with {len(self.legs)} "
                                "legs to go")
        vmax, wmax = ctx.settings.max_velocity[0], ctx.settings.max_velocity[1]
        while self.legs:
            kind, arg = self.legs[0]
            x, y, th = ctx.base_pose.tolist()  # floats: this runs every tick
            if kind == "turn":
                heading, way = arg  # type: ignore[misc]
                err = math.remainder(float(heading) - th, 2 * math.pi)
                if abs(err) < 0.01:
                    self.legs.pop(0)
                    continue
                if way and err * way < 0 and abs(err) > 0.3:  # the long way round, as planned
                    err += way * 2 * math.pi
                w = max(-wmax, min(wmax, 2.0 * err))
                if abs(w) < 0.05:
                    w = math.copysign(0.05, err)
                ctx.command_whole(np.array([0.0, w, 0.0, 0.0, 0.0, 0.0]))
                return Status.RUNNING
            target, reverse = arg  # type: ignore[misc]
            tx, ty = np.asarray(target, dtype=float).tolist()
            dx, dy = tx - x, ty - y
            # the dot product as numpy computes it (the same bits as before)
            along = float(np.array([dx, dy]) @ np.array([math.cos(th), math.sin(th)]))
            if reverse:
                along = -along
            if along < 0.005:
                self.legs.pop(0)
                continue
            v = max(-vmax, min(vmax, 1.0 * along + 0.02))
            w = 0.0
            dist = float(np.hypot(dx, dy))
            if dist > 0.05:  # steer towards the point (away from it when reversing)
                aim = math.atan2(dy, dx) + (math.pi if reverse else 0.0)
                w = max(-wmax, min(wmax, 2.0 * math.remainder(aim - th, 2 * math.pi)))
            ctx.command_whole(np.array([-v if reverse else v, w, 0.0, 0.0, 0.0, 0.0]))
            return Status.RUNNING
        ctx.halt()
        return Status.SUCCESS
