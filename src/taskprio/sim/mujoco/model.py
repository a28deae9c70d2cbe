"""MJCF of the Turtlebot 2 + uArm Swift Pro and of a :class:`~taskprio.sim.world.World`.

The scene is written z-up (see :mod:`taskprio.sim.mujoco.frames`); every number comes from
:class:`~taskprio.robots.params.TurtlebotParams` or the :class:`World`.

Robot structure (MuJoCo frames, x forward, y left, z up):

* ``base``: planar joints ``base_x``, ``base_y``, ``base_yaw``. The base stays level, so
  its weight is carried by the planar joints as the casters and wheels would carry it; the
  casters are drawn but do not touch the floor.
* ``wheel_left`` / ``wheel_right``: suspension slide (a preloaded spring presses the wheel
  on the floor, like the Kobuki's wheel drops) and a hinge about +y (positive rolls
  forward) driven by a velocity actuator. The base moves only through wheel friction, so
  wheel slip and odometry drift are real. Each wheel touches the floor at one point, a
  sphere's, exactly ``wheel_separation / 2`` left or right of the base centre; the sphere
  is larger than ``wheel_radius`` by half its (micrometre) penetration, so the rolling
  radius is ``wheel_radius`` (:func:`wheel_penetration`). The wheel-floor contacts are
  explicit ``<pair>``s (elliptic friction cone, MuJoCo's no-slip solver), so their
  stiffness is not averaged with the floor's soft default.
* Swift Pro: turntable ``q1`` (about z down), lower arm ``q2`` and upper arm ``j3``
  (about -y), wrist ``jw`` and cup ``q4`` (about z down). The fixed tendon
  ``swiftpro_q3 = q2 + j3`` is the report's *absolute* upper-arm angle q3; an equality on
  the tendon ``q2 + j3 + jw = 0`` plays the parallel linkage that keeps the cup vertical.
  The site ``ee`` is the tip of the suction cup.

Contact filtering (``contype`` / ``conaffinity`` bits): floor 1, robot body 4, boxes 8,
walls and posts 16. Wheels touch only the floor, through the explicit pairs; the body
never touches the floor and the arm does not collide.
Geom groups: world geoms are group 0, the robot base's group 3 and the arm's group 4
(the lidar ignores both; the robot's camera does not draw the base).
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass
from pathlib import Path

import cv2
import mujoco
import numpy as np

from taskprio.perception.markers import marker_image
from taskprio.robots.params import TurtlebotParams
from taskprio.sim.mujoco.frames import ned_to_mj, quat_yaw_mj, yaw_ned_to_mj
from taskprio.sim.world import Box, World

__all__ = [
    "SHIPPED_MODEL",
    "ModelSettings",
    "build_mjcf",
    "marker_face_image",
    "wheel_penetration",
    "write_mjcf",
]

_FLOOR, _BODY, _BOX, _STATIC = 1, 4, 8, 16
#: Mass of each wheel (with its share of the suspension), kg.
_WHEEL_MASS = 0.15
#: Geom groups of the robot's base and of its arm (both excluded from lidar rays; the base
#: is not drawn in the robot's own camera images).
ROBOT_GROUP = 3
ARM_GROUP = 4
#: MuJoCo cube-texture file attribute of each box face (+x right, -x left, +y up, ...),
#: in MuJoCo's z-up box frame. NED "+y" is MuJoCo -y, NED "top" is MuJoCo +z.
_CUBE_FACES = {
    "+x": "fileright",
    "-x": "fileleft",
    "-y": "fileup",
    "+y": "filedown",
    "top": "filefront",
    "bottom": "fileback",
}


@dataclass(frozen=True)
class ModelSettings:
    """Tuning of the MuJoCo model (not robot geometry; that lives in ``params``)."""

    #: Physics time step, s.
    timestep: float = 0.004
    #: Constraint solver iterations.
    iterations: int = 20
    #: Stiffness (N m/rad) and velocity gain (N m s/rad) of the arm's joint servos.
    arm_kp: float = 300.0
    arm_kv: float = 4.0
    #: Velocity gain (N m s/rad) and torque limit (N m) of the wheel motors. The torque
    #: limit is just below what the wheel friction can take (``mu * N * r``, about
    #: 0.75 N m), so the wheels slip only where the floor gives less grip. ``wheel_kv``
    #: times the time step must stay well below the wheel's inertia: MuJoCo's implicit
    #: integrator adds the actuator damping after the contact forces are solved, and a
    #: large ratio shows up as wheel slip (odometry drift) that no real wheel has.
    wheel_kv: float = 0.2
    wheel_torque: float = 0.7
    #: Rotor inertia of each wheel motor seen at the wheel (through the ~50:1 gearbox),
    #: kg m^2; the speed servo's time constant is about this over ``wheel_kv`` (15 ms).
    wheel_armature: float = 0.003
    #: Spring pressing each wheel on the floor: stiffness (N/m) and preload (N).
    suspension_k: float = 3000.0
    suspension_preload: float = 20.0
    #: Wheel-floor friction coefficient.
    wheel_friction: float = 1.0
    #: Time constant (s) and damping ratio of the wheel-floor contacts. MuJoCo raises the
    #: time constant to twice the time step where it is shorter.
    wheel_solref: tuple[float, float] = (0.008, 1.0)
    #: Impedance of the wheel-floor contacts ``(d0, dmax, width)`` (MuJoCo ``solimp``;
    #: midpoint 0.5, power 2): stiff, so the wheels sink only some micrometres.
    wheel_solimp: tuple[float, float, float] = (0.99, 0.999, 0.0005)
    #: Friction cone, ``"pyramidal"`` or ``"elliptic"``.
    cone: str = "elliptic"
    #: Iterations of MuJoCo's no-slip post-solver (0: off). It removes the creep of soft
    #: friction constraints, so a wheel slips only where friction saturates.
    noslip_iterations: int = 3
    #: Ratio of frictional to normal constraint impedance (MuJoCo ``impratio``).
    impratio: float = 1.0
    #: Whether the wheel spheres are made larger by half their static floor penetration:
    #: MuJoCo's contact point lies half-way into the penetration, so the rolling radius
    #: (wheel centre to contact point) is then exactly ``params.wheel_radius``.
    compensate_penetration: bool = True
    #: Pixels of one side of a box face texture (markers are area-sampled into it, see
    #: :func:`marker_face_image`).
    texture_pixels: int = 256


#: Supersampling factor of the marker drawn into a face texture.
_TEXTURE_SUPERSAMPLE = 8


def _f(*values: float) -> str:
    return " ".join(f"{v:.9g}" for v in values)


def marker_face_image(box: Box, face: str, pixels: int) -> np.ndarray:
    """RGB texture (``pixels`` square, uint8) of one box face in MuJoCo's cube layout.

    The face texture is stretched over the whole face, so a marker on a non-square face is
    drawn pre-squeezed to come out square. Faces without a marker are the box colour.

    The marker is drawn at ``_TEXTURE_SUPERSAMPLE`` times the resolution and averaged
    down (area sampling), so its edges fall where ``marker_size`` puts them to a small
    fraction of a texel: snapping them to whole texels made markers up to half a texel
    too large or small on each side, a scale error of about 0.2 % (3 mm in range at
    1.5 m) for sizes that do not divide the texture evenly.
    """
    colour = np.array([round(255 * c) for c in box.rgba[:3]], dtype=np.uint8)
    if box.marker_id is None or face not in box.marker_faces:
        img = np.empty((pixels, pixels, 3), dtype=np.uint8)
        img[:] = colour
        return img
    sx, sy, sz = box.size
    # (horizontal, vertical) extent of the face on the texture, m.
    extent = {
        "+x": (sy, sz),
        "-x": (sy, sz),
        "+y": (sx, sz),
        "-y": (sx, sz),
        "top": (sy, sx),
        "bottom": (sy, sx),
    }[face]
    ss = _TEXTURE_SUPERSAMPLE
    big = pixels * ss
    w = max(4 * ss, round(big * box.marker_size / extent[0]))
    h = max(4 * ss, round(big * box.marker_size / extent[1]))
    canvas = np.empty((big, big, 3), dtype=np.uint8)
    canvas[:] = colour
    marker = marker_image(box.marker_id, pixels=240)
    marker = cv2.resize(marker, (w, h), interpolation=cv2.INTER_NEAREST)
    r0, c0 = (big - h) // 2, (big - w) // 2
    canvas[r0 : r0 + h, c0 : c0 + w] = marker[:, :, None]
    return cv2.resize(canvas, (pixels, pixels), interpolation=cv2.INTER_AREA)


def _face_orientation(face: str, img: np.ndarray) -> np.ndarray:
    """Turn an upright face image into the orientation MuJoCo's cube map expects, so that
    side markers read upright from outside and the top marker's upper edge points to the
    box's +x (checked by rendering and decoding in the tests)."""
    ops = _FACE_OPS[face]
    for op in ops:
        if op == "flipud":
            img = img[::-1]
        elif op == "fliplr":
            img = img[:, ::-1]
        elif op == "rot90":
            img = np.rot90(img)
        elif op == "rot270":
            img = np.rot90(img, 3)
    return np.ascontiguousarray(img)


