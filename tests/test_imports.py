"""Every module of the package imports on its own, whatever is imported first (no cycles)."""

from __future__ import annotations

import importlib
import pkgutil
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
