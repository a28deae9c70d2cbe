"""Subtree: carry the picked object on the robot's platform to its place and put it down.

Shared by the missions that fetch objects with the whole robot (H, I): the object goes onto
the platform, the arm goes home, the robot goes to the place vicinity (each mission brings
its own go-to: turn-drive-turn among known objects, or OMPL + DWA over the SLAM map), takes
the object back from the platform and places it on the floor inside the obstacle-avoidance
scope around the place.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

import numpy as np
import py_trees

from ..behaviours import AdjustEE
from ..context import MissionContext
from .place import place_on_floor
from .platform import PlatformHeights, put_on_platform, take_from_platform

__all__ = ["carry_and_place"]


def carry_and_place(ctx: MissionContext, platform: PlatformHeights,
                    place: Callable[[], np.ndarray], floor: tuple[float, float],
                    go_to_place: Sequence[py_trees.behaviour.Behaviour],
                    after_placing: Sequence[py_trees.behaviour.Behaviour] = (),
                    before_down: Sequence[py_trees.behaviour.Behaviour] = ()
                    ) -> list[py_trees.behaviour.Behaviour]:
    """Onto the platform, arm home, ``go_to_place``, from the platform, place on the floor
    at ``place()`` (x-y, m) with the cup heights ``floor`` (``(down, up)``); the
    ``after_placing`` behaviours run inside the place's obstacle scope, after the move up;
    ``before_down`` ones with the cup above the place, before it moves down (see
    :func:`~taskprio.missions.subtrees.place.place_on_floor`)."""
    return [
        *put_on_platform(ctx, platform),
        AdjustEE("Arm home for driving", ctx),
        *go_to_place,
        *take_from_platform(ctx, platform),
        *place_on_floor(ctx, place, floor, then=after_placing, before_down=before_down),
    ]
