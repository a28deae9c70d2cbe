"""Typed ``[targets]`` of the missions: one frozen dataclass and one parser per schema.

Each mission's record in :mod:`~taskprio.missions.registry` names the parser of its
``[targets]`` table. A parser gets the scenario file's parser (which names the file and the
key in every error: ``parser.fail``, ``parser.number``, ``parser.vector``,
``parser.as_vector``, ``parser.unknown``), the raw table, the parsed world and the mission
name, and returns a :class:`Targets`.

A :class:`Targets` is also a read-only mapping of its fields (``targets["object"]``,
``"place" in targets``, ``targets.get("known_objects", {})``), so code written for the
plain tables of older versions keeps working; a field that a schema does not have is simply
not in the mapping.

Units are SI, positions world NED (z down), as in the scenario files.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Iterator, Mapping
from dataclasses import dataclass, field
from typing import Any, Protocol

from taskprio.sim.world import World

__all__ = [
    "APPROACH_SIDES",
    "DetectTransportTargets",
    "IntegrationTargets",
    "LocationTargets",
    "PickTargets",
    "Targets",
    "TargetsParser",
    "TransportTargets",
    "parse_detect_transport_targets",
    "parse_location_targets",
    "parse_pick_targets",
    "parse_transport_targets",
]

#: ``targets.approach_side``: from the robot's side of the target, the free side nearest
#: the robot, or a fixed world direction.
APPROACH_SIDES = ("robot", "free", "+x", "-x", "+y", "-y")


class TargetsParser(Protocol):
    """What a targets parser may use of the scenario file's parser (all errors name the
    file and the key)."""

    def fail(self, key: str, value: object, problem: str) -> Exception: ...

    def number(self, table: dict, section: str, key: str, default: float | None,
               minimum: float | None = None, positive: bool = False) -> float: ...

    def vector(self, table: dict, section: str, key: str, size: int | tuple[int, ...],
               default: tuple[float, ...] | None, positive: bool = False
               ) -> tuple[float, ...]: ...

    def as_vector(self, name: str, value: object, size: int | tuple[int, ...],
                  positive: bool = False) -> tuple[float, ...]: ...

    def unknown(self, table: dict, section: str, known: set[str]) -> None: ...


class Targets(Mapping[str, Any]):
    """Base of the typed targets: a frozen dataclass that reads as a mapping of its
    fields. Subclasses are ``@dataclass(frozen=True)``."""

    def __getitem__(self, key: str) -> Any:
        if key in self._keys():
            return getattr(self, key)
        raise KeyError(key)

    def __iter__(self) -> Iterator[str]:
        return iter(self._keys())

    def __len__(self) -> int:
        return len(self._keys())

    def _keys(self) -> tuple[str, ...]:
        return tuple(f.name for f in dataclasses.fields(self))  # type: ignore[arg-type]

    def replace(self, **changes: Any) -> Targets:
        """A copy with ``changes`` (field = value)."""
        return dataclasses.replace(self, **changes)  # type: ignore[type-var]


# ----------------------------------------------------------------------------- D*, D
@dataclass(frozen=True, eq=True)
class LocationTargets(Targets):
    """D* and D: cup locations to visit in order.

    Attributes:
        locations: ``[x, y, z]`` (D*) or ``[x, y, z, yaw]`` (D) per location, m and rad.
        approach_distance: how far short of a D location (along its yaw) the base stops
            before the whole robot closes in, m.
    """

    locations: list[tuple[float, ...]]
    approach_distance: float = 0.1


def parse_location_targets(parser: TargetsParser, t: dict, world: World, mission: str,
                           with_yaw: bool = False) -> LocationTargets:
    """``[targets]`` of D* (``locations`` of 3 or 4 numbers, a yaw ignored) and, with
    ``with_yaw``, of D (4 numbers, the yaw required)."""
    s = "targets"
    parser.unknown(t, s, {"locations", "approach_distance"})
    distance = parser.number(t, s, "approach_distance", 0.1, minimum=0.0)
    locs = t.get("locations")
    size = 4 if with_yaw else 3
    sizes = (4,) if with_yaw else (3, 4)
    if not isinstance(locs, list) or not locs:
        raise parser.fail("targets.locations", locs,
                          f"must be a non-empty list of [x, y, z{', yaw' * with_yaw}]")
    locations = [parser.as_vector(f"targets.locations[{i}]", loc, sizes)[:size]
                 for i, loc in enumerate(locs)]
    return LocationTargets(locations=locations, approach_distance=distance)


# ----------------------------------------------------------------------------- E, F
@dataclass(frozen=True, eq=True)
class PickTargets(Targets):
    """E and F: the object to pick (and the honest-outcome tolerances).

    Attributes:
        object: name of the box to pick.
        clearance: height of the approach point above the object's top, m.
        place_clearance: gap kept under the object when it is put down, m.
        place_tolerance: how far (horizontally) a placed object may lie from its target, m.
        push_tolerance: how far an object not handled may be pushed, m.
        approach_distance: cup distance short of a target when the base drives up, m.
        approach_side: from which side the base approaches (:data:`APPROACH_SIDES`).
        known_objects: other boxes where the mission believes they are (name -> x, y).
    """

    object: str
    clearance: float = 0.06
    place_clearance: float = 0.01
    place_tolerance: float = 0.02
    push_tolerance: float = 0.01
    approach_distance: float = 0.35
    approach_side: str = "robot"
    known_objects: dict[str, tuple[float, ...]] = field(default_factory=dict)


#: Keys every pick-and-place schema knows.
_PICK_KEYS = {"object", "clearance", "approach_offset", "place_clearance", "place_tolerance",
              "push_tolerance", "approach_distance", "approach_side", "known_objects"}
#: Keys of the transport missions (G, H) and of detection (H).
_TRANSPORT_KEYS = {"place", "known_object_position"}
_DETECT_KEYS = {"marker_ids", "search_turn_rate", "search_timeout_s", "detection_range"}


def _pick_fields(parser: TargetsParser, t: dict, world: World) -> dict[str, Any]:
    """The fields of :class:`PickTargets` from ``t`` (keys already checked)."""
    s = "targets"
    out: dict[str, Any] = {}
    # Honest outcomes and approach (issue 11): see taskprio.missions.outcome.
    out["place_tolerance"] = parser.number(t, s, "place_tolerance", 0.02, positive=True)
    out["push_tolerance"] = parser.number(t, s, "push_tolerance", 0.01, positive=True)
    out["approach_distance"] = parser.number(t, s, "approach_distance", 0.35, positive=True)
    side = t.get("approach_side", "robot")
    if side not in APPROACH_SIDES:
        raise parser.fail("targets.approach_side", side,
                          f"must be one of {', '.join(APPROACH_SIDES)}")
    out["approach_side"] = side
    known_objects = t.get("known_objects", {})
    if not isinstance(known_objects, dict):
        raise parser.fail("targets.known_objects", known_objects,
                          "must be a table of box name = [x, y]")
    names = [b.name for b in world.boxes]
    out["known_objects"] = {}
    for name, xy in known_objects.items():
        if name not in names:
            raise parser.fail(f"targets.known_objects.{name}", xy,
                              f"must name one of the boxes {names}")
        out["known_objects"][name] = parser.as_vector(f"targets.known_objects.{name}", xy, 2)
    obj = t.get("object")
    if obj not in names:
        raise parser.fail("targets.object", obj, f"must name one of the boxes {names}")
    out["object"] = obj
    out["clearance"] = parser.number(t, s, "clearance", 0.06, positive=True)
    out["place_clearance"] = parser.number(t, s, "place_clearance", 0.01, minimum=0.0)
    return out


def parse_pick_targets(parser: TargetsParser, t: dict, world: World,
                       mission: str) -> PickTargets:
    """``[targets]`` of E and F."""
    parser.unknown(t, "targets", _PICK_KEYS)
    return PickTargets(**_pick_fields(parser, t, world))


# ----------------------------------------------------------------------------- G
@dataclass(frozen=True, eq=True)
class TransportTargets(PickTargets):
    """G: pick, carry and place on the floor.

    Attributes:
        place: where the object goes (x, y on the floor), m.
        known_object_position: where the mission believes the object is (x, y), m;
            default its true position.
    """

    place: tuple[float, ...] = (0.0, 0.0)
    known_object_position: tuple[float, ...] = (0.0, 0.0)


def _transport_fields(parser: TargetsParser, t: dict, world: World) -> dict[str, Any]:
    out = _pick_fields(parser, t, world)
    box = world.box(out["object"])
    out["place"] = parser.vector(t, "targets", "place", 2, None)
    out["known_object_position"] = parser.vector(t, "targets", "known_object_position", 2,
                                                 (box.position[0], box.position[1]))
    return out


def parse_transport_targets(parser: TargetsParser, t: dict, world: World,
                            mission: str) -> TransportTargets:
    """``[targets]`` of G."""
    parser.unknown(t, "targets", _PICK_KEYS | _TRANSPORT_KEYS)
    return TransportTargets(**_transport_fields(parser, t, world))


# ----------------------------------------------------------------------------- H
@dataclass(frozen=True, eq=True)
class DetectTransportTargets(TransportTargets):
    """H: G with an ArUco detection of the object near its approximate position.

    Attributes:
        marker_ids: marker ids that identify the object.
        search_turn_rate: base turn rate while searching for the marker, rad/s.
        search_timeout_s: how long a search may take, s.
        detection_range: markers farther than this are ignored, m.
        marker_size: edge of the object's marker (from its box), m.
    """

    marker_ids: list[int] = field(default_factory=list)
    search_turn_rate: float = 0.4
    search_timeout_s: float = 30.0
    detection_range: float = 2.0
    marker_size: float = 0.075


def parse_detect_transport_targets(parser: TargetsParser, t: dict, world: World,
                                   mission: str) -> DetectTransportTargets:
    """``[targets]`` of H."""
    s = "targets"
    parser.unknown(t, s, _PICK_KEYS | _TRANSPORT_KEYS | _DETECT_KEYS)
    out = _transport_fields(parser, t, world)
    obj = out["object"]
    box = world.box(obj)
    ids = t.get("marker_ids", [box.marker_id] if box.marker_id is not None else [])
    if (not isinstance(ids, list) or not ids
            or not all(isinstance(i, int) and not isinstance(i, bool) for i in ids)):
        raise parser.fail("targets.marker_ids", ids, "must be a non-empty list of ids")
    out["marker_ids"] = ids
    out["search_turn_rate"] = parser.number(t, s, "search_turn_rate", 0.4, positive=True)
    out["search_timeout_s"] = parser.number(t, s, "search_timeout_s", 30.0, positive=True)
    out["detection_range"] = parser.number(t, s, "detection_range", 2.0, positive=True)
    if box.marker_id is None:
        raise parser.fail(f"boxes ({obj})", obj, f"task {mission} needs a marker_id on the "
                          "object")
    if abs(box.size[0] - box.size[1]) > 1e-9:
        raise parser.fail(f"boxes ({obj}).size", list(box.size),
                          f"task {mission} needs a square footprint (ArUco_Offset)")
    out["marker_size"] = box.marker_size
    return DetectTransportTargets(**out)


# ----------------------------------------------------------------------------- I
@dataclass(frozen=True, eq=True)
class IntegrationTargets(Targets):
    """I: what to fetch and where each goes; the objects' positions are not given (its
    parser is ``taskprio.missions.integration.parse_targets``).

    Attributes:
        marker_ids: the wanted marker ids (others are distractors).
        places: the place location (x, y, m) of each wanted id, in ``marker_ids`` order.
        object_size: size of the wanted boxes (x, y, z), m.
        marker_size: edge of their markers, m.
        clearance, place_clearance: as for :class:`PickTargets`, m.
        vicinity_distance: base standoff from an object to pick it, m.
        place_distance: base standoff from a place location, m.
        detection_range: markers farther than this are ignored, m.
        detection_period: seconds between marker detections while exploring.
        map_size: edge of the square the SLAM map covers, m.
        wall_timeout_s: wall-clock seconds the run may take.
        place_tolerance: how far a placed object may lie from its place, m.
        require_all: fail when a wanted id is never found.
        drive_velocity: the DWA's speed limits when the base drives on its own (forward
            m/s, yaw rate rad/s); default ``integration.DEFAULT_DRIVE_VELOCITY``
            (0.3 m/s, 1.0 rad/s), at most the Kobuki's limits of
            :mod:`taskprio.robots.params`. The controller's ``max_velocity`` bounds the
            whole-robot motions (pick, place), not this.
        stall_timeout_s: simulated seconds without progress (map, camera coverage,
            objects, finished sub-tasks) that end the run with a named reason.
    """

    marker_ids: list[int]
    places: Any
    object_size: tuple[float, ...] = (0.10, 0.10, 0.12)
    marker_size: float = 0.075
    clearance: float = 0.06
    place_clearance: float = 0.01
    vicinity_distance: float = 0.6
    place_distance: float = 0.5
    detection_range: float = 2.5
    detection_period: float = 0.5
    map_size: float = 16.0
    wall_timeout_s: float = 900.0
    place_tolerance: float = 0.03
    require_all: bool = True
    drive_velocity: tuple[float, float] | None = None
    stall_timeout_s: float = 240.0
