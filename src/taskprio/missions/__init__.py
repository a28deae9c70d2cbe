"""Missions as py_trees behaviour trees: the report's tasks D*, D, E, F, G, H and I.

Every mission is one :class:`Mission` record in :mod:`~taskprio.missions.registry`; a user
adds their own with :func:`register_mission`.

>>> from taskprio.missions import load_scenario, run_mission
>>> result = run_mission(load_scenario(mission="D*"), sim="kinematic", quiet=True)  # doctest: +SKIP
>>> result.summary["success"]  # doctest: +SKIP
True
"""

from .context import Goal, MissionContext, SubtaskRecord
from .registry import (
    Mission,
    UnknownMissionError,
    get_mission,
    mission_names,
    missions,
    register_mission,
    unregister_mission,
)
from .runner import MissionResult, default_run_dir, run_mission
from .scenario import (
    ControllerSettings,
    Scenario,
    ScenarioError,
    default_scenario_path,
    load_scenario,
)
from .trees import build_tree

__all__ = [
    "ControllerSettings",
    "Goal",
    "Mission",
    "MissionContext",
    "MissionResult",
    "Scenario",
    "ScenarioError",
    "SubtaskRecord",
    "UnknownMissionError",
    "build_tree",
    "default_run_dir",
    "default_scenario_path",
    "get_mission",
    "load_scenario",
    "mission_names",
    "missions",
    "register_mission",
    "run_mission",
    "unregister_mission",
]
