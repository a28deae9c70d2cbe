"""Named subtrees that the missions' trees are built from, one concern per module.

* :mod:`.motion`: one cup motion (SetGoal + GoToLocation) and goal makers;
* :mod:`.pick`: pick from above (offset, down, suction, lift), optionally in the
  obstacle-avoidance scope and lifting with solution weighting;
* :mod:`.place`: place on the floor inside the obstacle-avoidance scope;
* :mod:`.platform`: put the held object on the robot's platform and take it back;
* :mod:`.drive`: go to a target's vicinity with the base among known objects, and back;
* :mod:`.detect`: locate the object by its ArUco marker;
* :mod:`.transport`: carry the picked object on the platform to its place and put it down;
* :mod:`.explore`: explore while watching for markers, fetch when an object is waiting.

The scoped switches they use are in :mod:`~taskprio.missions.switches`.
"""

from .detect import find_marker, locate_object
from .drive import drive_home, drive_to_approach, go_to_vicinity, return_to_start
from .explore import explore_and_detect, explore_then_fetch, fetch_if_waiting
from .motion import approach_point, facing_goal, goal_at, move, move_to_goal
from .pick import pick
from .place import floor_heights, place_on_floor
from .platform import (
    PlatformHeights,
    platform_heights,
    platform_q1,
    put_on_platform,
    take_from_platform,
)
from .transport import carry_and_place

__all__ = [
    "PlatformHeights",
    "approach_point",
    "carry_and_place",
    "drive_home",
    "drive_to_approach",
    "explore_and_detect",
    "explore_then_fetch",
    "facing_goal",
    "fetch_if_waiting",
    "find_marker",
    "floor_heights",
    "go_to_vicinity",
    "goal_at",
    "locate_object",
    "move",
    "move_to_goal",
    "pick",
    "place_on_floor",
    "platform_heights",
    "platform_q1",
    "put_on_platform",
    "return_to_start",
    "take_from_platform",
]
