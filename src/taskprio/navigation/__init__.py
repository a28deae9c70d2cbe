"""Navigation: dead reckoning, scan matching, pose-graph SLAM, occupancy grids, cost maps,
frontier exploration, camera coverage and viewpoints, OMPL global planning and the DWA
local controller.

Pure maths on numpy/scipy, gtsam, OMPL and small-gicp: nothing here knows a simulator,
ROS or a mission. Each module is usable on its own.
"""

from __future__ import annotations

import importlib
import importlib.util
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from taskprio.navigation.camera_coverage import CameraCoverage, CameraView, visible_cells
    from taskprio.navigation.costmap import CostMap
    from taskprio.navigation.dead_reckoning import DeadReckoning
    from taskprio.navigation.dwa import DwaCommand, DwaConfig, DwaStatus, DynamicWindow
    from taskprio.navigation.estimator import StateEstimator
    from taskprio.navigation.frontiers import (
        Frontier,
        FrontierExplorer,
        explored_fraction,
        find_frontiers,
    )
    from taskprio.navigation.occupancy_grid import OccupancyGrid
    from taskprio.navigation.planner import PathPlanner, Plan, PlanStatus, path_blocked
    from taskprio.navigation.pose_graph import PoseGraph, PoseGraphError
    from taskprio.navigation.scan_matching import (
        ScanMatch,
        ScanMatchError,
        match_scans,
        scan_points,
    )
    from taskprio.navigation.slam import Keyframe, PoseGraphSlam, SlamConfig
    from taskprio.navigation.viewpoints import (
        CoverageSearch,
        Viewpoint,
        floor_targets,
        object_cells,
    )

#: Where each exported name lives. The modules are imported on first use (PEP 562): a
#: mission that never plans or maps (G) does not load gtsam, OMPL, small-gicp or
#: scipy.ndimage.
_MODULE_OF = {
    "CameraCoverage": "camera_coverage",
    "CameraView": "camera_coverage",
    "CostMap": "costmap",
    "CoverageSearch": "viewpoints",
    "DeadReckoning": "dead_reckoning",
    "DwaCommand": "dwa",
    "DwaConfig": "dwa",
    "DwaStatus": "dwa",
    "DynamicWindow": "dwa",
    "Frontier": "frontiers",
    "FrontierExplorer": "frontiers",
    "Keyframe": "slam",
    "OccupancyGrid": "occupancy_grid",
    "PathPlanner": "planner",
    "Plan": "planner",
    "PlanStatus": "planner",
    "PoseGraph": "pose_graph",
    "PoseGraphError": "pose_graph",
    "PoseGraphSlam": "slam",
    "ScanMatch": "scan_matching",
    "ScanMatchError": "scan_matching",
    "SlamConfig": "slam",
    "StateEstimator": "estimator",
    "Viewpoint": "viewpoints",
    "explored_fraction": "frontiers",
    "find_frontiers": "frontiers",
    "floor_targets": "viewpoints",
    "object_cells": "viewpoints",
    "match_scans": "scan_matching",
    "path_blocked": "planner",
    "scan_points": "scan_matching",
    "visible_cells": "camera_coverage",
}


def __getattr__(name: str) -> Any:
    """``taskprio.navigation.X``: import ``X``'s module on first use (a submodule's name
    gives the submodule, as when this package imported them all)."""
    module = _MODULE_OF.get(name)
    if module is None:
        if not name.startswith("_") and importlib.util.find_spec(f"{__name__}.{name}"):
            return importlib.import_module(f"{__name__}.{name}")
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    value = getattr(importlib.import_module(f"{__name__}.{module}"), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(__all__))


__all__ = [
    "CameraCoverage",
    "CameraView",
    "CostMap",
    "CoverageSearch",
    "DeadReckoning",
    "DwaCommand",
    "DwaConfig",
    "DwaStatus",
    "DynamicWindow",
    "Frontier",
    "FrontierExplorer",
    "Keyframe",
    "OccupancyGrid",
    "PathPlanner",
    "Plan",
    "PlanStatus",
    "PoseGraph",
    "PoseGraphError",
    "PoseGraphSlam",
    "ScanMatch",
    "ScanMatchError",
    "SlamConfig",
    "StateEstimator",
    "Viewpoint",
    "explored_fraction",
    "find_frontiers",
    "floor_targets",
    "match_scans",
    "object_cells",
    "path_blocked",
    "scan_points",
    "visible_cells",
]
