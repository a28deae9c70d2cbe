"""Mission scenarios: TOML files that describe the world, the robot, the controller and the
targets of a mission.

The report's scenarios ship as defaults (``taskprio/missions/scenarios/*.toml``); a user
writes their own with the same keys. Every value is checked when the file is read, and a
bad one raises :class:`ScenarioError` naming the file, the key and the value.

Units are SI and positions are in the world frame NED (z down: heights above the floor are
negative z). A minimal file::

    [mission]
    name = "D*"

    [targets]
    locations = [[2.05, 0.15, -0.18], [1.05, -0.15, -0.25]]

See ``docs/scenarios.md`` and the shipped files for every key.
"""

from __future__ import annotations

import dataclasses
import math
import tomllib
from collections.abc import Iterator, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from taskprio.perception.defaults import DEFAULT_BOX_SIZE, DEFAULT_MARKER_SIZE
from taskprio.robots.params import TURTLEBOT
from taskprio.sim.world import Box, CylinderObstacle, Wall, World
from taskprio.validation import short_repr

from . import targets as _targets
from .registry import UnknownMissionError, get_mission
from .scenario_checks import check_scenario

__all__ = [
    "ControllerSettings",
    "Scenario",
    "ScenarioError",
    "default_scenario_path",
    "load_scenario",
    "shipped_scenarios",
]

#: ``targets.approach_side`` values (see :mod:`~taskprio.missions.targets`).
APPROACH_SIDES = _targets.APPROACH_SIDES


class ScenarioError(ValueError):
    """A scenario file (or value) is invalid; the message names the file, key and value."""


@dataclass(frozen=True)
class ControllerSettings:
    """Gains and thresholds of the task-priority controllers of a mission.

    Attributes:
        damping, damping_region: DLS damping (see :class:`~taskprio.TaskPriority`).
        max_velocity: limits of ``[v, w, dq1..dq4]`` for velocity scaling.
        position_gain: gain of the EE position / configuration task, 1/s.
        yaw_gain: gain of the yaw row of the configuration task, 1/s.
        joint_limit_activation, joint_limit_release, joint_limit_gain: the set-based
            joint-limit tasks (rad, rad, rad/s).
        obstacle_activation, obstacle_release, obstacle_gain: the set-based obstacle task on
            the base (task H; m, m, m/s).
        lift_weights: solution weighting while lifting (``SendFlag``), one per DOF.
        tolerance: a sub-task ends when every error is below this (m and rad).
        subtask_timeout_s: simulated seconds a motion sub-task may take.
        control_rate_hz: rate of the controller and of the tree's ticks.
    """

    damping: float = 0.05
    damping_region: float | None = 0.1
    max_velocity: tuple[float, ...] = tuple(TURTLEBOT.max_velocity.tolist())
    position_gain: float = 1.0
    yaw_gain: float = 1.0
    joint_limit_activation: float = 0.05
    joint_limit_release: float = 0.10
    joint_limit_gain: float = 0.5
    obstacle_activation: float = 0.30
    obstacle_release: float = 0.36
    obstacle_gain: float = 0.2
    lift_weights: tuple[float, ...] = (50.0, 50.0, 1.0, 1.0, 1.0, 1.0)
    tolerance: float = 0.01
    subtask_timeout_s: float = 90.0
    control_rate_hz: float = 50.0


