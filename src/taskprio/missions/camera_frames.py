"""Stale camera frames: a driver that stops delivering often hands out its last image again.

:class:`~taskprio.interface.RobotInterface.camera_image` carries no time stamp, and a marker
seen in an old image but placed with the base pose of *now* lands wherever the robot has
driven since (mission I once drove its arm 1.5 m off to pick such a ghost). A real camera's
images always differ a little (sensor noise), and a simulated one's differ as soon as the
base moves; so an image identical, byte for byte, to the one before although the base moved
or turned in between is stale. :class:`StaleFrames` tells such images; its users drop what
they detect in them (and count them: a featureless image, e.g. the simulator's grey
background with nothing in view, may repeat legitimately, and nothing is detected in it
anyway).
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ["StaleFrames", "blind_image"]


def blind_image(image: np.ndarray) -> bool:
    """Whether ``image`` shows nothing at all: every pixel black (at most 20 of 255: a lens
    cap, a failed exposure, a driver sending empty frames) or every pixel saturated (at
    least 250). Such an image is no view of the floor: it must not count as coverage (the
    camera search would end having "seen" the floor where the object stands)."""
    image = np.asarray(image)
    return bool(image.size == 0 or image.max() <= 20 or image.min() >= 250)


class StaleFrames:
    """Tell stale camera images (see the module).

    Args:
        min_motion: the base moved at least this far (m) ...
        min_turn: ... or turned this much (rad) between two identical images: stale.
    """

    def __init__(self, min_motion: float = 0.02, min_turn: float = 0.03) -> None:
        self.min_motion, self.min_turn = float(min_motion), float(min_turn)
        self._last: np.ndarray | None = None
        self._pose: np.ndarray | None = None
        #: Stale images its user dropped detections of (the user counts them).
        self.count = 0

    def stale(self, image: np.ndarray, base_pose: np.ndarray) -> bool:
        """Whether ``image``, taken with the base at ``base_pose`` ``(x, y, theta)``, is the
        previous image again although the base moved in between."""
        image = np.asarray(image)
        pose = np.asarray(base_pose, dtype=float)[:3].copy()
        last, last_pose = self._last, self._pose
        same = (last is not None and last.shape == image.shape
                and np.array_equal(last, image))
        if not same:
            self._last, self._pose = image.copy(), pose
            return False
        assert last_pose is not None
        turn = abs(math.remainder(float(pose[2] - last_pose[2]), 2 * math.pi))
        moved = float(np.hypot(*(pose[:2] - last_pose[:2])))
        # Standing still, an identical image is what a still scene gives.
        return moved >= self.min_motion or turn >= self.min_turn
