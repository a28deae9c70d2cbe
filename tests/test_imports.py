"""Every module of the package imports on its own, whatever is imported first (no cycles)."""

from __future__ import annotations

import importlib
import json
import pkgutil
import subprocess
import sys

import pytest

import taskprio


def _modules() -> list[str]:
    names = [m.name for m in pkgutil.walk_packages(taskprio.__path__, "taskprio.")]
    return sorted(n for n in names if not n.endswith("__main__"))


def test_every_module_imports_first() -> None:
    failures = []
    saved = {k: v for k, v in sys.modules.items() if k == "taskprio" or k.startswith("taskprio.")}
    try:
        for name in _modules():
            for key in [k for k in sys.modules if k == "taskprio" or k.startswith("taskprio.")]:
                del sys.modules[key]
            try:
                importlib.import_module(name)
            except ImportError as exc:
                if "rospy" in str(exc) or "mink" in str(exc):  # optional extras
                    continue
                failures.append(f"{name}: {exc}")
    finally:
        for key in [k for k in sys.modules if k == "taskprio" or k.startswith("taskprio.")]:
            del sys.modules[key]
        sys.modules.update(saved)
    if failures:
        pytest.fail("modules that do not import first:\n" + "\n".join(failures))


_HEAVY = ("gtsam", "ompl", "small_gicp", "scipy.ndimage")


def test_navigation_exports_every_name_lazily() -> None:
    """``from taskprio.navigation import X`` works for every exported name, and an unknown
    name is an AttributeError naming it."""
    import taskprio.navigation as nav

    for name in nav.__all__:
        value = getattr(nav, name)
        assert getattr(importlib.import_module(value.__module__), name) is value
    with pytest.raises(AttributeError, match="no_such_name"):
        nav.no_such_name  # noqa: B018
    assert nav.footprint is importlib.import_module("taskprio.navigation.footprint")


def test_kinematic_mission_g_does_not_load_the_mapping_libraries(tmp_path) -> None:
    """A fresh process importing ``taskprio.missions`` and running mission G in the
    kinematic simulator never imports gtsam, OMPL, small-gicp or scipy.ndimage (G neither
    maps nor plans: they only cost start-up time)."""

    code = (
        "import json, sys\n"
        "import taskprio.missions as m\n"
        f"after_import = [n for n in {_HEAVY!r} if n in sys.modules]\n"
        "r = m.run_mission(m.load_scenario(mission='G'), sim='kinematic', out_dir=sys.argv[1],"
        " quiet=True, make_plots=False)\n"
        f"print(json.dumps([after_import, [n for n in {_HEAVY!r} if n in sys.modules],"
        " r.summary['success']]))\n"
    )
    out = subprocess.run([sys.executable, "-c", code, str(tmp_path)], capture_output=True,
                         text=True, check=True, timeout=300)

    after_import, after_run, success = json.loads(out.stdout.strip().splitlines()[-1])
    assert after_import == []
    assert after_run == []
    assert success
