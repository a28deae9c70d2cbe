"""The one place where missions are registered.

A mission is one :class:`Mission` record: its name and aliases, a one-line description,
the parser of its typed ``[targets]`` (:mod:`~taskprio.missions.targets`), its tree
builder, its default scenario file, and optional hooks (whole-scenario checks, where it
puts objects for the honest outcome, a layout generator for ``taskprio sweep``). The CLI
(``taskprio mission``, ``scenario``, ``mjcf``, ``sweep``, ``ros mission``), the scenario
loader and checks, the outcome judge and the runner all look missions up here.

A user registers their own mission::

    from taskprio.missions import Mission, register_mission
    from taskprio.missions.targets import parse_location_targets

    register_mission(Mission(
        name="wave", description="raise the cup and put it back",
        parse_targets=parse_location_targets, build_tree=my_tree_builder,
        scenario_file="wave.toml"))  # a path, relative to the working directory

and then loads a scenario with ``[mission] name = "wave"`` and runs it with
:func:`~taskprio.missions.run_mission` like any shipped mission.
"""

from __future__ import annotations

import functools
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from importlib import resources
from pathlib import Path
from typing import TYPE_CHECKING, Any

from taskprio.validation import short_repr

from . import targets as tg

if TYPE_CHECKING:
    import py_trees

    from taskprio.robots.params import TurtlebotParams
    from taskprio.sim.world import World

    from .context import MissionContext
    from .outcome import PlacedTarget
    from .scenario import Scenario

__all__ = [
    "Mission",
    "UnknownMissionError",
    "get_mission",
    "mission_names",
    "missions",
    "register_mission",
    "resolve_name",
    "unregister_mission",
]

#: ``parse_targets(parser, table, world, mission_name) -> Targets``.
TargetsParserFn = Callable[[tg.TargetsParser, dict, "World", str], Mapping[str, Any]]
#: ``build_tree(ctx) -> root behaviour``.
TreeBuilder = Callable[["MissionContext"], "py_trees.behaviour.Behaviour"]
#: ``check(scenario, fail)``: raise ``fail(key, value, problem)`` for a problem.
ScenarioCheck = Callable[["Scenario", Callable[[str, object, str], Exception]], None]
#: ``placed_targets(scenario, params) -> [PlacedTarget]``.
PlacedTargetsFn = Callable[["Scenario", "TurtlebotParams"], list["PlacedTarget"]]
#: ``layout(mission_name, seed, index) -> scenario table`` (deterministic).
LayoutFn = Callable[[str, int, int], dict[str, Any]]


class UnknownMissionError(ValueError):
    """A mission name that no record has; the message lists the known ones."""


@dataclass(frozen=True)
class Mission:
    """One mission: everything the package needs to know of it.

    Attributes:
        name: what ``[mission] name`` and ``taskprio mission NAME`` say (``"G"``).
        description: one line for help texts.
        parse_targets: parser of the ``[targets]`` table (see
            :mod:`~taskprio.missions.targets`).
        build_tree: ``build_tree(ctx)`` returns the root of the mission's behaviour tree.
        scenario_file: the default scenario file (a path; relative paths are relative to
            the working directory); ``None`` if there is none.
        aliases: other names (``"integration"`` for ``"I"``).
        check: extra whole-scenario checks (run after the common ones).
        placed_targets: where the mission puts objects, for the honest outcome (default:
            on the floor at ``targets.place``, if the targets have one).
        sweep_layout: random-layout generator for ``taskprio sweep`` (``None``: no sweep).
        sweep_figures: summary entries a sweep copies into each run's record.
        needs_camera: the mission cannot run without camera images (in the kinematic
            simulator only with ``world.kinematic_camera``).
    """

    name: str
    description: str
    parse_targets: TargetsParserFn
    build_tree: TreeBuilder
    scenario_file: str | Path | None = None
    aliases: tuple[str, ...] = ()
    check: ScenarioCheck | None = None
    placed_targets: PlacedTargetsFn | None = None
    sweep_layout: LayoutFn | None = None
    sweep_figures: tuple[str, ...] = ()
    needs_camera: bool = False

    def __post_init__(self) -> None:
        if not isinstance(self.name, str) or not self.name.strip():
            raise ValueError(f"a mission name must be a non-empty string, got "
                             f"{short_repr(self.name)}")
        for f in ("parse_targets", "build_tree"):
            if not callable(getattr(self, f)):
                raise ValueError(f"mission {self.name!r}: {f} must be callable, got "
                                 f"{short_repr(getattr(self, f))}")

    def default_scenario_path(self) -> Path:
        """The default scenario file of this mission.

        Raises:
            UnknownMissionError: the mission has none.
        """
        if self.scenario_file is None:
            raise UnknownMissionError(f"mission {self.name!r} has no default scenario file; "
                                      "give one with --scenario")
        return Path(self.scenario_file)


