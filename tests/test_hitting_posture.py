"""The hitting-posture search shared by the baseline's SMASH and the skills' DiffIK."""

import numpy as np
import pytest

from airhockey.systems.hitting_posture import (
    PostureSearch,
    directional_manipulability,
    hitting_posture,
    posture_bounds,
    strike_speed_measure,
)
from airhockey.systems.robot_kinematics import RobotKinematics


@pytest.mark.parametrize("point,direction", [((0.95, 0.0), (1.0, 0.0)), ((0.8, 0.3), (0.94, -0.33))])
def test_the_search_keeps_the_hit_point_and_raises_the_strike_speed_measure(point, direction):
    k = RobotKinematics("iiwa")
    x_hit = np.array([*point, k.spec.ee_height])
    limits = 0.85 * k.v_max
    search = PostureSearch(iterations=6)
    q = k.spec.q_home.copy()
    for _ in range(5):
        _, q = hitting_posture(k, search, x_hit, lambda qq: strike_speed_measure(k, qq, direction, limits), q)
    assert np.linalg.norm(k.ee_position(q) - x_hit) < 2e-3
    # at the start posture moved onto the point by IK alone (no gradient), the measure is lower
    _, plain = hitting_posture(k, search, x_hit, lambda qq: 0.0, k.spec.q_home)
    assert strike_speed_measure(k, q, direction, limits) > 1.2 * strike_speed_measure(k, plain, direction, limits)
    lo, hi = posture_bounds(k, search.limit_fraction)
    assert np.all(q >= lo) and np.all(q <= hi)


def test_the_strike_speed_measure_is_the_joint_ellipsoid_s_reach_along_the_direction():
    """Checked against its definition: the largest ee speed along d with the height held and
    sum((dq / limits)^2) <= 1, found by sampling the joint ellipsoid's surface."""
    k = RobotKinematics("iiwa")
    q = k.spec.q_home
    d = np.array([0.6, 0.8])
    limits = 0.85 * k.v_max
    J = k.ee_jacobian(q)[:3]
    rng = np.random.default_rng(0)
    best = 0.0
    for _ in range(20000):
        u = rng.normal(size=7)
        u -= np.linalg.pinv(J[2:3] * limits) @ (J[2:3] * limits @ u)  # height held
        dq = limits * u / np.linalg.norm(u)
        v = J @ dq
        along = v[:2] @ d
        if np.linalg.norm(v[:2] - along * d) < 0.02 * abs(along):
            best = max(best, abs(along))
    assert best**2 <= strike_speed_measure(k, q, d, limits) * 1.001
    assert best**2 > 0.9 * strike_speed_measure(k, q, d, limits)


def test_the_directional_manipulability_is_the_squared_norm_of_d_transpose_j():
    k = RobotKinematics("iiwa")
    q = k.spec.q_home
    d = np.array([1.0, 0.0, 0.0])
    assert directional_manipulability(k, q, d) == pytest.approx(float(np.sum(k.ee_jacobian(q)[0] ** 2)))


def test_a_bad_search_is_rejected():
    with pytest.raises(ValueError, match="iterations"):
        PostureSearch(iterations=-1)
    with pytest.raises(ValueError, match="limit_fraction"):
        PostureSearch(limit_fraction=1.5)
