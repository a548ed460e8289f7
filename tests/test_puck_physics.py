"""The puck's impact law and free sliding, measured in the running world (SPEC section 2)."""

import math

import numpy as np
import pytest

from conftest import make_sim, place_puck, record_puck_ms

R = 0.03165
W, L, G = 0.519, 0.974, 0.125


@pytest.fixture(scope="module")
def sim():
    # One planar arm at the home end; its mallet sits near x = -0.86, far from these shots.
    return make_sim("planar")


def first_reversal(states, axis):
    """Velocity along ``axis`` just before and just after its first sign change (1 ms samples)."""
    v = states[:, 3 + axis]
    k = int(np.argmax(np.sign(v[1:]) != np.sign(v[:-1])))
    assert np.sign(v[k + 1]) != np.sign(v[k]), "no bounce recorded"
    return states[k], states[k + 1]


@pytest.mark.parametrize("speed", [0.5, 1.0, 2.0, 4.0, 5.0])
def test_normal_rim_bounce_follows_configured_restitution(sim, speed):
    for phase in range(4):  # different impact phases within the 1 ms step
        place_puck(sim, 0.4, 0.0 + phase * 0.00031, vy=speed)
        _, states = record_puck_ms(sim, 0.2 + 0.6 / speed)
        before, after = first_reversal(states, axis=1)
        e = -after[4] / before[4]
        assert abs(e - 0.77) <= 0.02, (speed, phase, e)
        assert abs(after[3]) < 1e-9  # no tangential velocity appears


def test_restitution_is_a_parameter():
    sim = make_sim("planar", "puck: {rim_restitution: 0.6}")
    place_puck(sim, 0.4, 0.0, vy=2.0)
    _, states = record_puck_ms(sim, 0.5)
    before, after = first_reversal(states, axis=1)
    assert abs(-after[4] / before[4] - 0.6) <= 0.02


def test_oblique_bounce_follows_tangential_law(sim):
    speed = 2.0
    place_puck(sim, 0.0, 0.0, vx=speed / math.sqrt(2), vy=speed / math.sqrt(2))
    _, states = record_puck_ms(sim, 0.5)
    before, after = first_reversal(states, axis=1)
    assert abs(-after[4] / before[4] - 0.77) <= 0.02
    assert abs(after[3] / before[3] - 0.85) <= 0.02
    # Rolling sense along the +y rim: the contact point (above the centre) is at rest when
    # v_x - omega r = 0, so a puck moving in +x spins counter-clockwise, with omega r = 0.3 v_t.
    assert abs(after[5] * R - 0.3 * before[3]) <= 0.02 * abs(before[3])


@pytest.mark.parametrize("heading_deg", [90, 60, 30, 12, 0, -20, -45, -80, -100, -150, 170, 178])
def test_no_tunnelling_at_10_m_s(sim, heading_deg):
    a = math.radians(heading_deg)
    place_puck(sim, 0.3, 0.1, vx=10 * math.cos(a), vy=10 * math.sin(a))
    _, states = record_puck_ms(sim, 0.6)
    posts = np.array([[L, G], [L, -G], [-L, G], [-L, -G]])
    for s in states:
        x, y = s[0], s[1]
        if abs(x) > L:  # in a goal: it must have gone through a mouth
            assert abs(y) < G, (heading_deg, s)
            break
        assert abs(y) + R - W <= 0.002, (heading_deg, s)
        if abs(y) >= G:
            assert abs(x) + R - L <= 0.002, (heading_deg, s)
        assert np.min(np.hypot(posts[:, 0] - x, posts[:, 1] - y)) >= R - 0.002, (heading_deg, s)


def test_free_slide_decays_exponentially(sim):
    v0 = 0.3
    place_puck(sim, -0.25, 0.0, vx=v0, yaw_rate=2.0)
    t0 = sim.time
    times, states = record_puck_ms(sim, 2.0)
    expected = v0 * np.exp(-0.5 * (times - t0))
    ratio = np.hypot(states[:, 3], states[:, 4]) / expected
    assert np.max(np.abs(ratio - 1)) < 0.01
    spin = states[:, 5] / (2.0 * np.exp(-0.4 * (times - t0)))
    assert np.max(np.abs(spin - 1)) < 0.01


def test_puck_physics_can_change_per_episode_in_the_context():
    sim = make_sim("planar")
    sim.world.SetPuckPhysics(sim.context, rim_restitution=0.65, linear_damping=0.0075)
    place_puck(sim, 0.0, 0.0, vy=1.0)
    t0 = sim.time
    times, states = record_puck_ms(sim, 0.8)
    # Damping 0.0075 N s/m on 10 g: speed decays as exp(-0.75 t), in the plant and in the law.
    k = 300
    before_bounce = states[:k][states[:k, 4] > 0]
    assert np.allclose(before_bounce[:, 4], np.exp(-0.75 * (times[:len(before_bounce)] - t0)), rtol=1e-3)
    before, after = first_reversal(states, axis=1)
    assert abs(-after[4] / before[4] - 0.65) <= 0.02
    with pytest.raises(ValueError, match="unknown puck physics parameter"):
        sim.world.SetPuckPhysics(sim.context, restitution=0.5)
