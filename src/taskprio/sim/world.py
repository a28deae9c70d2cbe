"""Description of a simulated world: objects, walls, obstacles and the robot's start.

Everything is given in the world frame, NED (x north, y east, z down, metres). A box on
the floor therefore has a *negative* centre z equal to minus half its height. Simulators
(kinematic or MuJoCo) build their scene from a :class:`World`; scenarios (TOML files)
are parsed into one.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from taskprio.validation import check_vector, short_repr

__all__ = ["Box", "CylinderObstacle", "Wall", "World"]


def _finite_vector(name: str, value: object, size: int) -> tuple[float, ...]:
    """``value`` as a tuple of ``size`` finite floats (:func:`check_vector`), or ValueError."""
    return tuple(check_vector(name, value, size).tolist())


@dataclass(frozen=True)
class Box:
    """A rigid box that the suction cup can pick.

    Attributes:
        name: unique name, also the MuJoCo body name.
        size: full edge lengths (x, y, z) in m.
        position: centre of the box in the world frame (NED, m). ``None`` for a box on the
            floor at ``xy``: use :meth:`on_floor`.
        yaw: rotation about the world z axis (down), rad.
        marker_id: ArUco id printed on the faces (``None``: no marker).
        marker_size: side of the black marker square, m.
        marker_faces: which faces carry the marker: any of "+x", "-x", "+y", "-y", "top".
        mass: kg.
        rgba: colour of the box.
    """

    name: str
    size: tuple[float, float, float] = (0.06, 0.06, 0.06)
    position: tuple[float, float, float] = (1.0, 0.0, -0.03)
    yaw: float = 0.0
    marker_id: int | None = None
    marker_size: float = 0.05
    marker_faces: tuple[str, ...] = ("+x", "-x", "+y", "-y")
    mass: float = 0.05
    rgba: tuple[float, float, float, float] = (0.85, 0.85, 0.85, 1.0)

    def __post_init__(self) -> None:
        box = f"box {short_repr(self.name)}"
        object.__setattr__(self, "size", _finite_vector(f"{box} size", self.size, 3))
        object.__setattr__(
            self, "position", _finite_vector(f"{box} position", self.position, 3)
        )
        if min(self.size) <= 0:
            raise ValueError(f"{box} size must be positive, got {self.size}")
        if not math.isfinite(self.yaw):
            raise ValueError(f"{box} yaw must be finite, got {self.yaw}")
        if self.mass <= 0 or not math.isfinite(self.mass):
            raise ValueError(f"{box} mass must be positive, got {self.mass}")
        if self.marker_id is not None and self.marker_size >= min(self.size[:2]) + 1e-9:
            raise ValueError(
                f"{box} marker_size {self.marker_size} does not fit on its faces "
                f"(size {self.size})"
            )

    @classmethod
    def on_floor(cls, name: str, x: float, y: float, **kwargs: object) -> Box:
        """A box resting on the floor with its centre above ``(x, y)``."""
        size = kwargs.pop("size", (0.06, 0.06, 0.06))
        return cls(name=name, size=size, position=(x, y, -size[2] / 2), **kwargs)  # type: ignore[arg-type]

    @property
    def top_centre(self) -> np.ndarray:
        """World position of the centre of the top face (where the cup goes), NED m."""
        x, y, z = self.position
        return np.array([x, y, z - self.size[2] / 2])


@dataclass(frozen=True)
class Wall:
    """A vertical wall on the floor from ``start`` to ``end`` (x, y in NED, m)."""

    start: tuple[float, float]
    end: tuple[float, float]
    height: float = 0.5
    thickness: float = 0.05

    def __post_init__(self) -> None:
        object.__setattr__(self, "start", _finite_vector("wall start", self.start, 2))
        object.__setattr__(self, "end", _finite_vector("wall end", self.end, 2))
        if math.dist(self.start, self.end) <= 0:
            raise ValueError(f"wall from {self.start} to {self.end} has zero length")


@dataclass(frozen=True)
class CylinderObstacle:
    """A fixed vertical cylinder standing on the floor (a post, a table leg)."""

    centre: tuple[float, float]
    radius: float = 0.1
    height: float = 0.5

    def __post_init__(self) -> None:
        object.__setattr__(self, "centre", _finite_vector("obstacle centre", self.centre, 2))
        if self.radius <= 0:
            raise ValueError(f"obstacle radius must be positive, got {self.radius}")


@dataclass(frozen=True)
class World:
    """The robot's start state and the objects around it (world frame NED).

    Attributes:
        start_pose: base ``(x, y, theta)`` at t = 0 (m, m, rad).
        start_arm: arm joints ``q1..q4`` at t = 0 (rad).
        boxes, walls, obstacles: the scene.
        seed: seed of every random choice a simulator makes (sensor noise, ...).
        lidar_noise: standard deviation of the lidar range noise, m.
        wheel_slip: kinematic simulator only: relative standard deviation of the wheel
            speed actually achieved (0 = perfect odometry).
        wheel_radius_error: odometry error, both simulators: relative error ``(left,
            right)`` of the wheel radii that the reported encoder angles imply (see
            :mod:`taskprio.sim.odometry`; 0.01 = distances read 1 % long).
        wheel_track_error: relative error of the track the encoders imply (0.01 = turns
            read 1 % short).
        encoder_noise: random walk on each reported wheel angle, rad per sqrt(rad) turned.
        kinematic_camera: kinematic simulator only: give the robot the synthetic camera
            that draws the boxes' markers (:mod:`taskprio.sim.synthetic_camera`).
    """

    start_pose: tuple[float, float, float] = (0.0, 0.0, 0.0)
    start_arm: tuple[float, float, float, float] = (0.0, 0.0, 0.0, 0.0)
    boxes: tuple[Box, ...] = ()
    walls: tuple[Wall, ...] = ()
    obstacles: tuple[CylinderObstacle, ...] = ()
    seed: int = 0
    lidar_noise: float = 0.0
    wheel_slip: float = 0.0
    wheel_radius_error: tuple[float, float] = (0.0, 0.0)
    wheel_track_error: float = 0.0
    encoder_noise: float = 0.0
    kinematic_camera: bool = False
    extras: dict[str, object] = field(default_factory=dict)

    def __post_init__(self) -> None:
        object.__setattr__(self, "start_pose", _finite_vector("start_pose", self.start_pose, 3))
        object.__setattr__(self, "start_arm", _finite_vector("start_arm", self.start_arm, 4))
        object.__setattr__(self, "boxes", tuple(self.boxes))
        object.__setattr__(self, "walls", tuple(self.walls))
        object.__setattr__(self, "obstacles", tuple(self.obstacles))
        object.__setattr__(
            self, "wheel_radius_error",
            _finite_vector("wheel_radius_error", self.wheel_radius_error, 2),
        )
        if min(self.wheel_radius_error) <= -0.5:
            raise ValueError(f"wheel_radius_error must be > -0.5, got {self.wheel_radius_error}")
        if not (math.isfinite(self.wheel_track_error) and self.wheel_track_error > -0.5):
            raise ValueError(f"wheel_track_error must be > -0.5, got {self.wheel_track_error!r}")
        if not (math.isfinite(self.encoder_noise) and self.encoder_noise >= 0):
            raise ValueError(f"encoder_noise must be finite and >= 0, got {self.encoder_noise!r}")
        names = [b.name for b in self.boxes]
        if len(set(names)) != len(names):
            raise ValueError(f"box names must be unique, got {names}")

    def box(self, name: str) -> Box:
        """The box called ``name`` (KeyError naming the known boxes otherwise)."""
        for b in self.boxes:
            if b.name == name:
                return b
        names = [b.name for b in self.boxes]
        raise KeyError(f"no box {short_repr(name)} in the world; boxes: {short_repr(names)}")
