"""The compiled backend of :class:`~taskprio.priority.TaskPriority` (numba).

The controller runs here when every task of its hierarchy is a built-in one and its robot a
built-in model (``backend="auto"``, the default), or when asked (``backend="compiled"``).
:class:`TaskPriorityBatch` steps many independent robots in one call.

The kernels compile once (about 15 s of CPU for the single step, 20-25 s with the batch
kernels) and are cached on disk: in ``__pycache__`` beside the sources when the package
folder is writable, otherwise under the user's cache folder
(``$XDG_CACHE_HOME/taskprio/numba``, by default ``~/.cache/taskprio/numba``); set
``NUMBA_CACHE_DIR`` to choose another place. ``python -m taskprio.priority.compiled``
compiles ahead (``make setup`` does), and builds the single step as an extension module
too (:mod:`.aot`), which a new process loads without numba (``TASKPRIO_AOT=0``: use the
JIT kernel anyway). Batches above ``PARALLEL_MIN`` robots run on numba's
threads, with ``OMP_WAIT_POLICY=PASSIVE`` unless the environment sets it.
"""

from __future__ import annotations

import importlib.util
import os
import sys
import time
from collections.abc import Callable
from pathlib import Path
from types import ModuleType

from taskprio.priority.compiled.backend import CompiledStep, Unsupported, unsupported_reason
from taskprio.priority.compiled.batch import TaskPriorityBatch

__all__ = [
    "CompiledStep",
    "TaskPriorityBatch",
    "Unsupported",
    "available",
    "cache_dir",
    "load_kernels",
    "load_step",
    "unsupported_reason",
]

_HERE = Path(__file__).resolve().parent
_kernels: ModuleType | None = None
_step: Callable[..., int] | None = None


def available() -> bool:
    """Whether numba is installed (the compiled backend can run)."""
    return importlib.util.find_spec("numba") is not None


def _user_cache_dir() -> Path:
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return Path(base) / "taskprio" / "numba"


def cache_dir() -> Path:
    """Where the compiled kernels are cached."""
    chosen = os.environ.get("NUMBA_CACHE_DIR")
    if chosen:
        return Path(chosen)
    return _HERE / "__pycache__" if _writable(_HERE) else _user_cache_dir()


def _writable(folder: Path) -> bool:
    pycache = folder / "__pycache__"
    target = pycache if pycache.exists() else folder
    return os.access(target, os.W_OK)


def _configure_threads() -> None:
    """OpenMP threads that sleep when idle: the default spin-wait made each parallel batch
    step cost milliseconds on a busy machine (numba's OpenMP layer reads this when it
    starts; a value set by the user is kept)."""
    os.environ.setdefault("OMP_WAIT_POLICY", "PASSIVE")


def _configure_cache() -> None:
    """Point numba's cache at a writable folder when the package folder is not."""
    if os.environ.get("NUMBA_CACHE_DIR") or _writable(_HERE):
        return
    folder = _user_cache_dir()
    folder.mkdir(parents=True, exist_ok=True)
    os.environ["NUMBA_CACHE_DIR"] = str(folder)
    if "numba" in sys.modules:  # numba read its configuration already
        from numba.core import config

        config.CACHE_DIR = str(folder)


def _cached(kernel: str = "step_one") -> bool:
    """Whether ``kernel`` is compiled on disk for this Python (it may still be stale)."""
    tag = f"py{sys.version_info[0]}{sys.version_info[1]}"
    folder = cache_dir()
    if not folder.exists():
        return False
    return any(folder.rglob(f"kernels.{kernel}-*.{tag}*.nbi"))


def compile_note(kernel: str, what: str) -> bool:
    """Print the one-line note before ``kernel`` compiles (when it is not cached)."""
    if _cached(kernel):
        return False
    print(f"taskprio: compiling {what} once (about 5-20 s; cached in {cache_dir()})",
          file=sys.stderr, flush=True)
    return True


def load_kernels() -> ModuleType:
    """The kernels module, compiled (or loaded from the cache) on first use. A one-line note
    goes to stderr when they have to be compiled."""
    global _kernels
    if _kernels is None:
        if not available():
            raise ImportError("the compiled backend needs numba: pip install numba")
        _configure_cache()
        _configure_threads()
        note = compile_note("step_one", "the controller kernels")
        t0 = time.perf_counter()
        from taskprio.priority.compiled import kernels as module

        if note:
            print(f"taskprio: kernels compiled in {time.perf_counter() - t0:.1f} s",
                  file=sys.stderr, flush=True)
        _kernels = module
    return _kernels


def load_step() -> Callable[..., int]:
    """The single-step kernel ``step_one(q, zeta, buf)``: the one compiled ahead of time
    (:mod:`.aot`, built by ``python -m taskprio.priority.compiled``) when it is built for
    the current sources, which loads in about a millisecond without numba; otherwise the
    JIT kernel (:func:`load_kernels`). Both are the same code and give the same bits."""
    global _step
    if _step is None:
        from taskprio.priority.compiled import aot

        _step = aot.load(cache_dir()) or load_kernels().step_one
    return _step