#: Per-face image operations (found by rendering each face and decoding its marker).
_FACE_OPS: dict[str, tuple[str, ...]] = {
    "+x": ("rot90",),
    "-x": ("rot270",),
    "+y": (),
    "-y": ("rot90", "rot90"),
    "top": ("rot270",),
    "bottom": (),
}


def _png(img: np.ndarray) -> bytes:
    ok, buf = cv2.imencode(".png", cv2.cvtColor(img, cv2.COLOR_RGB2BGR))
    if not ok:  # pragma: no cover - cv2 always encodes PNG
        raise RuntimeError("could not encode a texture as PNG")
    return buf.tobytes()


@functools.lru_cache(maxsize=256)
def _face_png(look: tuple, face: str, pixels: int) -> bytes:  # type: ignore[type-arg]
    """PNG of one face texture of a box that looks like ``look`` (size, colour, marker id,
    marker size, marker faces): drawing a marker face costs about 20 ms, and every
    simulator of the same boxes (tests, sweeps) uses the same textures."""
    size, rgba, marker_id, marker_size, faces = look
    box = Box("texture", size=size, rgba=rgba, marker_id=marker_id, marker_size=marker_size,
              marker_faces=faces)
    return _png(_face_orientation(face, marker_face_image(box, face, pixels)))


