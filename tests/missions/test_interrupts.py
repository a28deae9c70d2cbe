"""The signal guard: the first signal is acted on at a safe point, later ones are ignored
while the run finishes, a stuck run is stopped by a repeated signal."""

from __future__ import annotations

import os
import signal

import pytest

from taskprio.missions import interrupts
from taskprio.missions.interrupts import Interrupted, interrupt_guard


def _send(sig: int) -> None:
    os.kill(os.getpid(), sig)  # delivered to the main thread before the next bytecode


def test_first_signal_waits_for_a_safe_point():
    before = signal.getsignal(signal.SIGTERM)
    with interrupt_guard() as guard:
        _send(signal.SIGTERM)
        assert guard.pending  # recorded, nothing raised yet
        with pytest.raises(Interrupted) as info:
            guard.check()
        assert info.value.exit_status == 143 and info.value.signal_name == "SIGTERM"
        assert isinstance(info.value, KeyboardInterrupt)
        guard.check()  # acted on once only
    assert signal.getsignal(signal.SIGTERM) is before  # restored


def test_signals_while_finishing_are_ignored(capfd):
    with interrupt_guard() as guard:
        _send(signal.SIGINT)
        with pytest.raises(Interrupted) as info:
            guard.check()
        assert info.value.exit_status == 130
        guard.finishing = True
        _send(signal.SIGINT)
        _send(signal.SIGTERM)
        guard.check()
        assert guard.ignored == 2
    assert "finishing the log and summary" in capfd.readouterr().err


def test_a_repeated_signal_stops_a_stuck_run(monkeypatch):
    monkeypatch.setattr(interrupts, "FORCE_AFTER_S", 0.0)
    with interrupt_guard(), pytest.raises(Interrupted):
        _send(signal.SIGINT)  # recorded; the loop never reaches check()
        _send(signal.SIGINT)  # so the second one raises at once


def test_nested_guards_share_one_and_ignore_after():
    before = signal.getsignal(signal.SIGINT), signal.getsignal(signal.SIGTERM)
    with interrupt_guard(ignore_after=True) as outer:
        with interrupt_guard() as inner:
            assert inner is outer
        assert signal.getsignal(signal.SIGINT) == outer._handle
    assert signal.getsignal(signal.SIGINT) == signal.SIG_IGN
    signal.signal(signal.SIGINT, before[0])
    signal.signal(signal.SIGTERM, before[1])
