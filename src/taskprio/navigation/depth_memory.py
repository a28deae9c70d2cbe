"""A short memory of low obstacles seen in depth images (:mod:`.depth_obstacles`): the
cells of a small grid (map frame) where a depth image saw an obstacle, cleared when a later
image sees the floor there (and no obstacle) or when the obstacle is identified."""

from __future__ import annotations

import numpy as np

from .depth_obstacles import DepthPoints

__all__ = ["DepthMemory"]


def _code(keys: np.ndarray) -> np.ndarray:
    """One int64 per ``[i, j]`` cell key (rows of ``keys``), for set tests in numpy."""
    k = np.asarray(keys, dtype=np.int64).reshape(-1, 2)
    return (k[:, 0] << 32) + (k[:, 1] & 0xFFFFFFFF)


class DepthMemory:
    """Cells of ``resolution`` m (map frame) seen occupied by depth; one point per cell (the
    mean of the latest image's points in it). :attr:`version` grows on every change."""

    def __init__(self, resolution: float = 0.05) -> None:
        if not (np.isfinite(resolution) and resolution > 0):
            raise ValueError(f"resolution must be positive, got {resolution!r}")
        self.resolution = float(resolution)
        self.cells: dict[tuple[int, int], np.ndarray] = {}
        self.version = 0

    def _keys(self, points: np.ndarray) -> np.ndarray:
        return np.floor(np.asarray(points, dtype=float) / self.resolution).astype(np.int64)

    def update(self, seen: DepthPoints) -> None:
        """Add the cells of ``seen.obstacles``; forget the cells where ``seen.floor`` lies
        and no obstacle point of the same image does."""
        changed = False
        new: dict[tuple[int, int], list[np.ndarray]] = {}
        for key, xy in zip(map(tuple, self._keys(seen.obstacles)), seen.obstacles,
                           strict=True):
            new.setdefault(key, []).append(xy)
        if self.cells and len(seen.floor):
            # Vectorised: thousands of floor points an image, a few remembered cells.
            known = list(self.cells)
            floor = self._keys(seen.floor)
            on_floor = np.isin(_code(np.array(known, dtype=np.int64)), _code(floor))
            for key, hit in zip(known, on_floor, strict=True):
                if hit and key not in new:
                    del self.cells[key]
                    changed = True
        for key, pts in new.items():
            if key not in self.cells:
                changed = True
            self.cells[key] = np.mean(pts, axis=0)
        if changed:
            self.version += 1

    def forget(self, xy: np.ndarray, radius: float) -> None:
        """Forget the cells within ``radius`` (m) of ``xy`` (an object now known)."""
        xy = np.asarray(xy, dtype=float)[:2]
        gone = [k for k, p in self.cells.items() if np.hypot(*(p - xy)) <= radius]
        for k in gone:
            del self.cells[k]
        if gone:
            self.version += 1

    def points(self, near: np.ndarray | None = None, radius: float = np.inf) -> np.ndarray:
        """The remembered obstacle points (n x 2, map frame), those within ``radius`` of
        ``near`` only if given."""
        if not self.cells:
            return np.zeros((0, 2))
        pts = np.array(list(self.cells.values()))
        if near is not None and np.isfinite(radius):
            pts = pts[np.hypot(*(pts - np.asarray(near, float)[:2]).T) <= radius]
        return pts

    def __len__(self) -> int:
        return len(self.cells)