def _box_xml(box: Box, settings: ModelSettings, assets: dict[str, bytes]) -> tuple[str, str]:
    """(asset XML, body XML) of one box."""
    n = box.name
    files = []
    look = (box.size, box.rgba, box.marker_id, box.marker_size, tuple(box.marker_faces))
    for face, attr in _CUBE_FACES.items():
        fname = f"box_{n}_{face.replace('+', 'p').replace('-', 'n')}.png"
        assets[fname] = _face_png(look, face, settings.texture_pixels)
        files.append(f'{attr}="{fname}"')
    asset = (
        f'<texture name="tex_{n}" type="cube" {" ".join(files)}/>\n'
        f'<material name="mat_{n}" texture="tex_{n}" rgba="1 1 1 1" specular="0.1"/>'
    )
    pos = ned_to_mj(box.position)
    quat = quat_yaw_mj(yaw_ned_to_mj(box.yaw))
    half = [s / 2 for s in box.size]
    body = (
        f'<body name="{n}" pos="{_f(*pos)}" quat="{_f(*quat)}">\n'
        f'  <freejoint name="{n}_free"/>\n'
        f'  <geom name="{n}_geom" type="box" size="{_f(*half)}" mass="{box.mass:.9g}" '
        f'material="mat_{n}" contype="{_BOX}" conaffinity="{_FLOOR | _BODY | _BOX | _STATIC}" '
        f'friction="1 0.005 0.0001" condim="3" group="0"/>\n'
        f"</body>"
    )
    return asset, body


