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


@pytest.mark.parametrize("case", ["end wall, head-on", "long rim, 30 deg", "corner, diagonal"])
def test_a_puck_pressed_into_a_rim_by_a_mallet_stays_slow_and_on_the_table(case):
    """A mallet (kinematic: it goes where the arm takes it) that keeps pushing a puck into a rim
    squeezes it. The puck may slide out along the rim but not rebound between the two: applied one
    after the other, the two laws sent such a puck off at 30-58 m/s (the prepare's end-wall push).
    The world's law (PuckImpacts.resolve) stepped at 1 ms with the mallet advancing 0.2 m/s into
    the puck for 0.25 s (5 cm past touching); the old law, in the same loop: 36.8, 1.18 and
    34.3 m/s."""
    from airhockey.diagrams.scenario import load_scenario
    from airhockey.diagrams.world import MakeWorld

    world = MakeWorld(load_scenario("iiwa"))
    impacts = world.puck_impacts
    mallet = impacts._mallets[0]
    contact = R + mallet.radius
    params = np.array([0.77, 0.85, 0.3, 0.45, 0.005, 2e-6])
    puck, heading = {"end wall, head-on": ((-L + R, -0.2), 180.0),
                     "long rim, 30 deg": ((-0.5, -W + R), -60.0),
                     "corner, diagonal": ((-L + R, -W + R), -135.0)}[case]
    a = math.radians(heading)
    push = np.array([math.cos(a), math.sin(a)])  # the mallet's motion, into the rim(s)
    p = np.array(puck, float)
    p_m = p - contact * push
    v_m = 0.2 * push
    state = np.array([p[0], p[1], 0.0, 0.0, 0.0, 0.0])
    dt, hits, top = 0.001, 0, 0.0
    for _ in range(250):
        v, w, hit = impacts.resolve(state, [(mallet, p_m, v_m)], params)
        hits += hit
        state[0:2] += dt * v
        state[3:5], state[5] = v, w
        p_m = p_m + dt * v_m
        top = max(top, float(np.hypot(*v)))
        assert abs(state[1]) <= W - R + 1e-6 and abs(state[0]) <= L - R + 1e-6, (case, state)
    assert hits > 0
    if case == "long rim, 30 deg":
        # it slides out along the rim at the least speed that keeps it clear of the mallet:
        # 0.2 m/s along the line of centres, 60 deg off the rim: 0.2 / cos(60 deg) = 0.4 m/s
        assert abs(top - 0.4) <= 0.02 and abs(state[3] - 0.4) <= 0.02, (case, top, state)
        assert state[0] - puck[0] >= 0.09
    else:  # head-on or in a corner it has nowhere to go
        assert top <= 0.05, (case, top)
