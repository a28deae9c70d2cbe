"""Subtree: place the held object on the floor at a place location.

The whole robot moves the cup above the place, lowers it, releases the object and moves up,
all inside the obstacle-avoidance scope around the place (the base keeps clear of it; the
scope restores on any outcome, see :mod:`~taskprio.missions.switches`).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

import numpy as np
import py_trees

from ..behaviours import PlaceObject
from ..context import MissionContext
from ..switches import obstacle_avoidance
from .motion import move

__all__ = ["floor_heights", "place_on_floor"]


def floor_heights(object_height: float, clearance: float, place_clearance: float,
                  surface_z: float = 0.0) -> tuple[float, float]:
    """Cup heights (world z, m) that hold an object ``object_height`` tall
    ``place_clearance`` above a surface at ``surface_z`` (release), and ``clearance``
    higher (approach)."""
    down = surface_z - object_height - place_clearance
    return down, down - clearance


def place_on_floor(ctx: MissionContext, place: Callable[[], np.ndarray],
                   heights: tuple[float, float], then: Sequence[py_trees.behaviour.Behaviour]
                   = (), before_down: Sequence[py_trees.behaviour.Behaviour] = ()
                   ) -> list[py_trees.behaviour.Behaviour]:
    """Move to place offset, ``before_down``, move down, Place_Object, move up: inside the
    scope ``"Obstacle avoidance (place)"`` around ``place()`` (x-y, m); ``then`` runs
    inside the scope too, after the move up. ``before_down`` runs with the cup above the
    place and the base where it places from (e.g. a last re-localisation: the move down
    then aims from the corrected pose).

    Args:
        heights: ``(down, up)`` from :func:`floor_heights`.
    """
    down, up = heights
    work = [
        *move(ctx, "Move to place offset", lambda: np.array([*place(), up]), "whole"),
        *before_down,
        *move(ctx, "Move down to place", lambda: np.array([*place(), down]), "whole"),
        PlaceObject("Place_Object", ctx),
        *move(ctx, "Move up from place", lambda: np.array([*place(), up]), "whole"),
        *then,
    ]
    return [obstacle_avoidance(ctx, "place", place, work)]