def _robot_xml(p: TurtlebotParams, s: ModelSettings, penetration: float) -> str:
    a = p.arm
    r, b = p.wheel_radius, p.wheel_separation
    g = ROBOT_GROUP
    body_col = f'contype="{_BODY}" conaffinity="{_BOX | _STATIC}" group="{g}"'
    vis = f'contype="0" conaffinity="0" group="{g}"'
    arm_vis = f'contype="0" conaffinity="0" group="{ARM_GROUP}"'
    lo, hi = a.lower_limits, a.upper_limits
    springref = -s.suspension_preload / s.suspension_k
    px, ph = p.platform_x, p.platform_height
    psx, psy = p.platform_size
    mx, mh = p.arm_mount_x, p.arm_mount_height
    arm_yaw_mj = yaw_ned_to_mj(p.arm_mount_yaw)
    cp = p.camera_pitch
    wheels = []
    # Sphere radius and centre height: at rest the sphere sinks ``penetration`` into the
    # floor with the suspension at 0, and the contact point (half-way into the
    # penetration) lies ``r`` below the wheel centre.
    sphere_r, centre_z = r + penetration / 2, r - penetration / 2
    for side, y in (("left", b / 2), ("right", -b / 2)):
        wheels.append(f"""
      <body name="wheel_{side}" pos="0 {y:.9g} {centre_z:.9g}">
        <joint name="suspension_{side}" type="slide" axis="0 0 1" stiffness="{s.suspension_k}"
               springref="{springref:.9g}" damping="40" range="-0.02 0.02" limited="true"/>
        <joint name="wheel_{side}_joint" type="hinge" axis="0 1 0" damping="0.0002"
               armature="{s.wheel_armature:.9g}"/>
        <geom name="wheel_{side}_geom" type="sphere" size="{sphere_r:.9g}" mass="{_WHEEL_MASS}"
              contype="0" conaffinity="0" group="{g}" rgba="0 0 0 0"/>
        <geom name="wheel_{side}_tyre" type="cylinder" size="{r:.9g} 0.011"
              euler="1.5707963 0 0" mass="0" {vis} rgba="0.1 0.1 0.1 1"/>
      </body>""")
    return f"""
    <body name="base" pos="0 0 0">
      <joint name="base_x" type="slide" axis="1 0 0"/>
      <joint name="base_y" type="slide" axis="0 1 0"/>
      <joint name="base_yaw" type="hinge" axis="0 0 1"/>
      <geom name="kobuki" type="cylinder" size="{p.body_radius:.9g} 0.035" pos="0 0 0.05"
            mass="2.4" rgba="0.15 0.15 0.17 1" {body_col}/>
      <geom name="caster_front" type="sphere" size="0.012" pos="0.13 0 0.012" mass="0.01" {vis}/>
      <geom name="caster_back" type="sphere" size="0.012" pos="-0.13 0 0.012" mass="0.01" {vis}/>
      <geom name="deck" type="cylinder" size="{p.body_radius - 0.01:.9g} 0.004"
            pos="0 0 {ph - 0.03:.9g}" mass="0.4" rgba="0.3 0.3 0.3 1" {body_col}/>
      <geom name="post_l" type="cylinder" size="0.006 {(ph - 0.085) / 2:.9g}"
            pos="-0.02 0.14 {(ph + 0.085) / 2 - 0.015:.9g}" mass="0.02" {vis}/>
      <geom name="post_r" type="cylinder" size="0.006 {(ph - 0.085) / 2:.9g}"
            pos="-0.02 -0.14 {(ph + 0.085) / 2 - 0.015:.9g}" mass="0.02" {vis}/>
      <geom name="platform" type="box" size="{psx / 2:.9g} {psy / 2:.9g} 0.01"
            pos="{px:.9g} {-p.platform_y:.9g} {ph - 0.01:.9g}" mass="0.2" rgba="0.55 0.45 0.3 1"
            {body_col}/>
      <geom name="arm_mount" type="box" size="0.05 0.05 {(mh - ph + 0.03) / 2:.9g}"
            pos="{mx:.9g} 0 {(mh + ph - 0.03) / 2:.9g}" mass="0.3" rgba="0.3 0.3 0.3 1" {vis}/>
      <geom name="realsense_body" type="box" size="0.013 0.045 0.0125"
            pos="{p.camera_x - 0.014:.9g} 0 {p.camera_height:.9g}" mass="0.07"
            rgba="0.2 0.2 0.2 1" {vis}/>
      <geom name="rplidar" type="cylinder" size="0.038 0.02"
            pos="{p.lidar_x:.9g} 0 {p.lidar_height - 0.02:.9g}" mass="0.19"
            rgba="0.1 0.1 0.1 1" {vis}/>
      <camera name="realsense" pos="{p.camera_x:.9g} 0 {p.camera_height:.9g}"
              xyaxes="0 -1 0 {math.sin(cp):.9g} 0 {math.cos(cp):.9g}"
              fovy="{p.camera_fovy_deg:.9g}"/>
      <site name="lidar" pos="{p.lidar_x:.9g} 0 {p.lidar_height:.9g}" size="0.005" group="5"/>
      {"".join(wheels)}
      <body name="swiftpro_base" pos="{mx:.9g} 0 {mh:.9g}"
            quat="{_f(*quat_yaw_mj(arm_yaw_mj))}" gravcomp="1">
        <geom name="swiftpro_foot" type="cylinder" size="0.055 0.01" pos="0 0 0.01"
              mass="0.5" rgba="0.9 0.9 0.9 1" {arm_vis}/>
        <body name="swiftpro_turntable" gravcomp="1">
          <joint name="swiftpro_q1" type="hinge" axis="0 0 -1" range="{lo[0]:.9g} {hi[0]:.9g}"
                 limited="true" armature="0.01" damping="0.05"/>
          <geom name="swiftpro_column" type="cylinder" size="0.035 {a.base_height / 2:.9g}"
                pos="0 0 {a.base_height / 2:.9g}" mass="0.4" rgba="0.85 0.85 0.85 1" {arm_vis}/>
          <body name="swiftpro_lower_arm" pos="{a.shoulder_offset:.9g} 0 {a.base_height:.9g}"
                gravcomp="1">
            <joint name="swiftpro_q2" type="hinge" axis="0 -1 0"
                   range="{lo[1]:.9g} {hi[1]:.9g}" limited="true" armature="0.01"
                   damping="0.05"/>
            <geom name="swiftpro_lower_link" type="capsule" size="0.012"
                  fromto="0 0 0 0 0 {a.lower_arm:.9g}" mass="0.1" rgba="0.95 0.95 0.95 1"
                  {arm_vis}/>
            <body name="swiftpro_upper_arm" pos="0 0 {a.lower_arm:.9g}" gravcomp="1">
              <joint name="swiftpro_j3" type="hinge" axis="0 -1 0" armature="0.01"
                     damping="0.05"/>
              <geom name="swiftpro_upper_link" type="capsule" size="0.01"
                    fromto="0 0 0 {a.upper_arm:.9g} 0 0" mass="0.1" rgba="0.95 0.95 0.95 1"
                    {arm_vis}/>
              <body name="swiftpro_wrist" pos="{a.upper_arm:.9g} 0 0" gravcomp="1">
                <joint name="swiftpro_jw" type="hinge" axis="0 -1 0" armature="0"
                       damping="0"/>
                <geom name="swiftpro_wrist_link" type="box"
                      size="{a.wrist_offset / 2:.9g} 0.012 0.01"
                      pos="{a.wrist_offset / 2:.9g} 0 0" mass="0.05" rgba="0.3 0.3 0.3 1"
                      {arm_vis}/>
                <body name="swiftpro_cup" pos="{a.wrist_offset:.9g} 0 0" gravcomp="1">
                  <joint name="swiftpro_q4" type="hinge" axis="0 0 -1"
                         range="{lo[3]:.9g} {hi[3]:.9g}" limited="true" armature="0.005"
                         damping="0"/>
                  <geom name="swiftpro_cup_geom" type="cylinder" size="0.009 {a.cup_drop / 2:.9g}"
                        pos="0 0 {-a.cup_drop / 2:.9g}" mass="0.03" rgba="0.2 0.5 0.9 1" {arm_vis}/>
                  <site name="ee" pos="0 0 {-a.cup_drop:.9g}" size="0.004" group="5"/>
                </body>
              </body>
            </body>
          </body>
        </body>
      </body>
    </body>"""