_REGISTRY: dict[str, Mission] = {}
_ALIASES: dict[str, str] = {}


def register_mission(mission: Mission, replace: bool = False) -> Mission:
    """Register ``mission`` (and its aliases); returns it.

    Raises:
        ValueError: the name or an alias is taken (unless ``replace``).
    """
    _builtin()
    taken = [n for n in (mission.name, *mission.aliases)
             if (n in _REGISTRY or n in _ALIASES)
             and resolve_name(n) != mission.name]
    if mission.name in _REGISTRY and not replace:
        taken.insert(0, mission.name)
    if taken and not replace:
        raise ValueError(f"mission name(s) already registered: {', '.join(taken)}")
    if replace:
        unregister_mission(mission.name)
    _add(mission)
    return mission


def unregister_mission(name: str) -> None:
    """Remove a registered mission (by name or alias); nothing if it is not there."""
    _builtin()
    key = _ALIASES.get(name, name)
    record = _REGISTRY.pop(key, None)
    if record is not None:
        for alias in record.aliases:
            _ALIASES.pop(alias, None)


def resolve_name(name: str) -> str:
    """The mission name that ``name`` (a name or an alias) stands for; unknown names are
    returned as they are."""
    _builtin()
    return _ALIASES.get(name, name)


def get_mission(name: object) -> Mission:
    """The record of mission ``name`` (a name or an alias).

    Raises:
        UnknownMissionError: no such mission; the message lists the known ones.
    """
    _builtin()
    if isinstance(name, str):
        record = _REGISTRY.get(_ALIASES.get(name, name))
        if record is not None:
            return record
    raise UnknownMissionError(f"unknown mission {short_repr(name)}; missions: "
                              f"{describe_names()}")


def missions() -> list[Mission]:
    """Every registered mission, in registration order."""
    _builtin()
    return list(_REGISTRY.values())


def mission_names() -> list[str]:
    """Names of the registered missions, in registration order."""
    return [m.name for m in missions()]


def describe_names() -> str:
    """``"D*, D, E, F, G, H, I (integration)"``: the names and aliases, for messages."""
    return ", ".join(m.name + (f" ({', '.join(m.aliases)})" if m.aliases else "")
                     for m in missions())


def _add(mission: Mission) -> None:
    _REGISTRY[mission.name] = mission
    for alias in mission.aliases:
        _ALIASES[alias] = mission.name


# ----------------------------------------------------------------------------- built-in
def _tree(module: str, function: str) -> TreeBuilder:
    """A builder that imports ``module`` when first used (mission I's tree pulls in the
    whole navigation stack; the scenario loader must not)."""

    def build(ctx: MissionContext) -> py_trees.behaviour.Behaviour:
        import importlib

        return getattr(importlib.import_module(module, __package__), function)(ctx)

    build.__name__ = build.__qualname__ = function
    build.__doc__ = f"The tree of ``{module.lstrip('.')}.{function}``."
    return build


def _parse_integration(parser: tg.TargetsParser, t: dict, world: World,
                       mission: str) -> Mapping[str, Any]:
    from .integration import parse_targets

    return parse_targets(parser, t, world)