@dataclass(frozen=True)
class Scenario:
    """A parsed scenario.

    Attributes:
        name: mission name (``"D*"``, ``"D"``, ... ``"I"``, or a user-registered one; see
            :mod:`~taskprio.missions.registry`).
        description: free text.
        world: the simulated world (start pose, boxes, walls, obstacles, noise, seed).
        controller: controller settings.
        home_arm: arm joints whose cup position ``Adjust_EE`` goes to, rad.
        timeout_s: simulated seconds the whole mission may take.
        log_rate_hz: rate of the logged state topics.
        camera_rate_hz: rate of the logged camera images (0: none). Rendering a 640 x 480
            image costs 15-30 ms (EGL on llvmpipe): at 1 Hz that is already about a quarter
            of a MuJoCo mission's wall time; perception renders its own images.
        targets: the mission's typed targets (:mod:`~taskprio.missions.targets`; any
            mapping of the same keys works too).
        source: the file it was read from (``None`` if built in code).
    """

    name: str
    world: World
    controller: ControllerSettings = field(default_factory=ControllerSettings)
    description: str = ""
    home_arm: tuple[float, ...] = TURTLEBOT.arm.home
    timeout_s: float = 900.0
    log_rate_hz: float = 20.0
    camera_rate_hz: float = 1.0
    targets: Mapping[str, Any] = field(default_factory=dict)
    source: Path | None = None

    def with_rates(self, log_rate_hz: float | None = None,
                   camera_rate_hz: float | None = None) -> Scenario:
        """The same scenario with other log rates (``None`` keeps one); ``ScenarioError``
        for a log rate that is not positive or a camera rate that is negative."""
        log = self.log_rate_hz if log_rate_hz is None else float(log_rate_hz)
        cam = self.camera_rate_hz if camera_rate_hz is None else float(camera_rate_hz)
        if not (math.isfinite(log) and log > 0):
            raise ScenarioError(f"log rate must be a positive number of Hz, got "
                                f"{short_repr(log_rate_hz)}")
        if not (math.isfinite(cam) and cam >= 0):
            raise ScenarioError(f"camera rate must be a number of Hz >= 0, got "
                                f"{short_repr(camera_rate_hz)}")
        return dataclasses.replace(self, log_rate_hz=log, camera_rate_hz=cam)

    def with_seed(self, seed: int) -> Scenario:
        """The same scenario with another random seed."""
        world = dataclasses.replace(self.world, seed=seed)
        return Scenario(self.name, world, self.controller, self.description, self.home_arm,
                        self.timeout_s, self.log_rate_hz, self.camera_rate_hz, self.targets,
                        self.source)


def default_scenario_path(mission: str) -> Path:
    """Path of the shipped scenario file of ``mission`` (a name or an alias, see
    :mod:`~taskprio.missions.registry`)."""
    try:
        return get_mission(mission).default_scenario_path()
    except UnknownMissionError as exc:
        raise ScenarioError(str(exc)) from None


def shipped_scenarios() -> dict[str, Path]:
    """The scenario files that ship with taskprio, by name (``task_i_rooms``: the file's
    name without ``.toml``)."""
    folder = Path(__file__).with_name("scenarios")
    return {p.stem: p for p in sorted(folder.glob("*.toml"))}


def load_scenario(path: str | Path | None = None, mission: str | None = None) -> Scenario:
    """Read a scenario file (or the default one of ``mission``) and check every value.
    ``path`` may also name a shipped scenario (see :func:`shipped_scenarios`, e.g.
    ``"task_i_rooms"``) where no such file exists.

    Raises:
        ScenarioError: the file is missing, is not TOML, or has a bad key or value (the
            message names the file, the key and the value).
    """
    if mission is not None:
        try:
            mission = get_mission(mission).name
        except UnknownMissionError as exc:
            raise ScenarioError(str(exc)) from None
    if path is None:
        if mission is None:
            raise ScenarioError("give a scenario file or a mission name")
        path = default_scenario_path(mission)
    path = Path(path)
    shipped = shipped_scenarios()
    if not path.exists() and path.parent == Path() and path.stem in shipped and (
            path.suffix in ("", ".toml")):
        path = shipped[path.stem]
    try:
        if path.is_file() and path.stat().st_size > MAX_SCENARIO_BYTES:
            raise ScenarioError(f"{path}: {path.stat().st_size} bytes is too large for a "
                                f"scenario file (at most {MAX_SCENARIO_BYTES} bytes)")
        raw = path.read_bytes()
    except OSError as exc:
        raise ScenarioError(f"{path}: cannot read scenario file "
                            f"({exc.strerror or exc})") from exc
    text = _decode(path, raw)
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ScenarioError(f"{path}: not valid TOML: {exc}") from exc
    return _Parser(path).scenario(data, mission)


#: Largest scenario file read, bytes (the shipped ones are about 1 kB).
MAX_SCENARIO_BYTES = 1_000_000


def _decode(path: Path, raw: bytes) -> str:
    """The text of a scenario file: UTF-8 (a leading byte-order mark is dropped)."""
    if raw.startswith((b"\xff\xfe", b"\xfe\xff")):
        raise ScenarioError(f"{path}: the file is UTF-16 text; TOML scenarios must be UTF-8 "
                            "(save it as UTF-8)")
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        line = raw[: exc.start].count(b"\n") + 1
        raise ScenarioError(f"{path}: not UTF-8 text: byte 0x{raw[exc.start]:02x} on line "
                            f"{line} (offset {exc.start}); TOML scenarios must be UTF-8") from exc
    return text.removeprefix("\ufeff")