def _wheel_pairs(s: ModelSettings) -> str:
    """Explicit wheel-floor contacts: their parameters are exactly the settings' (geom
    contacts would mix them with the floor's)."""
    mu = s.wheel_friction
    return "\n    ".join(
        f'<pair name="wheel_{side}_floor" geom1="floor" geom2="wheel_{side}_geom" condim="3" '
        f'friction="{_f(mu, mu, 0.005, 0.0001, 0.0001)}" solref="{_f(*s.wheel_solref)}" '
        f'solimp="{_f(*s.wheel_solimp)}"/>'
        for side in ("left", "right")
    )


def _impedance(solimp: tuple[float, float, float], depth: float) -> float:
    """MuJoCo's constraint impedance ``d`` at penetration ``depth`` (midpoint 0.5, power 2)."""
    d0, dmax, width = solimp
    x = min(max(depth / width, 0.0), 1.0) if width > 0 else 1.0
    y = 2 * x * x if x <= 0.5 else 1 - 2 * (1 - x) ** 2
    return d0 + y * (dmax - d0)


@functools.lru_cache(maxsize=32)
def _wheel_invweight(params: TurtlebotParams, s: ModelSettings) -> float:
    """MuJoCo's translational inverse weight of the wheel bodies (``body_invweight0``, mean
    of both; they differ by a few parts in 10^4 as the arm is off-centre), from a
    model of the robot alone."""
    xml, assets = _build(World(), params, s, 0.0)
    model = mujoco.MjModel.from_xml_string(xml, assets)
    ids = [model.body(f"wheel_{side}").id for side in ("left", "right")]
    return float(np.mean(model.body_invweight0[ids, 0]))


