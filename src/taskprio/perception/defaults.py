"""Box and marker dimensions the missions use, chosen for detection accuracy.

The arm cannot reach lower than about 0.075 m above the floor, so the boxes are 0.12 m
tall; their 0.10 m square footprint carries a 0.075 m marker (black square) centred on
each side face, with a 12.5 mm white margin (one marker cell of DICT_4X4_50) all round.
On the MuJoCo camera (``tests/perception/test_aruco_mujoco.py``: 0.5-1.5 m, +-20 deg off
axis, box yaw up to 40 deg) this gives marker positions within about 2 mm (mean about
0.5 mm or less); a 0.07 m marker on a 0.08-0.09 m box (narrower margin, smaller cells) was
several times worse at 1.25-1.5 m, and the worlds' old 0.05 m marker on a 0.06 m cube
exceeded 1 cm there.
"""

from __future__ import annotations

__all__ = ["DEFAULT_BOX_SIZE", "DEFAULT_MARKER_SIZE", "DEFAULT_QUIET_ZONE"]

#: Full edge lengths (x, y, z) of a mission box, m (z: height).
DEFAULT_BOX_SIZE: tuple[float, float, float] = (0.10, 0.10, 0.12)
#: Side of the black marker square on a mission box, m.
DEFAULT_MARKER_SIZE: float = 0.075
#: White margin beside the marker (the narrower one: the face is less wide than tall), as a
#: fraction of the marker side: the ``quiet_zone`` argument of
#: :class:`~taskprio.perception.MarkerDetector` (1/6: one cell of the 6-cell square).
DEFAULT_QUIET_ZONE: float = (
    (min(DEFAULT_BOX_SIZE[:2]) - DEFAULT_MARKER_SIZE) / 2 / DEFAULT_MARKER_SIZE
)
