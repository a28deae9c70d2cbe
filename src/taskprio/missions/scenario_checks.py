"""Checks of a scenario as a whole: values that are valid one by one but make no sense
together (a box inside the robot, a place target inside a wall, a control rate no
simulator can follow).

:func:`check_scenario` runs when a scenario file is read (``load_scenario``); a problem
raises :class:`~taskprio.missions.scenario.ScenarioError` naming the file, the key and the
value. Geometry is in the world frame NED (z down, the floor is z = 0), in metres; the
footprints are checked in the floor plane, with a tolerance of :data:`TOUCH_TOLERANCE` so
that objects may touch.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Callable, Sequence

import numpy as np

from taskprio.robots.params import TURTLEBOT
from taskprio.sim.world import Box, CylinderObstacle, Wall
from taskprio.validation import short_repr

__all__ = [
    "CONTROL_RATE_RANGE_HZ",
    "MAX_SCENE_RADIUS_M",
    "REACH_TOLERANCE",
    "TOUCH_TOLERANCE",
    "arm_reach_problem",
    "check_arm_only_reach",
    "check_scenario",
    "cup_height_range",
]

#: Allowed control rates, Hz. MuJoCo advances in whole physics steps of 4 ms, so above
#: 250 Hz a tick would not advance the simulation at all (``control_rate_hz = 1e9`` ran
#: for ever); below 5 Hz one tick at full speed moves the base 10 cm blind, more than the
#: margins of the joint-limit and obstacle tasks.
CONTROL_RATE_RANGE_HZ = (5.0, 250.0)
#: Everything in a scenario (objects, walls, targets) lies within this distance of the
#: robot's start, m: 100 m is more than three minutes of driving at full speed; a value
#: beyond it (a start pose of 1e308, a place target 5 km away) is a mistake.
MAX_SCENE_RADIUS_M = 100.0
#: Objects may touch: an overlap smaller than this is accepted, m.
TOUCH_TOLERANCE = 1e-3

Fail = Callable[[str, object, str], Exception]


@functools.lru_cache(maxsize=1)
def cup_height_range() -> tuple[float, float]:
    """Lowest and highest height above the floor that the suction cup tip reaches, m
    (over the joint limits of q2 and q3; q1, q4 and the base do not change it)."""
    from taskprio.robots import turtlebot_swiftpro

    robot = turtlebot_swiftpro()
    arm = TURTLEBOT.arm
    heights = []
    for q2 in np.linspace(arm.lower_limits[1], arm.upper_limits[1], 61):
        for q3 in np.linspace(arm.lower_limits[2], arm.upper_limits[2], 61):
            q = np.array([0.0, 0.0, 0.0, 0.0, q2, q3, 0.0])
            heights.append(-float(robot.ee_position(q)[2]))
    return min(heights), max(heights)


#: How close (m) the cup must get to a point for it to count as reachable (the sub-task
#: tolerance is 0.01 m).
REACH_TOLERANCE = 0.015


@functools.lru_cache(maxsize=1)
def _arm_reach_grid() -> tuple[np.ndarray, np.ndarray]:
    """Horizontal distance from the arm's axis and height above the floor of the cup tip
    over a 161 x 161 grid of (q2, q3) inside their limits (eq. 10-12), m."""
    arm, base = TURTLEBOT.arm, TURTLEBOT
    q2 = np.linspace(arm.lower_limits[1], arm.upper_limits[1], 161)[:, None]
    q3 = np.linspace(arm.lower_limits[2], arm.upper_limits[2], 161)[None, :]
    reach = (arm.upper_arm * np.cos(q3) - arm.lower_arm * np.sin(q2) + arm.wrist_offset
             + arm.shoulder_offset)
    height = (base.arm_mount_height - arm.cup_drop + arm.base_height
              + arm.lower_arm * np.cos(q2) + arm.upper_arm * np.sin(q3))
    return reach.ravel(), height.ravel()


def arm_reach_problem(start_pose: Sequence[float], point: Sequence[float]) -> str | None:
    """Why the arm alone (the base still at ``start_pose``) cannot bring the cup tip to
    ``point`` (world NED, m), or ``None`` if it can."""
    x, y, theta = (float(v) for v in start_pose)
    mx = TURTLEBOT.arm_mount_x
    ax, ay = x + mx * math.cos(theta), y + mx * math.sin(theta)  # the arm's vertical axis
    dx, dy = point[0] - ax, point[1] - ay
    distance, height = math.hypot(dx, dy), -float(point[2])
    lo, hi = TURTLEBOT.arm.lower_limits[0], TURTLEBOT.arm.upper_limits[0]
    q1 = math.remainder(math.atan2(dy, dx) - theta - TURTLEBOT.arm_mount_yaw, math.tau)
    slack = REACH_TOLERANCE / max(distance, 1e-6)
    if not lo - slack <= q1 <= hi + slack:
        return (f"it is behind the arm's sweep (the arm turns q1 in [{lo:.3f}, {hi:.3f}] rad; "
                f"this point needs q1 = {q1:.3f})")
    reach, heights = _arm_reach_grid()
    gap = float(np.min(np.hypot(reach - distance, heights - height)))
    if gap > REACH_TOLERANCE:
        return (f"the cup gets no closer than {gap:.3f} m to it ({distance:.3f} m from the "
                f"arm's axis, {height:.3f} m above the floor)")
    return None


# ----------------------------------------------------------------------------- geometry
Rect = tuple[float, float, float, float, float]  # centre x, y, half sizes, yaw
Circle = tuple[float, float, float]  # centre x, y, radius


def _box_rect(box: Box, at: Sequence[float] | None = None) -> Rect:
    x, y = (box.position[0], box.position[1]) if at is None else (at[0], at[1])
    return (x, y, box.size[0] / 2, box.size[1] / 2, box.yaw)


def _wall_rect(wall: Wall) -> Rect:
    (x0, y0), (x1, y1) = wall.start, wall.end
    return ((x0 + x1) / 2, (y0 + y1) / 2, math.dist(wall.start, wall.end) / 2,
            wall.thickness / 2, math.atan2(y1 - y0, x1 - x0))


def _rect_circle_overlap(rect: Rect, circle: Circle) -> bool:
    cx, cy, hx, hy, yaw = rect
    px, py, r = circle
    c, s = math.cos(yaw), math.sin(yaw)
    dx, dy = px - cx, py - cy
    lx, ly = c * dx + s * dy, -s * dx + c * dy  # the circle's centre in the rect's frame
    nx, ny = min(max(lx, -hx), hx), min(max(ly, -hy), hy)
    return math.hypot(lx - nx, ly - ny) < r - TOUCH_TOLERANCE


def _corners(rect: Rect) -> list[tuple[float, float]]:
    cx, cy, hx, hy, yaw = rect
    c, s = math.cos(yaw), math.sin(yaw)
    return [(cx + c * u - s * v, cy + s * u + c * v)
            for u, v in ((hx, hy), (-hx, hy), (-hx, -hy), (hx, -hy))]


def _rect_rect_overlap(a: Rect, b: Rect) -> bool:
    """Separating-axis test: the rectangles overlap by more than the tolerance."""
    ca, cb = _corners(a), _corners(b)
    for yaw in (a[4], a[4] + math.pi / 2, b[4], b[4] + math.pi / 2):
        ax, ay = math.cos(yaw), math.sin(yaw)
        pa = [ax * x + ay * y for x, y in ca]
        pb = [ax * x + ay * y for x, y in cb]
        if min(max(pa), max(pb)) - max(min(pa), min(pb)) <= TOUCH_TOLERANCE:
            return False
    return True


def _circle_circle_overlap(a: Circle, b: Circle) -> bool:
    return math.hypot(a[0] - b[0], a[1] - b[1]) < a[2] + b[2] - TOUCH_TOLERANCE


def _xy(values: Sequence[float]) -> list[float]:
    return [round(float(v), 6) for v in values]


# ----------------------------------------------------------------------------- checks
def check_scenario(scenario: object, fail: Fail) -> None:
    """Raise ``fail(key, value, problem)`` for the first whole-scenario problem.

    Args:
        scenario: the parsed :class:`~taskprio.missions.scenario.Scenario`.
        fail: builds the error (it adds the file name).
    """
    world = scenario.world  # type: ignore[attr-defined]
    controller = scenario.controller  # type: ignore[attr-defined]
    targets = scenario.targets  # type: ignore[attr-defined]
    lo, hi = CONTROL_RATE_RANGE_HZ
    rate = controller.control_rate_hz
    if not lo <= rate <= hi:
        raise fail("controller.control_rate_hz", rate,
                   f"must be between {lo:g} and {hi:g} Hz: MuJoCo advances in whole 4 ms "
                   f"physics steps (at most {hi:g} ticks per simulated second), and below "
                   f"{lo:g} Hz a tick at full speed moves the robot more than the margins "
                   "of its set-based tasks")

    x0, y0, theta = world.start_pose
    start = (x0, y0)
    if abs(theta) > 2 * math.pi:
        raise fail("robot.start_pose", list(world.start_pose),
                   "theta must be in [-2 pi, 2 pi] rad")
    if math.hypot(x0, y0) > 1e4:
        raise fail("robot.start_pose", list(world.start_pose),
                   "x, y must be within 10 km of the world origin")

    def near(key: str, value: object, xy: Sequence[float], what: str) -> None:
        d = math.dist(start, xy)
        if d > MAX_SCENE_RADIUS_M:
            raise fail(key, value,
                       f"{what} is {d:.4g} m from the robot's start pose {_xy(start)}; "
                       f"everything must lie within {MAX_SCENE_RADIUS_M:g} m of it")

    footprint: Circle = (x0, y0, TURTLEBOT.body_radius)
    robot_words = (f"the robot's start footprint (a circle of radius "
                   f"{TURTLEBOT.body_radius} m around robot.start_pose {_xy(start)})")
    walls: list[tuple[str, Wall, Rect]] = []
    for i, wall in enumerate(world.walls):
        key = f"walls[{i}]"
        for end in ("start", "end"):
            near(f"{key}.{end}", _xy(getattr(wall, end)), getattr(wall, end), "the wall")
        rect = _wall_rect(wall)
        if _rect_circle_overlap(rect, footprint):
            raise fail(key, {"start": _xy(wall.start), "end": _xy(wall.end)},
                       f"the wall runs through {robot_words}")
        walls.append((key, wall, rect))
    posts: list[tuple[str, CylinderObstacle, Circle]] = []
    for i, post in enumerate(world.obstacles):
        key = f"obstacles[{i}]"
        near(f"{key}.centre", _xy(post.centre), post.centre, "the obstacle")
        circle = (post.centre[0], post.centre[1], post.radius)
        if _circle_circle_overlap(circle, footprint):
            raise fail(f"{key}.centre", _xy(post.centre), f"the obstacle overlaps {robot_words}")
        posts.append((key, post, circle))

    low, high = cup_height_range()
    for i, box in enumerate(world.boxes):
        key = f"boxes[{i}].position"
        value = _xy(box.position)
        label = short_repr(box.name)
        near(key, value, box.position[:2], f"box {label}")
        bottom = -(box.position[2] + box.size[2] / 2)  # height above the floor
        top = bottom + box.size[2]
        if bottom < -TOUCH_TOLERANCE:
            raise fail(key, value,
                       f"box {label} reaches {-bottom:.3g} m below the floor (NED: the "
                       f"floor is z = 0 and z points down; a box on the floor has centre "
                       f"z = -size_z / 2 = {-box.size[2] / 2:g})")
        if bottom > high:
            raise fail(key, value,
                       f"box {label} floats {bottom:.3g} m above the floor, above the "
                       f"highest point the cup reaches ({high:.3f} m)")
        rect = _box_rect(box)
        if _rect_circle_overlap(rect, footprint):
            raise fail(key, value, f"box {label} overlaps {robot_words}")
        for wall_key, wall, wall_rect in walls:
            if bottom < wall.height and _rect_rect_overlap(rect, wall_rect):
                raise fail(key, value, f"box {label} overlaps {wall_key}")
        for post_key, post, circle in posts:
            if bottom < post.height and _rect_circle_overlap(rect, circle):
                raise fail(key, value, f"box {label} overlaps {post_key}")
        for j, other in enumerate(world.boxes[:i]):
            other_bottom = -(other.position[2] + other.size[2] / 2)
            if (bottom < other_bottom + other.size[2] - TOUCH_TOLERANCE
                    and other_bottom < top - TOUCH_TOLERANCE
                    and _rect_rect_overlap(rect, _box_rect(other))):
                raise fail(key, value, f"box {label} overlaps boxes[{j}] "
                                       f"({short_repr(other.name)})")

    name = targets.get("object")
    label = short_repr(name)
    if name is not None:
        box = world.box(name)
        top = -(box.position[2] - box.size[2] / 2)
        if top > high + TOUCH_TOLERANCE or top < low - 0.005:
            raise fail("targets.object", name,
                       f"the top of box {label} is {top:.3f} m above the floor, outside the "
                       f"heights the cup reaches ({low:.3f} to {high:.3f} m)")
    for key in ("place", "known_object_position"):
        if key in targets:
            near(f"targets.{key}", list(targets[key]), targets[key], f"targets.{key}")
    for i, loc in enumerate(targets.get("locations", [])):
        near(f"targets.locations[{i}]", list(loc), loc[:2], "the location")
    if "place" in targets and name is not None:
        box = world.box(name)
        rect = _box_rect(box, at=targets["place"])
        value = list(targets["place"])
        for wall_key, _wall, wall_rect in walls:
            if _rect_rect_overlap(rect, wall_rect):
                raise fail("targets.place", value,
                           f"box {label} placed there would be inside {wall_key}")
        for post_key, _post, circle in posts:
            if _rect_circle_overlap(rect, circle):
                raise fail("targets.place", value,
                           f"box {label} placed there would be inside {post_key}")
        for j, other in enumerate(world.boxes):
            if other.name != name and _rect_rect_overlap(rect, _box_rect(other)):
                raise fail("targets.place", value,
                           f"box {label} placed there would overlap boxes[{j}] "
                           f"({short_repr(other.name)})")


def check_arm_only_reach(scenario: object, fail: Fail) -> None:
    """Missions that move the arm alone (E, F; their registry records run this check):
    the top of ``targets.object`` and the approach point ``clearance`` above it must be
    within the arm's reach from ``robot.start_pose``."""
    world = scenario.world  # type: ignore[attr-defined]
    targets = scenario.targets  # type: ignore[attr-defined]
    name = targets.get("object")
    if name is None:
        return
    label = short_repr(name)
    top = world.box(name).top_centre
    above = top - np.array([0.0, 0.0, targets["clearance"]])
    for what, point in (("the top of", top), ("the approach point above", above)):
        problem = arm_reach_problem(world.start_pose, point)
        if problem:
            raise fail("targets.object", name,
                       f"{what} box {label} at {_xy(point)} is out of the arm's reach "
                       f"from robot.start_pose (mission {scenario.name} moves the arm "  # type: ignore[attr-defined]
                       f"only): {problem}")