def wheel_penetration(params: TurtlebotParams, settings: ModelSettings | None = None) -> float:
    """Depth (m) a wheel sinks into the floor at rest with the model's contact settings.

    The base hangs on its planar joints, so each wheel is pressed down by its suspension
    preload and its own weight, ``F``, whatever the base and the arm do. MuJoCo's soft
    contact balances ``F`` when ``F (1 - d) w = K d^2 depth``: ``d`` the impedance at that
    depth, ``w`` the wheel body's inverse weight, ``K = 1 / (dmax^2 tc^2 zeta^2)``.
    """
    s = settings or ModelSettings()
    tc, zeta = s.wheel_solref
    if not (tc > 0 and zeta > 0):
        raise ValueError(f"wheel_solref must be positive (timeconst, dampratio), got {tc, zeta}")
    tc = max(tc, 2 * s.timestep)  # as MuJoCo does (refsafe)
    dmax = s.wheel_solimp[1]
    stiffness = 1.0 / (dmax * dmax * tc * tc * zeta * zeta)
    force = s.suspension_preload + _WHEEL_MASS * 9.81
    w = _wheel_invweight(params, s)
    depth = 0.0
    for _ in range(100):  # fixed point: the impedance depends on the depth
        d = _impedance(s.wheel_solimp, depth)
        new = force * (1 - d) * w / (stiffness * d * d)
        if abs(new - depth) < 1e-12:
            break
        depth = new
    return new


