"""taskprio: task-priority kinematic control of a Turtlebot 2 + uArm Swift Pro.

Quick tour::

    import numpy as np
    from taskprio import TaskPriority
    from taskprio.robots import turtlebot_swiftpro
    from taskprio.tasks import JointLimitTask, PositionTask

    robot = turtlebot_swiftpro()
    tasks = [JointLimitTask(j) for j in ("q1", "q2", "q3", "q4")]
    tasks.append(PositionTask([2.05, 0.15, -0.18]))
    controller = TaskPriority(robot, tasks)
    q = np.array([0, 0, 0, 0.5, -0.5, -0.5, 0])
    for _ in range(2000):
        q = robot.integrate(q, controller.step(q), 0.01)
"""

from __future__ import annotations

from typing import TYPE_CHECKING

__version__ = "0.1.0"

__all__ = ["Configuration", "StepRecord", "TaskPriority", "__version__"]

if TYPE_CHECKING:
    from taskprio.configuration import Configuration
    from taskprio.priority import StepRecord, TaskPriority


def __getattr__(name: str) -> object:
    # Lazy exports: ``import taskprio.cli`` (the console script) stays light, so the command
    # line installs its signal handling before numpy is imported and a Ctrl-C during
    # start-up gives one line, not a traceback from inside an import.
    if name == "Configuration":
        from taskprio.configuration import Configuration

        return Configuration
    if name in ("StepRecord", "TaskPriority"):
        from taskprio import priority

        return getattr(priority, name)
    raise AttributeError(f"module 'taskprio' has no attribute {name!r}")
