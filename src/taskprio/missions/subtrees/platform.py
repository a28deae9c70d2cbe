"""Subtrees: put the held object on the robot's platform, and take it back (fig. 7).

Heights are world z (NED, negative above the floor); the platform's place is in the base
frame (``platform_x``, ``platform_y`` of the robot's parameters), so the motions follow the
base wherever it is.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np
import py_trees

from ..behaviours import PickObject, PlaceObject, TurnArm
from ..context import MissionContext
from .motion import move

__all__ = ["PlatformHeights", "platform_heights", "platform_q1", "put_on_platform",
           "take_from_platform"]


def platform_q1(ctx: MissionContext) -> float:
    """q1 that points the arm at the platform (q1 = -pi/2 is straight back)."""
    p = ctx.robot.params
    dx, dy = p.platform_x - p.arm_mount_x, p.platform_y
    # The arm frame is the base frame yawed by arm_mount_yaw.
    return math.atan2(dy, dx) - p.arm_mount_yaw


class PlatformHeights:
    """Cup heights (world z, m) for an object of height ``object_height`` on the platform.

    Attributes:
        top: the object's top resting on the platform.
        down: where the cup releases it (``place_clearance`` above resting).
        up: ``clearance`` above ``down``.
        transfer: high enough to carry it over the base and the platform.
    """

    def __init__(self, ctx: MissionContext, object_height: float, clearance: float,
                 place_clearance: float) -> None:
        p = ctx.robot.params
        self.top = -p.platform_height - object_height
        self.down = self.top - place_clearance
        self.up = self.down - clearance
        self.transfer = -p.platform_height - object_height - 0.07


def platform_heights(ctx: MissionContext, object_height: float | None = None
                     ) -> PlatformHeights:
    """:class:`PlatformHeights` of ``object_height`` (default the height of
    ``targets.object``) with the targets' ``clearance`` and ``place_clearance``."""
    t = ctx.scenario.targets
    if object_height is None:
        object_height = ctx.scenario.world.box(t["object"]).size[2]
    return PlatformHeights(ctx, float(object_height), float(t["clearance"]),
                           float(t["place_clearance"]))


def _on_platform(ctx: MissionContext, z: float) -> Callable[[], np.ndarray]:
    p = ctx.robot.params
    return lambda: ctx.base_to_world([p.platform_x, p.platform_y, z])


def put_on_platform(ctx: MissionContext, heights: PlatformHeights
                    ) -> list[py_trees.behaviour.Behaviour]:
    """Lift for transfer, turn to the platform, lower the object on it, release, move up."""
    return [
        *move(ctx, "Lift for transfer",
              lambda: np.array([*ctx.ee_position()[:2], heights.transfer]), "arm"),
        TurnArm("Turn to platform", ctx, platform_q1(ctx)),
        *move(ctx, "Above platform", _on_platform(ctx, heights.up), "arm"),
        *move(ctx, "Move down to platform", _on_platform(ctx, heights.down), "arm"),
        PlaceObject("Place_Object on platform", ctx),
        *move(ctx, "Move up from platform", _on_platform(ctx, heights.up), "arm"),
    ]


def take_from_platform(ctx: MissionContext, heights: PlatformHeights
                       ) -> list[py_trees.behaviour.Behaviour]:
    """Turn to the platform, pick the object there, lift it, turn the arm to the front."""
    return [
        TurnArm("Turn to platform (retrieve)", ctx, platform_q1(ctx)),
        *move(ctx, "Above object on platform", _on_platform(ctx, heights.up), "arm"),
        *move(ctx, "Down to object on platform", _on_platform(ctx, heights.top), "arm"),
        PickObject("Pick_Object from platform", ctx),
        *move(ctx, "Lift from platform", _on_platform(ctx, heights.transfer), "arm"),
        TurnArm("Turn to front", ctx, float(ctx.scenario.home_arm[0])),
    ]
