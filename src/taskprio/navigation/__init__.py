"""Navigation: dead reckoning, scan matching, pose-graph SLAM, occupancy grids, cost maps,
frontier exploration, camera coverage and viewpoints, OMPL global planning and the DWA
local controller.

Pure maths on numpy/scipy, gtsam, OMPL and small-gicp: nothing here knows a simulator,
ROS or a mission. Each module is usable on its own.
"""

from __future__ import annotations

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
from taskprio.navigation.scan_matching import ScanMatch, ScanMatchError, match_scans, scan_points
from taskprio.navigation.slam import Keyframe, PoseGraphSlam, SlamConfig
from taskprio.navigation.viewpoints import CoverageSearch, Viewpoint, floor_targets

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
    "path_blocked",
    "scan_points",
    "visible_cells",
]