def build_mjcf(
    world: World, params: TurtlebotParams, settings: ModelSettings | None = None
) -> tuple[str, dict[str, bytes]]:
    """MJCF text and its assets (texture PNGs by file name) for ``world`` and the robot.

    Pass both to ``mujoco.MjModel.from_xml_string(xml, assets)``.
    """
    s = settings or ModelSettings()
    if not (math.isfinite(s.timestep) and 0 < s.timestep <= 0.02):
        raise ValueError(f"timestep must be in (0, 0.02] s, got {s.timestep}")
    if s.cone not in ("pyramidal", "elliptic"):
        raise ValueError(f"cone must be 'pyramidal' or 'elliptic', got {s.cone!r}")
    penetration = wheel_penetration(params, s) if s.compensate_penetration else 0.0
    return _build(world, params, s, penetration)


def _build(
    world: World, params: TurtlebotParams, s: ModelSettings, penetration: float
) -> tuple[str, dict[str, bytes]]:
    a = params.arm
    assets: dict[str, bytes] = {}
    box_assets, box_bodies, welds = [], [], []
    for box in world.boxes:
        asset, body = _box_xml(box, s, assets)
        box_assets.append(asset)
        box_bodies.append(body)
        welds.append(
            f'<weld name="suction_{box.name}" body1="swiftpro_cup" body2="{box.name}" '
            f'active="false" solref="0.02 1" solimp="0.95 0.99 0.001"/>'
        )
    statics = []
    for i, w in enumerate(world.walls):
        start, end = ned_to_mj((*w.start, 0.0)), ned_to_mj((*w.end, 0.0))
        mid = (start + end) / 2
        d = end - start
        length = float(np.hypot(d[0], d[1]))
        quat = quat_yaw_mj(math.atan2(d[1], d[0]))
        statics.append(
            f'<geom name="wall_{i}" type="box" '
            f'size="{_f(length / 2, w.thickness / 2, w.height / 2)}" '
            f'pos="{_f(mid[0], mid[1], w.height / 2)}" quat="{_f(*quat)}" rgba="0.8 0.75 0.65 1" '
            f'contype="{_STATIC}" conaffinity="{_BODY | _BOX}" group="0"/>'
        )
    for i, o in enumerate(world.obstacles):
        c = ned_to_mj((*o.centre, 0.0))
        statics.append(
            f'<geom name="obstacle_{i}" type="cylinder" size="{_f(o.radius, o.height / 2)}" '
            f'pos="{_f(c[0], c[1], o.height / 2)}" rgba="0.7 0.3 0.25 1" '
            f'contype="{_STATIC}" conaffinity="{_BODY | _BOX}" group="0"/>'
        )
    q3_range = f"{a.lower_limits[2]:.9g} {a.upper_limits[2]:.9g}"
    lo, hi = a.lower_limits, a.upper_limits
    nl = "\n"
    xml = f"""<mujoco model="taskprio_turtlebot_swiftpro">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="{s.timestep:.9g}" integrator="implicitfast" solver="Newton"
          iterations="{s.iterations}" ls_iterations="8" cone="{s.cone}"
          noslip_iterations="{s.noslip_iterations}" impratio="{s.impratio:.9g}">
    <flag warmstart="enable"/>
  </option>
  <visual>
    <global offwidth="1280" offheight="960"/>
    <quality shadowsize="0" offsamples="0"/>
    <map znear="0.005" zfar="200"/>
    <headlight ambient="0.45 0.45 0.45" diffuse="0.5 0.5 0.5" specular="0.05 0.05 0.05"/>
  </visual>
  <statistic extent="4" center="0 0 0.3"/>
  <asset>
    <texture name="sky" type="skybox" builtin="gradient" rgb1="0.75 0.82 0.92"
             rgb2="0.95 0.95 0.97" width="64" height="64"/>
    <texture name="floor_tex" type="2d" builtin="checker" rgb1="0.62 0.62 0.6"
             rgb2="0.52 0.52 0.5" width="256" height="256"/>
    <material name="floor_mat" texture="floor_tex" texrepeat="8 8" texuniform="true"
              reflectance="0"/>
    {nl.join(box_assets)}
  </asset>
  <worldbody>
    <light name="sun" directional="true" pos="0 0 6" dir="0.2 0.1 -1" castshadow="false"
           diffuse="0.4 0.4 0.4"/>
    <geom name="floor" type="plane" size="0 0 0.05" material="floor_mat"
          contype="{_FLOOR}" conaffinity="{_BOX}" group="0" friction="1 0.005 0.0001"/>
    {nl.join(statics)}
    {_robot_xml(params, s, penetration)}
    {nl.join(box_bodies)}
  </worldbody>
  <contact>
    {_wheel_pairs(s)}
  </contact>
  <tendon>
    <fixed name="swiftpro_q3" range="{q3_range}">
      <joint joint="swiftpro_q2" coef="1"/>
      <joint joint="swiftpro_j3" coef="1"/>
    </fixed>
    <fixed name="swiftpro_level">
      <joint joint="swiftpro_q2" coef="1"/>
      <joint joint="swiftpro_j3" coef="1"/>
      <joint joint="swiftpro_jw" coef="1"/>
    </fixed>
  </tendon>
  <equality>
    <tendon name="parallel_linkage" tendon1="swiftpro_level" polycoef="0 0 0 0 0"
            solref="{max(0.01, 2.5 * s.timestep):.9g} 1" solimp="0.99 0.999 0.001"/>
    {nl.join(welds)}
  </equality>
  <actuator>
    <intvelocity name="q1_servo" joint="swiftpro_q1" kp="{s.arm_kp}"
                 actrange="{lo[0]:.9g} {hi[0]:.9g}"/>
    <intvelocity name="q2_servo" joint="swiftpro_q2" kp="{s.arm_kp}"
                 actrange="{lo[1]:.9g} {hi[1]:.9g}"/>
    <intvelocity name="q3_servo" tendon="swiftpro_q3" kp="{s.arm_kp}"
                 actrange="{q3_range}"/>
    <intvelocity name="q4_servo" joint="swiftpro_q4" kp="{s.arm_kp}"
                 actrange="{lo[3]:.9g} {hi[3]:.9g}"/>
    <velocity name="q1_damper" joint="swiftpro_q1" kv="{s.arm_kv}"/>
    <velocity name="q2_damper" joint="swiftpro_q2" kv="{s.arm_kv}"/>
    <velocity name="q3_damper" tendon="swiftpro_q3" kv="{s.arm_kv}"/>
    <velocity name="q4_damper" joint="swiftpro_q4" kv="{s.arm_kv}"/>
    <velocity name="wheel_left_motor" joint="wheel_left_joint" kv="{s.wheel_kv}"
              forcerange="{-s.wheel_torque} {s.wheel_torque}"/>
    <velocity name="wheel_right_motor" joint="wheel_right_joint" kv="{s.wheel_kv}"
              forcerange="{-s.wheel_torque} {s.wheel_torque}"/>
  </actuator>
</mujoco>
"""
    return xml, assets


#: The robot in an empty world, shipped with the package (kept equal to the generator).
SHIPPED_MODEL = Path(__file__).parent / "assets" / "turtlebot_swiftpro.xml"


def write_mjcf(world: World, folder: str | Path, name: str = "world",
               params: TurtlebotParams | None = None,
               settings: ModelSettings | None = None) -> Path:
    """Write the MJCF of ``world`` and its textures into ``folder`` (created), so that the
    scene opens in MuJoCo's own viewer (``python -m mujoco.viewer --mjcf FILE``).

    Returns:
        The path of ``<name>.xml``.
    """
    from taskprio.robots.params import TURTLEBOT

    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    xml, assets = build_mjcf(world, params or TURTLEBOT, settings)
    for filename, data in assets.items():
        (folder / filename).write_bytes(data)
    path = folder / f"{name}.xml"
    path.write_text(xml)
    return path
