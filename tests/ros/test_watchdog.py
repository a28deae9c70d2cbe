"""The watchdog's decisions, on a fake clock (no ROS needed)."""

from __future__ import annotations

import time

import pytest

from taskprio.ros.watchdog import Watchdog


class Clock:
    def __init__(self) -> None:
        self.t = 100.0

    def __call__(self) -> float:
        return self.t


@pytest.fixture
def setup():
    clock, zeros = Clock(), []
    dog = Watchdog(lambda: zeros.append(clock.t), state_timeout=0.2, period=0.02, margin=0.05,
                   clock=clock)
    return dog, clock, zeros


def test_stale_joint_states_stop_the_robot_once_until_fresh(setup) -> None:
    dog, clock, zeros = setup
    dog.state_received()
    dog.command_sent(moving=True)
    for _ in range(9):  # 10 ms steps, commands keep coming, states fresh
        clock.t += 0.01
        dog.state_received()
        dog.command_sent(moving=True)
        assert dog.check() is None
    for _ in range(19):  # states stop; 0.19 s: still fine
        clock.t += 0.01
        dog.command_sent(moving=True)
        assert dog.check() is None and dog.state_fresh()
    clock.t += 0.02
    event = dog.check()
    assert event is not None and "joint states are 210 ms old" in event.reason
    assert zeros == [clock.t] and not dog.state_fresh()
    clock.t += 0.01
    assert dog.check() is None and len(zeros) == 1  # once per stale period
    dog.state_received()
    assert dog.check() is None and dog.state_fresh()


def test_missed_control_period_stops_a_moving_robot(setup) -> None:
    dog, clock, zeros = setup
    dog.state_received()
    dog.command_sent(moving=True)
    clock.t += 0.069
    dog.state_received()
    assert dog.check() is None
    clock.t += 0.002
    dog.state_received()
    event = dog.check()
    assert event is not None and "no command for 71 ms" in event.reason and len(zeros) == 1
    clock.t += 0.05
    dog.state_received()
    assert dog.check() is None and len(zeros) == 1  # not again until the next command
    dog.command_sent(moving=True)
    assert dog.check() is None


def test_a_stopped_robot_needs_no_commands(setup) -> None:
    dog, clock, zeros = setup
    dog.state_received()
    dog.command_sent(moving=False)
    clock.t += 0.15
    dog.state_received()
    assert dog.check() is None and zeros == []


def test_period_follows_the_control_loop(setup) -> None:
    dog, clock, _ = setup
    dog.set_period(0.1)
    dog.state_received()
    dog.command_sent(moving=True)
    clock.t += 0.14
    dog.state_received()
    assert dog.check() is None
    clock.t += 0.02
    dog.state_received()
    assert dog.check() is not None


def test_thread_stops_the_robot_in_real_time() -> None:
    zeros = []
    dog = Watchdog(lambda: zeros.append(time.monotonic()), state_timeout=0.05)
    dog.state_received()
    t0 = time.monotonic()
    dog.start()
    try:
        deadline = t0 + 2.0
        while not zeros and time.monotonic() < deadline:
            time.sleep(0.005)
    finally:
        dog.stop()
    assert zeros and 0.05 <= zeros[0] - t0 < 1.0


def test_bad_settings() -> None:
    with pytest.raises(ValueError, match="state_timeout must be > 0"):
        Watchdog(lambda: None, state_timeout=0.0)
