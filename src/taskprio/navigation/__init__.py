"""Navigation: dead reckoning of the base from its wheel encoders."""

from __future__ import annotations

from taskprio.navigation.dead_reckoning import DeadReckoning

__all__ = ["DeadReckoning"]
