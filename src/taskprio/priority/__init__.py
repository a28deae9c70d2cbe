"""The recursive task-priority solver (Algorithm 2) and its textbook reference."""

from taskprio.priority.reference import textbook_step
from taskprio.priority.solver import StepRecord, TaskPriority, scale_velocity

__all__ = ["StepRecord", "TaskPriority", "scale_velocity", "textbook_step"]
