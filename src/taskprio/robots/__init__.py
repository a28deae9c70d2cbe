"""Robot models with the report's parameters.

>>> from taskprio.robots import turtlebot_swiftpro
>>> robot = turtlebot_swiftpro()
>>> robot.ee_position([0, 0, 0, 0, 0, 0, 0]).round(4).tolist()
[0.0507, -0.2285, -0.3758]
"""

from taskprio.robots.model import JointLimits, RobotModel
from taskprio.robots.params import SWIFTPRO, TURTLEBOT, SwiftProParams, TurtlebotParams
from taskprio.robots.swiftpro import SwiftPro
from taskprio.robots.turtlebot_swiftpro import TurtlebotSwiftPro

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
    return TurtlebotSwiftPro(params)


def swiftpro(params: SwiftProParams = SWIFTPRO) -> SwiftPro:
    """The Swift Pro alone, in its base frame, with the report's parameters."""
    return SwiftPro(params)
