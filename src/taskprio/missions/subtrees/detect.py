"""Subtree: locate the target object by its ArUco marker (task H, report 4.9).

Arm out of the camera's view, then look (turning to search while the marker is not in
view) and turn the marker pose into the object's top centre (blackboard ``object_top``).
"""

from __future__ import annotations

import py_trees

from ..behaviours import AdjustEE
from ..context import MissionContext
from ..perception import ArUcoOffset, DetectArUco, SearchTurn

__all__ = ["find_marker", "locate_object"]


def find_marker(ctx: MissionContext, label: str) -> py_trees.composites.Selector:
    """Detect_ArUco, else SearchTurn (which fails after ``targets.search_timeout_s``)."""
    t = ctx.scenario.targets
    ids = list(t["marker_ids"])
    return py_trees.composites.Selector(f"Find marker: {label}", memory=False, children=[
        DetectArUco(f"Detect_ArUco: {label}", ctx, ids, t["marker_size"],
                    max_range=t["detection_range"]),
        SearchTurn(f"Search: {label}", ctx, t["search_turn_rate"], t["search_timeout_s"], ids),
    ])


def locate_object(ctx: MissionContext, label: str, arm_name: str, offset_name: str
                  ) -> list[py_trees.behaviour.Behaviour]:
    """AdjustEE ``arm_name`` (out of the camera's view), :func:`find_marker`, ArUco_Offset
    ``offset_name`` (writes ``object_top`` for ``targets.object``)."""
    t = ctx.scenario.targets
    box = ctx.scenario.world.box(t["object"])
    return [AdjustEE(arm_name, ctx), find_marker(ctx, label),
            ArUcoOffset(offset_name, ctx, box.size, t["clearance"])]
