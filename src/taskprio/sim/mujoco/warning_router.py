"""MuJoCo's warnings go to the simulator that runs, not into ``MUJOCO_LOG.TXT``.

By default MuJoCo prints a warning (an unstable simulation, a too-small contact buffer...)
and appends it to ``MUJOCO_LOG.TXT`` in the current directory, wherever a run happens to
start. Importing :mod:`taskprio.sim.mujoco` installs :func:`route` as MuJoCo's warning
handler instead: each warning goes to every live :class:`~taskprio.sim.mujoco.MujocoSim`
(which keeps it until :meth:`~taskprio.sim.mujoco.MujocoSim.pop_warnings`; a mission run
writes it to its log on ``/taskprio/sim/warnings``), or, with no simulator alive, becomes
a Python :class:`RuntimeWarning`. No file is written.
"""

from __future__ import annotations

import threading
import warnings
import weakref
from typing import Protocol

import mujoco

__all__ = ["install", "route", "subscribe"]


class _Listener(Protocol):
    def _mujoco_warning(self, text: str) -> None: ...


_listeners: weakref.WeakSet[_Listener] = weakref.WeakSet()
_lock = threading.Lock()
_installed = False


def route(message: str) -> None:
    """MuJoCo's warning handler: hand ``message`` to the live simulators."""
    text = str(message).strip()
    try:
        listeners = list(_listeners)
        for listener in listeners:
            listener._mujoco_warning(text)
        if not listeners:
            warnings.warn(f"MuJoCo: {text}", RuntimeWarning, stacklevel=2)
    except Exception:  # never raise into MuJoCo's C code
        pass


def install() -> None:
    """Make :func:`route` MuJoCo's warning handler (once per process)."""
    global _installed
    with _lock:
        if not _installed:
            mujoco.set_mju_user_warning(route)
            _installed = True


def subscribe(listener: _Listener) -> None:
    """Deliver MuJoCo's warnings to ``listener`` while it lives (weakly referenced)."""
    install()
    _listeners.add(listener)
