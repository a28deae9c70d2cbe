"""Realistic wheel-odometry error for the simulators: the encoders a robot reports.

Dead reckoning computes the base motion from the wheel angles with the *nominal* wheel
radius and track (:mod:`taskprio.robots.params`). On a real robot those are never exact,
and encoders have quantisation and slip noise, so odometry drifts. :class:`EncoderModel`
reproduces this for a simulated robot whose physics uses the nominal geometry: it turns
the true wheel angle increments into *reported* ones such that dead reckoning with the
nominal values computes exactly the motion that odometry with

* wheel radii ``(1 + e_left, 1 + e_right)`` times the true ones
  (``World.wheel_radius_error = (e_left, e_right)``), and
* a track ``1 + e_track`` times the true one (``World.wheel_track_error``)

would compute, plus a random walk on each wheel of ``World.encoder_noise`` rad per
square-root radian turned (so the noise does not depend on how often the encoders are
read), drawn from a stream seeded by ``World.seed``.

A positive radius error makes odometry overestimate distances; a positive track error makes
it underestimate turns. With every error zero the reported angles are the true ones.
"""

from __future__ import annotations

import numpy as np

from taskprio.sim.world import World

__all__ = ["EncoderModel"]


class EncoderModel:
    """Reported wheel angles ``[left, right]`` (rad) from true ones (see the module).

    Args:
        world: supplies ``wheel_radius_error``, ``wheel_track_error``, ``encoder_noise``
            and ``seed``.
        stream: index of the random stream spawned from ``world.seed`` (so the encoder
            noise is independent of the simulator's other noise).
    """

    def __init__(self, world: World, stream: int = 7) -> None:
        e_l, e_r = world.wheel_radius_error
        e_t = world.wheel_track_error
        self.enabled = bool(e_l or e_r or e_t or world.encoder_noise)
        self._scale = np.array([1.0 + e_l, 1.0 + e_r])
        self._track = 1.0 + e_t
        self._noise = float(world.encoder_noise)
        seq = np.random.SeedSequence([int(world.seed), int(stream)])
        self._rng = np.random.default_rng(seq)
        self._last_true: np.ndarray | None = None
        self._reported = np.zeros(2)

    def _map(self, d_true: np.ndarray) -> np.ndarray:
        a = self._scale * d_true
        s, d = a[0] + a[1], (a[1] - a[0]) / self._track
        return np.array([0.5 * (s - d), 0.5 * (s + d)])

    def advance(self, true_angles: np.ndarray) -> None:
        """Account for the wheels having turned to ``true_angles`` (call once after every
        simulation step, so the noise does not depend on how often anyone reads)."""
        true_angles = np.asarray(true_angles, dtype=float)
        if self._last_true is None or not self.enabled:
            self._last_true = true_angles.copy()
            self._reported = true_angles.copy()
            return
        d_true = true_angles - self._last_true
        self._last_true = true_angles.copy()
        d_rep = self._map(d_true)
        if self._noise > 0:
            d_rep = d_rep + self._noise * np.sqrt(np.abs(d_true)) * self._rng.standard_normal(2)
        self._reported = self._reported + d_rep

    def positions(self) -> np.ndarray:
        """Reported wheel angles ``[left, right]`` after the last :meth:`advance`, rad."""
        return self._reported.copy()

    def velocities(self, true_rates: np.ndarray) -> np.ndarray:
        """Reported wheel rates (the systematic error only), rad/s."""
        rates = np.asarray(true_rates, dtype=float)
        return self._map(rates) if self.enabled else rates.copy()

