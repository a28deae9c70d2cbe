"""The single-step kernel compiled ahead of time into an extension module (numba's ``pycc``).

Loading the JIT kernels from numba's cache costs a new process about 0.3-0.5 s of CPU
(importing numba, then numba's typing and target contexts, which every cached function
needs), more than a whole kinematic mission G. The same ``step_one`` compiled ahead of time
is a plain extension module that imports in well under a millisecond without numba.

``python -m taskprio.priority.compiled`` (``make setup``) builds it beside the JIT cache.
Its file name carries a hash of the kernel sources, numba's version and the Python
version, so a module built from other sources is never loaded (the JIT kernels then run
until it is built again). :func:`load` wraps it in the type check that numba's dispatcher
does (the extension itself converts nothing: it must get a 1-D float64 ``q``).

``pycc`` has been "pending deprecation" since numba 0.57 (still there in 0.68); should a
numba come without it, the build says so and the JIT kernel serves, as it does without a C
compiler.
"""

from __future__ import annotations

import functools
import hashlib
import importlib.machinery
import importlib.util
import os
import platform
import sys
import tempfile
import warnings
from collections.abc import Callable
from pathlib import Path

import numpy as np

__all__ = ["build", "load", "module_path"]

_HERE = Path(__file__).resolve().parent
_SOURCES = ("kernels.py", "layout.py")
#: The exported signature: the JIT ``step_one``'s (q any layout; zeta and buf contiguous).
_SIGNATURE = "i8(f8[:], f8[::1], f8[::1])"
_FLOAT64 = np.dtype(np.float64)

StepKernel = Callable[[np.ndarray, np.ndarray, np.ndarray], int]


def _numba_version() -> str:
    from importlib.metadata import PackageNotFoundError, version

    try:
        return version("numba")
    except PackageNotFoundError:
        return "none"


@functools.lru_cache(maxsize=1)
def module_name() -> str:
    """``taskprio_step_<hash>``: the hash of the kernel sources, numba and Python."""
    digest = hashlib.sha256()
    for name in _SOURCES:
        digest.update((_HERE / name).read_bytes())
    digest.update(f"{_SIGNATURE} {_numba_version()} {sys.version} {platform.machine()}".encode())
    return f"taskprio_step_{digest.hexdigest()[:16]}"


def module_path(folder: Path) -> Path:
    """Where the module for the current sources lives in ``folder``."""
    return folder / (module_name() + importlib.machinery.EXTENSION_SUFFIXES[0])


def build(folder: Path) -> Path:
    """Compile ``step_one`` ahead of time into ``folder`` (about 15-30 s; needs a C
    compiler); returns the module's path. Older modules of other sources are removed."""
    with warnings.catch_warnings():  # pycc is "pending deprecation" since numba 0.57
        warnings.simplefilter("ignore", category=PendingDeprecationWarning)
        warnings.filterwarnings("ignore", message=".*pycc.*")
        from numba.pycc import CC

    from taskprio.priority.compiled import kernels

    folder.mkdir(parents=True, exist_ok=True)
    target = module_path(folder)
    with tempfile.TemporaryDirectory(dir=folder) as tmp:
        cc = CC(module_name())
        cc.output_dir = tmp
        cc.verbose = False
        cc.export("step_one", _SIGNATURE)(kernels.step_one.py_func)
        cc.compile()
        built = next(Path(tmp).glob(module_name() + "*"))
        os.replace(built, target)  # atomic: a process never loads half a file
    for old in folder.glob("taskprio_step_*"):
        if old != target and old.is_file():
            old.unlink(missing_ok=True)
    return target


def load(folder: Path) -> StepKernel | None:
    """The ahead-of-time ``step_one`` for the current sources, type-checked as numba's
    dispatcher checks it (``TypeError`` for a ``q`` that is not a 1-D float64 array), or
    ``None`` when no such module was built (or it cannot be loaded)."""
    if os.environ.get("TASKPRIO_AOT", "1") == "0":
        return None
    path = module_path(folder)
    if not path.is_file():
        return None
    try:
        spec = importlib.util.spec_from_file_location(module_name(), path)
        if spec is None or spec.loader is None:
            return None
        module = importlib.util.module_from_spec(spec)
        spec.loader.exec_module(module)
        raw = module.step_one
    except (ImportError, OSError, AttributeError):
        return None
    ndarray, float64 = np.ndarray, _FLOAT64

    def step_one(q: np.ndarray, zeta: np.ndarray, buf: np.ndarray) -> int:
        """``kernels.step_one`` compiled ahead of time (see the module docstring)."""
        if type(q) is not ndarray or q.dtype is not float64 or q.ndim != 1:
            raise TypeError(f"q must be a 1-D float64 array, got {type(q).__name__}")
        return raw(q, zeta, buf)

    step_one.aot = True  # type: ignore[attr-defined]
    return step_one
