"""The safety watchdog of :class:`~taskprio.ros.RosRobot` (pure Python, no ROS).

It zeroes the wheel and arm velocities when

* the joint states are older than ``state_timeout`` (the robot, its driver or the network
  stopped): until fresh joint states arrive, every command is replaced by zeros;
* no command came for one control period plus ``margin`` while the last command was
  moving the robot (the control loop stalled): zeros are sent once, the next command
  resumes. This is measured on the control loop's own clock (``period_clock``: ROS time,
  i.e. simulated time under ``/use_sim_time``), so a simulator that pauses does not count
  as a late controller.

The joint-state age is measured on the monotonic wall clock, in a thread of its own, so
neither a stalled control loop nor a stopped ``/clock`` can disarm it. Shutdown paths (Ctrl-C,
SIGTERM, an exception, node shutdown) call :meth:`Watchdog.stop_robot` directly.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable
from dataclasses import dataclass

__all__ = ["Watchdog", "WatchdogEvent"]


@dataclass(frozen=True)
class WatchdogEvent:
    """One time the watchdog stopped the robot: ``wall`` (monotonic s) and why."""

    wall: float
    reason: str


class Watchdog:
    """Decides when the robot must be stopped; ``send_zero`` does the stopping.

    Args:
        send_zero: publishes zero wheel and arm velocities (called with the command lock
            held, so it never interleaves with a command).
        state_timeout: largest age of the joint states, s.
        period: the control period, s (updated by :meth:`set_period`).
        margin: how late a command may be beyond one period, s.
        on_event: called with each :class:`WatchdogEvent` (for logging).
        clock: monotonic clock (replaceable for tests).
        period_clock: the control loop's clock for the missed-period check (default
            ``clock``).
        check_interval: how often the thread checks, s.
    """

    def __init__(
        self,
        send_zero: Callable[[], None],
        state_timeout: float = 0.2,
        period: float = 0.02,
        margin: float = 0.05,
        on_event: Callable[[WatchdogEvent], None] | None = None,
        clock: Callable[[], float] = time.monotonic,
        check_interval: float = 0.005,
        period_clock: Callable[[], float] | None = None,
    ) -> None:
        for name, v in (("state_timeout", state_timeout), ("period", period),
                        ("margin", margin), ("check_interval", check_interval)):
            if not v > 0:
                raise ValueError(f"watchdog {name} must be > 0 s, got {v!r}")
        self._send_zero = send_zero
        self.state_timeout = float(state_timeout)
        self.period = float(period)
        self.margin = float(margin)
        self.on_event = on_event
        self.clock = clock
        self.period_clock = period_clock or clock
        self.check_interval = float(check_interval)
        #: The lock every command publication holds (the robot's and the watchdog's).
        self.lock = threading.RLock()
        self.events: list[WatchdogEvent] = []
        self._last_state: float | None = None
        self._last_command: float | None = None
        self._moving = False
        self._stale = False
        self._stalled = False
        self._thread: threading.Thread | None = None
        self._stop = threading.Event()

    # ----------------------------------------------------------------- inputs
    def set_period(self, period: float) -> None:
        """The control loop's period, s."""
        if period > 0:
            self.period = float(period)

    def state_received(self, at: float | None = None) -> None:
        """Fresh joint states arrived (called from the subscriber); ``at``: when the oldest
        part of the state arrived (monotonic s), default now."""
        self._last_state = self.clock() if at is None else float(at)

    def state_age(self) -> float:
        """Seconds since the last joint states (``inf`` before the first)."""
        return float("inf") if self._last_state is None else self.clock() - self._last_state

    def state_fresh(self) -> bool:
        """Whether commands may move the robot now (joint states are recent)."""
        return self.state_age() <= self.state_timeout

    def command_sent(self, moving: bool) -> None:
        """A command went out (call with :attr:`lock` held); ``moving``: not all zeros."""
        self._last_command = self.period_clock()
        self._moving = bool(moving)
        self._stalled = False

    # ----------------------------------------------------------------- decisions
    def check(self) -> WatchdogEvent | None:
        """One check: stop the robot if needed; returns the event when it did."""
        with self.lock:
            now = self.clock()
            now_period = self.period_clock()
            event = None
            if not self.state_fresh():
                if not self._stale:
                    self._stale = True
                    age = self.state_age()
                    what = "no joint states yet" if age == float("inf") else \
                        f"joint states are {age * 1000:.0f} ms old"
                    event = WatchdogEvent(now, f"{what} (limit {self.state_timeout * 1000:.0f}"
                                          " ms): wheels and arm stopped")
                    self._zero()
            else:
                self._stale = False
            if (event is None and self._moving and not self._stalled
                    and self._last_command is not None
                    and now_period - self._last_command > self.period + self.margin):
                self._stalled = True
                late = (now_period - self._last_command) * 1000
                event = WatchdogEvent(now, f"no command for {late:.0f} ms (period "
                                      f"{self.period * 1000:.0f} ms + margin "
                                      f"{self.margin * 1000:.0f} ms): wheels and arm stopped")
                self._zero()
        if event is not None:
            self.events.append(event)
            if self.on_event is not None:
                self.on_event(event)
        return event

    def stop_robot(self, reason: str) -> None:
        """Zero the velocities now (shutdown paths), recording ``reason``."""
        with self.lock:
            self._zero()
        event = WatchdogEvent(self.clock(), reason)
        self.events.append(event)
        if self.on_event is not None:
            self.on_event(event)

    def _zero(self) -> None:
        self._send_zero()
        self._moving = False

    # ----------------------------------------------------------------- thread
    def start(self) -> None:
        """Check every ``check_interval`` in a daemon thread until :meth:`stop`."""
        if self._thread is not None:
            return
        self._stop.clear()
        self._thread = threading.Thread(target=self._run, name="taskprio-watchdog",
                                        daemon=True)
        self._thread.start()

    def stop(self) -> None:
        """End the thread (does not send anything)."""
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout=1.0)
            self._thread = None

    def _run(self) -> None:
        while not self._stop.wait(self.check_interval):
            try:
                self.check()
            except Exception:
                continue
