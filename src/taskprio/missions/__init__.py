"""Missions as py_trees behaviour trees: the report's tasks D*, D, E, F, G and H.

>>> from taskprio.missions import load_scenario, run_mission
>>> result = run_mission(load_scenario(mission="D*"), sim="kinematic", quiet=True)  # doctest: +SKIP
>>> result.summary["success"]  # doctest: +SKIP
True
"""

from .context import Goal, MissionContext, SubtaskRecord
from .runner import MissionResult, default_run_dir, run_mission
from .scenario import (
    MISSIONS,
    ControllerSettings,
    Scenario,
    ScenarioError,
    default_scenario_path,
    load_scenario,
)
from .trees import TREES, build_tree

__all__ = [
    "MISSIONS",
    "TREES",
    "ControllerSettings",
    "Goal",
    "MissionContext",
    "MissionResult",
    "Scenario",
    "ScenarioError",
    "SubtaskRecord",
    "build_tree",
    "default_run_dir",
    "default_scenario_path",
    "load_scenario",
    "run_mission",
]