def _check_arm_reach(scenario: Scenario, fail: Callable[[str, object, str], Exception]) -> None:
    from .scenario_checks import check_arm_only_reach

    check_arm_only_reach(scenario, fail)


def _check_integration(scenario: Scenario,
                       fail: Callable[[str, object, str], Exception]) -> None:
    from .integration_checks import check_integration

    check_integration(scenario, fail)


def _layout_i(mission: str, seed: int, index: int) -> dict[str, Any]:
    from .layout_i import generate_layout_i

    return generate_layout_i(seed, index)


def _platform_target(scenario: Scenario, params: TurtlebotParams) -> list[PlacedTarget]:
    from .outcome import platform_targets

    return platform_targets(scenario, params)


def _shipped(name: str) -> Path:
    """A scenario file shipped in the package (``missions/scenarios/``)."""
    return Path(str(resources.files("taskprio.missions") / "scenarios" / name))


def _layout(kind: str, **options: Any) -> LayoutFn:
    """A D-H layout generator of :mod:`~taskprio.missions.sweep`: the shared start and
    noise, then ``sweep.<kind>`` fills in the mission's part."""
    def layout(mission: str, seed: int, index: int) -> dict[str, Any]:
        from . import sweep

        rng, data, start, theta = sweep.base_layout(mission, seed, index)
        getattr(sweep, kind)(rng, data, start, theta, **options)
        return data

    return layout


#: Summary entries of mission I that a sweep keeps per run.
_I_FIGURES = ("objects_total", "objects_placed", "placed_error_m", "explored_fraction",
    "map_f1", "slam_ate_m", "dead_reckoning_ate_m", "min_wall_clearance_m",
    "distance_travelled_m")


@functools.cache
def _builtin() -> None:
    """Register the shipped missions (once, on first use: the records import the trees,
    which import the scenario module, which looks missions up here)."""
    trees = ".trees"
    for record in (
        Mission("D*", "visit cup locations (position only) with the whole robot",
                tg.parse_location_targets, _tree(trees, "locations_tree"),
                _shipped("task_d_star.toml"),
                sweep_layout=_layout("layout_locations", with_yaw=False)),
        Mission("D", "visit cup locations with a yaw, the base placed first",
                functools.partial(tg.parse_location_targets, with_yaw=True),
                _tree(trees, "locations_tree"),
                _shipped("task_d.toml"),
                sweep_layout=_layout("layout_locations", with_yaw=True)),
        Mission("E", "pick an object in front with the arm alone",
                tg.parse_pick_targets, _tree(trees, "task_e"), _shipped("task_e.toml"),
                check=_check_arm_reach, sweep_layout=_layout("layout_in_reach")),
        Mission("F", "pick an object in front and put it on the robot's platform",
                tg.parse_pick_targets, _tree(trees, "task_f"), _shipped("task_f.toml"),
                check=_check_arm_reach, placed_targets=_platform_target,
                sweep_layout=_layout("layout_in_reach")),
        Mission("G", "pick, carry and place an object with dead reckoning and weighting",
                tg.parse_transport_targets, _tree(trees, "task_g"), _shipped("task_g.toml"),
                sweep_layout=_layout("layout_transport", prior_sigma=0.004)),
        Mission("H", "find an object by its ArUco marker, pick, carry and place it",
                tg.parse_detect_transport_targets, _tree(trees, "task_h"),
                _shipped("task_h.toml"),
                sweep_layout=_layout("layout_transport", prior_sigma=0.08, marker_ids=True),
                needs_camera=True),
        Mission("I", "explore an unknown area with SLAM and fetch every marked object",
                _parse_integration, _tree(".integration", "task_i"),
                _shipped("task_i.toml"), aliases=("integration",), needs_camera=True,
                check=_check_integration, sweep_layout=_layout_i,
                sweep_figures=_I_FIGURES),
    ):
        _add(record)
