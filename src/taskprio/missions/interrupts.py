"""Stop requests by signal (Ctrl-C = SIGINT, SIGTERM from ``kill``, ``timeout``, systemd or a
container stop) that never leave a half-written log or summary.

While a mission runs, :func:`interrupt_guard` replaces the handlers of SIGINT and SIGTERM:

* the first signal is only *recorded*; the mission loop looks at it once per tick
  (:meth:`InterruptGuard.check`), at a point where nothing is half-done, halts the robot
  and ends the run with a complete log and summary (``failure_reason`` names the signal);
* further signals while the run is finishing are ignored with a one-line note on stderr,
  so a second Ctrl-C in quick succession cannot cut the log or the summary short;
* only if the first signal has not been acted on for :data:`FORCE_AFTER_S` seconds (the
  loop is stuck in a long call) does another one raise :class:`Interrupted` at once.

:class:`Interrupted` is a :class:`KeyboardInterrupt`, so code that catches Ctrl-C keeps
working; its :attr:`~Interrupted.exit_status` is ``128 + signal number`` (130 for SIGINT,
143 for SIGTERM), the shell convention, which ``taskprio mission`` exits with. Outside the
main thread (where Python cannot install handlers) the guard does nothing.
"""

from __future__ import annotations

import contextlib
import os
import signal
import threading
import time
from collections.abc import Iterator
from types import FrameType

__all__ = ["FORCE_AFTER_S", "InterruptGuard", "Interrupted", "interrupt_guard"]

#: Seconds after which a repeated signal forces an immediate stop of a stuck run.
FORCE_AFTER_S = 3.0

_SIGNALS = (signal.SIGINT, signal.SIGTERM)


class Interrupted(KeyboardInterrupt):
    """The run was stopped by a signal.

    Attributes:
        signum: the signal number.
        run_dir: the run folder, once known (set by ``run_mission``).
        summary_written: whether ``summary.json`` was written (complete) before re-raising.
    """

    def __init__(self, signum: int) -> None:
        super().__init__(signal.Signals(signum).name)
        self.signum = signum
        self.run_dir: object = None
        self.summary_written = False

    @property
    def signal_name(self) -> str:
        """``"SIGINT"`` or ``"SIGTERM"``."""
        return signal.Signals(self.signum).name

    @property
    def exit_status(self) -> int:
        """``128 + signum``: 130 for SIGINT, 143 for SIGTERM."""
        return 128 + self.signum

    @property
    def reason(self) -> str:
        """The failure reason a summary gives."""
        if self.signum == signal.SIGINT:
            return "interrupted by the user (Ctrl-C, SIGINT)"
        return f"stopped by {self.signal_name}"


class InterruptGuard:
    """Records SIGINT / SIGTERM and turns them into :class:`Interrupted` at safe points."""

    def __init__(self) -> None:
        self.signum: int | None = None
        self.raised = False
        self.finishing = False
        self.ignored = 0
        self._first_at = 0.0
        self._previous: dict[int, object] = {}

    @property
    def pending(self) -> bool:
        """A signal arrived and has not been acted on yet."""
        return self.signum is not None and not self.raised

    def check(self) -> None:
        """Raise :class:`Interrupted` if a signal arrived (call at a safe point)."""
        if self.signum is not None and not self.raised and not self.finishing:
            self.raised = True
            raise Interrupted(self.signum)

    def _handle(self, signum: int, frame: FrameType | None) -> None:
        if self.signum is None:
            self.signum = signum
            self._first_at = time.monotonic()
            return
        if (not self.raised and not self.finishing
                and time.monotonic() - self._first_at >= FORCE_AFTER_S):
            self.raised = True  # the loop is stuck: stop now
            raise Interrupted(self.signum)
        self.ignored += 1
        if self.ignored == 1:
            with contextlib.suppress(OSError):
                os.write(2, b"taskprio: stopping; finishing the log and summary, "
                            b"please wait\n")

    def install(self) -> bool:
        """Install the handlers (main thread only); returns whether they were installed."""
        if threading.current_thread() is not threading.main_thread():
            return False
        for sig in _SIGNALS:
            self._previous[sig] = signal.signal(sig, self._handle)
        return True

    def uninstall(self, ignore: bool = False) -> None:
        """Restore the handlers that were there before (or ignore the signals from now on:
        for a process that is about to exit)."""
        for sig, handler in self._previous.items():
            signal.signal(sig, signal.SIG_IGN if ignore else handler)  # type: ignore[arg-type]
        self._previous.clear()


_active: InterruptGuard | None = None


@contextlib.contextmanager
def interrupt_guard(ignore_after: bool = False) -> Iterator[InterruptGuard]:
    """The active guard, or a new one installed for the duration of the block.

    Args:
        ignore_after: when the block ends, ignore SIGINT and SIGTERM instead of restoring
            the previous handlers (for a program that exits right after).
    """
    global _active
    if _active is not None:
        yield _active
        return
    guard = InterruptGuard()
    installed = guard.install()
    if installed:
        _active = guard
    try:
        yield guard
    finally:
        if installed:
            _active = None
            guard.uninstall(ignore=ignore_after)
