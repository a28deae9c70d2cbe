"""Robot models with the report's parameters.

>>> from taskprio.robots import turtlebot_swiftpro
>>> robot = turtlebot_swiftpro()
>>> robot.ee_position([0, 0, 0, 0, 0, 0, 0]).round(4).tolist()
[0.0507, -0.2285, -0.3758]
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING

from taskprio.robots.params import SWIFTPRO, TURTLEBOT, SwiftProParams, TurtlebotParams

if TYPE_CHECKING:
    from taskprio.robots.model import JointLimits, RobotModel
    from taskprio.robots.swiftpro import SwiftPro
    from taskprio.robots.turtlebot_swiftpro import TurtlebotSwiftPro

# The models are loaded on first use: the kinematics layer imports ``robots.params`` (the
# one place of the robot's numbers), and the models import the kinematics, so importing
# them here eagerly would make a cycle.
_LAZY = {
    "JointLimits": "taskprio.robots.model",
    "RobotModel": "taskprio.robots.model",
    "SwiftPro": "taskprio.robots.swiftpro",
    "TurtlebotSwiftPro": "taskprio.robots.turtlebot_swiftpro",
}


def __getattr__(name: str) -> object:
    if name in _LAZY:
        return getattr(importlib.import_module(_LAZY[name]), name)
    raise AttributeError(f"module 'taskprio.robots' has no attribute {name!r}")


__all__ = [
    "SWIFTPRO",
    "TURTLEBOT",
    "JointLimits",
    "RobotModel",
    "SwiftPro",
    "SwiftProParams",
    "TurtlebotParams",
    "TurtlebotSwiftPro",
    "swiftpro",
    "turtlebot_swiftpro",
]


def turtlebot_swiftpro(params: TurtlebotParams = TURTLEBOT) -> TurtlebotSwiftPro:
    """The whole robot (Kobuki + Swift Pro) with the report's parameters, world frame NED."""
    from taskprio.robots.turtlebot_swiftpro import TurtlebotSwiftPro

    return TurtlebotSwiftPro(params)


def swiftpro(params: SwiftProParams = SWIFTPRO) -> SwiftPro:
    """The Swift Pro alone, in its base frame, with the report's parameters."""
    from taskprio.robots.swiftpro import SwiftPro

    return SwiftPro(params)
