"""A target of the end effector (the blackboard's ``goal``)."""

from __future__ import annotations

import math
from dataclasses import dataclass

from taskprio.validation import short_repr

__all__ = ["YAW_BLEND", "Goal"]

#: ``ConfigurationTask.yaw_blend`` of whole-robot configuration goals: the yaw row gives
#: way beyond 0.25 m from the target and is the full yaw row within 0.03 m.
YAW_BLEND = (0.25, 0.03)


@dataclass(frozen=True)
class Goal:
    """A target of the end effector.

    Attributes:
        position: cup tip target in the world frame (NED, m).
        yaw: cup yaw target (rad, world) or ``None`` for a position-only goal.
        controller: ``"whole"`` (base + arm) or ``"arm"`` (arm alone, base still).
        label: short description for logs.
    """

    position: tuple[float, float, float]
    yaw: float | None = None
    controller: str = "whole"
    label: str = ""
    heading: float | None = None  #: optional base heading (rad), a lower-priority task
    tolerance: float | None = None  #: overrides the scenario's tolerance (e.g. a vicinity)

    def __post_init__(self) -> None:
        pos = tuple(float(v) for v in self.position)
        if len(pos) != 3 or not all(math.isfinite(v) for v in pos):
            raise ValueError("goal position must be 3 finite numbers, got "
                             f"{short_repr(self.position)}")
        object.__setattr__(self, "position", pos)
        if self.yaw is not None and not math.isfinite(self.yaw):
            raise ValueError(f"goal yaw must be finite, got {short_repr(self.yaw)}")
        if self.controller not in ("whole", "arm"):
            raise ValueError("goal controller must be 'whole' or 'arm', got "
                             f"{short_repr(self.controller)}")