class _Parser:
    """Turns TOML tables into a :class:`Scenario`, naming the file and key on any error."""

    # [ros] (topic names, watchdog) is read and checked by taskprio.ros.settings.
    SECTIONS = ("mission", "robot", "controller", "world", "targets", "boxes", "walls",
                "obstacles", "ros")

    def __init__(self, path: Path) -> None:
        self.path = path

    def fail(self, key: str, value: object, problem: str) -> ScenarioError:
        if len(key) > 80:  # a key is quoted too, and may be as long as a value
            key = key[:77] + "..."
        return ScenarioError(f"{self.path}: {key} = {short_repr(value)}: {problem}")

    # ------------------------------------------------------------- typed getters
    def table(self, data: dict, key: str) -> dict:
        value = data.get(key, {})
        if not isinstance(value, dict):
            raise self.fail(key, value, "must be a table ([section])")
        return value

    def number(self, table: dict, section: str, key: str, default: float | None,
               minimum: float | None = None, positive: bool = False) -> float:
        name = f"{section}.{key}"
        if key not in table:
            if default is None:
                raise self.fail(name, None, "is required")
            return default
        value = table[key]
        if isinstance(value, bool) or not isinstance(value, int | float):
            raise self.fail(name, value, "must be a number")
        f = float(value)
        if not math.isfinite(f):
            raise self.fail(name, value, "must be finite")
        if positive and f <= 0:
            raise self.fail(name, value, "must be > 0")
        if minimum is not None and f < minimum:
            raise self.fail(name, value, f"must be >= {minimum}")
        return f

    def vector(self, table: dict, section: str, key: str, size: int | tuple[int, ...],
               default: tuple[float, ...] | None, positive: bool = False) -> tuple[float, ...]:
        name = f"{section}.{key}"
        if key not in table:
            if default is None:
                raise self.fail(name, None, "is required")
            return default
        return self.as_vector(name, table[key], size, positive)

    def as_vector(self, name: str, value: object, size: int | tuple[int, ...],
                  positive: bool = False) -> tuple[float, ...]:
        sizes = (size,) if isinstance(size, int) else size
        if not isinstance(value, list) or len(value) not in sizes:
            want = " or ".join(str(s) for s in sizes)
            raise self.fail(name, value, f"must be a list of {want} numbers")
        out = []
        for v in value:
            if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v):
                raise self.fail(name, value, "must contain finite numbers only")
            if positive and v <= 0:
                raise self.fail(name, value, "must contain positive numbers only")
            out.append(float(v))
        return tuple(out)

    def unknown(self, table: dict, section: str, known: set[str]) -> None:
        for key in table:
            if key not in known:
                raise self.fail(f"{section}.{key}", table[key],
                                f"unknown key; known keys: {', '.join(sorted(known))}")

    # ------------------------------------------------------------- sections
    def scenario(self, data: dict, mission: str | None) -> Scenario:
        for key in data:
            if key not in self.SECTIONS:
                raise self.fail(key, data[key],
                                f"unknown section; sections: {', '.join(self.SECTIONS)}")
        m = self.table(data, "mission")
        self.unknown(m, "mission", {"name", "description", "timeout_s", "log_rate_hz",
                                    "camera_rate_hz"})
        name = m.get("name", mission)
        try:
            record = get_mission(name)
        except UnknownMissionError:
            from .registry import describe_names

            raise self.fail("mission.name", name,
                            f"must be one of {describe_names()}") from None
        name = record.name
        if mission is not None and name != mission:
            raise self.fail("mission.name", name, f"this file is for mission {name}, "
                            f"not {mission}")
        description = m.get("description", "")
        if not isinstance(description, str):
            raise self.fail("mission.description", description, "must be a string")
        timeout = self.number(m, "mission", "timeout_s", 900.0, positive=True)
        log_rate = self.number(m, "mission", "log_rate_hz", 20.0, positive=True)
        camera_rate = self.number(m, "mission", "camera_rate_hz", 1.0, minimum=0.0)

        robot = self.table(data, "robot")
        self.unknown(robot, "robot", {"start_pose", "start_arm", "home_arm"})
        start_pose = self.vector(robot, "robot", "start_pose", 3, (0.0, 0.0, 0.0))
        start_arm = self.vector(robot, "robot", "start_arm", 4, (0.0, 0.0, 0.0, 0.0))
        home_arm = self.vector(robot, "robot", "home_arm", 4, TURTLEBOT.arm.home)
        lo, hi = TURTLEBOT.arm.lower_limits, TURTLEBOT.arm.upper_limits
        for key, joints in (("robot.start_arm", start_arm), ("robot.home_arm", home_arm)):
            for i, qi in enumerate(joints):
                if not lo[i] <= qi <= hi[i]:
                    raise self.fail(key, list(joints),
                                    f"q{i + 1} = {qi} is outside its limits [{lo[i]:.4f}, "
                                    f"{hi[i]:.4f}]")

        controller = self.controller(self.table(data, "controller"))
        world_t = self.table(data, "world")
        self.unknown(world_t, "world", {"seed", "lidar_noise", "wheel_slip", "wheel_radius_error",
                                        "wheel_track_error", "encoder_noise",
                                        "kinematic_camera"})
        kinematic_camera = world_t.get("kinematic_camera", False)
        if not isinstance(kinematic_camera, bool):
            raise self.fail("world.kinematic_camera", kinematic_camera, "must be true or false")
        seed = world_t.get("seed", 0)
        if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
            raise self.fail("world.seed", seed, "must be a non-negative integer")
        try:
            world = World(
                start_pose=start_pose,
                start_arm=start_arm,
                boxes=tuple(self.boxes(data.get("boxes", []))),
                walls=tuple(self.walls(data.get("walls", []))),
                obstacles=tuple(self.obstacles(data.get("obstacles", []))),
                seed=seed,
                lidar_noise=self.number(world_t, "world", "lidar_noise", 0.0, minimum=0.0),
                wheel_slip=self.number(world_t, "world", "wheel_slip", 0.0, minimum=0.0),
                wheel_radius_error=self.vector(world_t, "world", "wheel_radius_error", 2,
                                               (0.0, 0.0)),
                wheel_track_error=self.number(world_t, "world", "wheel_track_error", 0.0,
                                              minimum=-0.49),
                encoder_noise=self.number(world_t, "world", "encoder_noise", 0.0, minimum=0.0),
                kinematic_camera=kinematic_camera,
            )
        except ScenarioError:
            raise
        except ValueError as exc:
            raise ScenarioError(f"{self.path}: {exc}") from exc
        targets = self.targets(name, self.table(data, "targets"), world)
        scenario = Scenario(name=name, world=world, controller=controller,
                            description=description, home_arm=home_arm, timeout_s=timeout,
                            log_rate_hz=log_rate, camera_rate_hz=camera_rate, targets=targets,
                            source=self.path)
        check_scenario(scenario, self.fail)
        if record.check is not None:
            record.check(scenario, self.fail)
        return scenario

    def controller(self, t: dict) -> ControllerSettings:
        d = ControllerSettings()
        known = set(ControllerSettings.__dataclass_fields__)
        self.unknown(t, "controller", known)
        s = "controller"
        region = t.get("damping_region", d.damping_region)
        if region is not None and region is not False:
            region = self.number(t, s, "damping_region", d.damping_region, positive=True)
        else:
            region = None
        settings = ControllerSettings(
            damping=self.number(t, s, "damping", d.damping, minimum=0.0),
            damping_region=region,
            max_velocity=self.vector(t, s, "max_velocity", 6, d.max_velocity, positive=True),
            position_gain=self.number(t, s, "position_gain", d.position_gain, minimum=0.0),
            yaw_gain=self.number(t, s, "yaw_gain", d.yaw_gain, minimum=0.0),
            joint_limit_activation=self.number(t, s, "joint_limit_activation",
                                               d.joint_limit_activation, minimum=0.0),
            joint_limit_release=self.number(t, s, "joint_limit_release", d.joint_limit_release,
                                            positive=True),
            joint_limit_gain=self.number(t, s, "joint_limit_gain", d.joint_limit_gain,
                                         minimum=0.0),
            obstacle_activation=self.number(t, s, "obstacle_activation", d.obstacle_activation,
                                            positive=True),
            obstacle_release=self.number(t, s, "obstacle_release", d.obstacle_release,
                                         positive=True),
            obstacle_gain=self.number(t, s, "obstacle_gain", d.obstacle_gain, minimum=0.0),
            lift_weights=self.vector(t, s, "lift_weights", 6, d.lift_weights, positive=True),
            tolerance=self.number(t, s, "tolerance", d.tolerance, positive=True),
            subtask_timeout_s=self.number(t, s, "subtask_timeout_s", d.subtask_timeout_s,
                                          positive=True),
            control_rate_hz=self.number(t, s, "control_rate_hz", d.control_rate_hz,
                                        positive=True),
        )
        if settings.joint_limit_release <= settings.joint_limit_activation:
            raise self.fail("controller.joint_limit_release", settings.joint_limit_release,
                            "must be larger than controller.joint_limit_activation "
                            f"({settings.joint_limit_activation})")
        if settings.obstacle_release <= settings.obstacle_activation:
            raise self.fail("controller.obstacle_release", settings.obstacle_release,
                            "must be larger than controller.obstacle_activation "
                            f"({settings.obstacle_activation})")
        return settings

    def array_of_tables(self, items: object, section: str,
                        known: set[str]) -> Iterator[tuple[str, dict]]:
        """``(label, table)`` for each table of ``[[section]]`` (label ``section[i]``), each
        checked to be a table with only ``known`` keys."""
        if not isinstance(items, list):
            raise self.fail(section, items, f"must be an array of tables ([[{section}]])")
        for i, item in enumerate(items):
            s = f"{section}[{i}]"
            if not isinstance(item, dict):
                raise self.fail(s, item, "must be a table")
            self.unknown(item, s, known)
            yield s, item

    def boxes(self, items: object) -> list[Box]:
        out: list[Box] = []
        known = {"name", "position", "size", "yaw", "marker_id", "marker_size", "marker_faces",
                 "mass", "rgba"}
        for s, b in self.array_of_tables(items, "boxes", known):
            name = b.get("name")
            if not isinstance(name, str) or not name:
                raise self.fail(f"{s}.name", name, "must be a non-empty string")
            for j, other in enumerate(out):
                if other.name == name:
                    raise self.fail(f"{s}.name", name, f"boxes[{j}] has that name already; "
                                    "box names must be unique")
            size = self.vector(b, s, "size", 3, DEFAULT_BOX_SIZE, positive=True)
            pos = self.vector(b, s, "position", (2, 3), None)
            if len(pos) == 2:  # on the floor
                pos = (pos[0], pos[1], -size[2] / 2)
            marker = b.get("marker_id")
            if marker is not None and (isinstance(marker, bool) or not isinstance(marker, int)
                                       or not 0 <= marker < 50):
                raise self.fail(f"{s}.marker_id", marker, "must be an integer 0..49 "
                                "(DICT_4X4_50)")
            faces = b.get("marker_faces", ["+x", "-x", "+y", "-y"])
            allowed_faces = {"+x", "-x", "+y", "-y", "top"}
            if not isinstance(faces, list) or not set(faces) <= allowed_faces:
                raise self.fail(f"{s}.marker_faces", faces,
                                f"must be a list of {sorted(allowed_faces)}")
            try:
                out.append(Box(
                    name=name, size=size, position=pos,
                    yaw=self.number(b, s, "yaw", 0.0),
                    marker_id=marker,
                    marker_size=self.number(b, s, "marker_size", DEFAULT_MARKER_SIZE,
                                            positive=True),
                    marker_faces=tuple(faces),
                    mass=self.number(b, s, "mass", 0.05, positive=True),
                    rgba=self.vector(b, s, "rgba", 4, (0.85, 0.85, 0.85, 1.0)),
                ))
            except ValueError as exc:
                raise self.fail(s, b, str(exc)) from exc
        return out

    def walls(self, items: object) -> list[Wall]:
        out = []
        for s, w in self.array_of_tables(items, "walls", {"start", "end", "height",
                                                           "thickness"}):
            try:
                out.append(Wall(start=self.vector(w, s, "start", 2, None),
                                end=self.vector(w, s, "end", 2, None),
                                height=self.number(w, s, "height", 0.5, positive=True),
                                thickness=self.number(w, s, "thickness", 0.05, positive=True)))
            except ValueError as exc:
                if isinstance(exc, ScenarioError):
                    raise
                raise self.fail(s, w, str(exc)) from exc
        return out

    def obstacles(self, items: object) -> list[CylinderObstacle]:
        out = []
        for s, o in self.array_of_tables(items, "obstacles", {"centre", "radius", "height"}):
            out.append(CylinderObstacle(
                centre=self.vector(o, s, "centre", 2, None),
                radius=self.number(o, s, "radius", 0.1, positive=True),
                height=self.number(o, s, "height", 0.5, positive=True)))
        return out

    def targets(self, mission: str, t: dict, world: World) -> Mapping[str, Any]:
        """The mission's typed ``[targets]``, parsed by its registered parser."""
        return get_mission(mission).parse_targets(self, t, world, mission)
