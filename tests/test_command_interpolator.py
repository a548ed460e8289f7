"""The cubic interpolation and the joint safety limiter (SPEC section 4), as pure functions."""

import numpy as np

from airhockey.systems.command_interpolator import apply_safety_limiter, hermite_basis


def test_hermite_basis_reproduces_a_cubic_and_its_derivative():
    T, steps = 0.02, 20
    B, dB, ddB = hermite_basis(steps)
    c = np.array([0.3, -1.0, 2.0, 5.0])  # q(t) = c0 + c1 t + c2 t^2 + c3 t^3

    def q(t):
        return c[0] + c[1] * t + c[2] * t * t + c[3] * t**3

    def dq(t):
        return c[1] + 2 * c[2] * t + 3 * c[3] * t * t

    coeffs = np.array([q(0), T * dq(0), q(T), T * dq(T)])
    t = np.arange(steps + 1) * T / steps
    assert np.allclose(B @ coeffs, q(t))
    assert np.allclose(dB @ coeffs / T, dq(t))
    assert np.allclose(ddB @ coeffs / T**2, 2 * c[2] + 6 * c[3] * t)


def test_limiter_never_crosses_a_limit_and_slows_down_geometrically():
    q_min, q_max, v_max = np.array([-1.0]), np.array([1.0]), np.array([2.0])
    dt, k = 0.001, 20.0
    q_prev = np.array([0.9])
    q = np.linspace(0.9, 1.5, 21)[:, None]  # commanded straight through the limit
    v = np.full((21, 1), 30.0)
    q_out, v_out = apply_safety_limiter(q, v, q_prev, q_min, q_max, v_max, k, dt)
    assert np.all(q_out <= q_max)
    assert np.all(np.diff(q_out[:, 0]) >= 0)
    gaps = q_max - q_out[:, 0]
    # Each step closes at most k dt of the remaining gap, and at most v_max dt.
    assert np.all(gaps[1:] >= (1 - k * dt) * gaps[:-1] - 1e-15)
    assert np.all(np.diff(q_out[:, 0]) <= v_max * dt + 1e-15)
    assert np.all(v_out <= np.clip(-k * (q_out - q_max), -v_max, v_max) + 1e-12)


def test_limiter_leaves_a_safe_window_untouched():
    q_min, q_max, v_max = -np.ones(2), np.ones(2), np.full(2, 2.0)
    q = np.stack([np.linspace(0.0, 0.02, 21), np.linspace(0.1, 0.08, 21)], axis=1)
    v = np.ones((21, 2))
    q_out, v_out = apply_safety_limiter(q, v, q[0], q_min, q_max, v_max, 20.0, 0.001)
    assert np.array_equal(q_out, q) and np.array_equal(v_out, v)
