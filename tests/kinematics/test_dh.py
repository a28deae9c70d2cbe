"""The general DH chain and Algorithm 1, on chains with known answers."""

from __future__ import annotations

import math

import numpy as np
import pytest

from taskprio.kinematics.dh import DHChain, dh_transform

PLANAR = DHChain(d=(0.0, 0.0, 0.0), theta=(0.0, 0.0, 0.0), a=(0.5, 0.4, 0.3),
                 alpha=(0.0, 0.0, 0.0), revolute=(True, True, True))


def planar_jacobian(q, lengths=(0.5, 0.4, 0.3)):
    """Textbook Jacobian of a planar 3R arm: rows x, y and the rotation about z."""
    angles = np.cumsum(q)
    J = np.zeros((3, 3))
    for i in range(3):
        J[0, i] = -sum(lengths[k] * math.sin(angles[k]) for k in range(i, 3))
        J[1, i] = sum(lengths[k] * math.cos(angles[k]) for k in range(i, 3))
        J[2, i] = 1.0
    return J


def test_planar_3r_forward_kinematics():
    q = np.array([0.3, -0.7, 1.1])
    angles = np.cumsum(q)
    expected = [sum(ln * math.cos(a) for ln, a in zip((0.5, 0.4, 0.3), angles, strict=True)),
                sum(ln * math.sin(a) for ln, a in zip((0.5, 0.4, 0.3), angles, strict=True))]
    np.testing.assert_allclose(PLANAR.forward(q)[:2, 3], expected, atol=1e-12)


@pytest.mark.parametrize("seed", range(20))
def test_planar_3r_jacobian_matches_textbook(seed):
    q = np.random.default_rng(seed).uniform(-np.pi, np.pi, 3)
    J = PLANAR.jacobian(q)
    np.testing.assert_allclose(J[[0, 1, 5]], planar_jacobian(q), atol=1e-12)
    np.testing.assert_allclose(J[[2, 3, 4]], 0.0, atol=1e-12)


def test_prismatic_and_revolute_chain_matches_finite_differences():
    # A cylindrical robot (R-P-P with twists) to exercise prismatic columns.
    chain = DHChain(d=(0.2, 0.1, 0.0), theta=(0.0, math.pi / 2, 0.0), a=(0.0, 0.0, 0.1),
                    alpha=(0.0, -math.pi / 2, 0.3), revolute=(True, False, False))
    rng = np.random.default_rng(3)
    for _ in range(10):
        q = rng.uniform(-1, 1, 3)
        J = chain.jacobian(q)
        h = 1e-6
        for i in range(3):
            e = np.zeros(3)
            e[i] = h
            dp = (chain.forward(q + e)[:3, 3] - chain.forward(q - e)[:3, 3]) / (2 * h)
            np.testing.assert_allclose(J[:3, i], dp, atol=1e-8)
        assert np.allclose(J[3:, 1:], 0.0)  # prismatic joints do not rotate


def test_jacobian_at_a_given_point_and_base():
    base = np.eye(4)
    base[:3, 3] = [1.0, 2.0, 0.0]
    q = np.array([0.2, 0.4, -0.3])
    p = PLANAR.forward(q, base)[:3, 3]
    np.testing.assert_allclose(PLANAR.jacobian(q, base), PLANAR.jacobian(q, base, point=p))
    np.testing.assert_allclose(PLANAR.jacobian(q, base)[[0, 1, 5]], planar_jacobian(q),
                               atol=1e-12)


def test_dh_transform_is_rigid():
    T = dh_transform(0.3, 0.7, -0.2, 1.1)
    np.testing.assert_allclose(T[:3, :3] @ T[:3, :3].T, np.eye(3), atol=1e-12)


def test_bad_chains_and_inputs():
    with pytest.raises(ValueError, match="'a' has 2 entries"):
        DHChain(d=(0, 0, 0), theta=(0, 0, 0), a=(0, 0), alpha=(0, 0, 0), revolute=(True,) * 3)
    with pytest.raises(ValueError, match="finite"):
        DHChain(d=(math.nan,), theta=(0,), a=(0,), alpha=(0,), revolute=(True,))
    with pytest.raises(ValueError, match=r"joint values must have shape \(3,\)"):
        PLANAR.jacobian([0.1, 0.2])
