"""Tasks of the task-priority controller, one class per file.

Equality tasks: :class:`PositionTask`, :class:`OrientationTask`, :class:`ConfigurationTask`,
:class:`JointPositionTask`, :class:`BaseOrientationTask`. Set-based tasks (keep their
activation between steps): :class:`JointLimitTask` (alias ``JointLimit``) and
:class:`ObstacleTask` (alias ``Obstacle``), :class:`BaseClearanceTask` (the base's footprint
kept off obstacle points such as a lidar scan).
"""

from taskprio.tasks.base_clearance import BaseClearanceTask
from taskprio.tasks.base_orientation import BaseOrientationTask
from taskprio.tasks.configuration_task import ConfigurationTask
from taskprio.tasks.joint_limit import JointLimitTask
from taskprio.tasks.joint_position import JointPositionTask
from taskprio.tasks.obstacle import ObstacleTask
from taskprio.tasks.orientation import OrientationTask
from taskprio.tasks.position import PositionTask
from taskprio.tasks.task import TargetTask, Task

JointLimit = JointLimitTask
Obstacle = ObstacleTask

__all__ = [
    "BaseClearanceTask",
    "BaseOrientationTask",
    "ConfigurationTask",
    "JointLimit",
    "JointLimitTask",
    "JointPositionTask",
    "Obstacle",
    "ObstacleTask",
    "OrientationTask",
    "PositionTask",
    "TargetTask",
    "Task",
]
