"""What mission I knows about the objects, and the simulator's ground truth about them
(for the summary's error figures only)."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from .context import MissionContext

__all__ = ["IntegrationState", "true_box"]


@dataclass
class IntegrationState:
    """What mission I knows about the objects: where the wanted ones were seen (object top
    centre, world), which one is being fetched, which are placed."""

    wanted: list[int]
    places: dict[int, np.ndarray]
    found: dict[int, np.ndarray] = field(default_factory=dict)
    placed: dict[int, np.ndarray] = field(default_factory=dict)
    current: int | None = None
    explored: bool = False
    ignored: set[int] = field(default_factory=set)

    def waiting(self) -> list[int]:
        """Found, not yet placed ids."""
        return [i for i in self.wanted if i in self.found and i not in self.placed]

    def missing(self) -> list[int]:
        """Wanted ids never seen."""
        return [i for i in self.wanted if i not in self.found]


def true_box(ctx: MissionContext, marker_id: int) -> Any:
    """The scenario's box with ``marker_id`` (ground truth, for error figures), or None."""
    for b in ctx.scenario.world.boxes:
        if b.marker_id == marker_id:
            return b
    return None
