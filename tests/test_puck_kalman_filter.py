"""PuckKalmanFilter: the bounce model, dropouts, outliers, and its accuracy in the noisy world."""

import numpy as np
import pytest

from airhockey.diagrams.harness.filter_evaluation import EvaluatePuckFilter
from airhockey.systems.puck_impacts import ImpactLaw
from airhockey.systems.puck_kalman_filter import STATE_SIZE, STATS_INDEX, KalmanConfig, PuckKalmanFilter

R = 0.03165
Y_LINE = 0.519 - R


@pytest.fixture(scope="module")
def kf():
    return PuckKalmanFilter(KalmanConfig(), num_joints=7, control_period=0.02)


def run(kf, z_sequence, state=None):
    s = np.zeros(STATE_SIZE) if state is None else state
    out = []
    for z in z_sequence:
        s = kf.step(s, np.asarray(z, float))
        out.append(s.copy())
    return out


def straight(p0, v, steps, T=0.02, rate=0.5):
    p, v = np.array(p0, float), np.array(v, float)
    zs = []
    for _ in range(steps):
        zs.append([p[0], p[1], 0.0])
        p = p + v * (1 - np.exp(-rate * T)) / rate
        v = v * np.exp(-rate * T)
    return zs


def test_tracks_a_clean_straight_line(kf):
    states = run(kf, straight([1.0, 0.0], [1.0, 0.2], 40))
    assert np.allclose(states[-1][2:4], np.array([1.0, 0.2]) * np.exp(-0.5 * 0.02 * 39), atol=0.01)


def test_prediction_reflects_off_a_rim_with_the_law(kf):
    x = np.array([1.2, Y_LINE - 0.01, 0.5, 2.0, 0.5])  # 1 cm from the +y rim line, 4 cm of travel
    x_new, _, bounced = kf.predict(x, np.eye(5) * 1e-6)
    assert bounced
    assert x_new[1] < Y_LINE  # back inside
    decay = np.exp(-0.5 * 0.02)
    v_free = 2.0 * decay
    law = ImpactLaw()  # the filter's default law, the world's
    assert x_new[3] == pytest.approx(-law.rim_e(np.hypot(0.5 * decay, v_free)) * v_free)
    assert x_new[2] == pytest.approx(0.85 * 0.5 * decay)  # no spin: the spinless ratio


def test_prediction_reads_the_spin_at_a_bounce(kf):
    """The law's tangential impulse acts on the contact point's slip v_t - omega r: a puck
    spinning in the rolling sense keeps more of its v_t, as in the world."""
    x = np.array([1.2, Y_LINE - 0.01, 0.5, 2.0, 0.5])
    decay = np.exp(-0.5 * 0.02)
    for spin in (-10.0, 10.0):
        x_new, _, _ = kf.predict(x, np.eye(5) * 1e-6, spin=spin)
        _, v_t, _ = ImpactLaw().rim_bounce(-2.0 * decay, 0.5 * decay, spin, 0.03165)
        assert x_new[2] == pytest.approx(v_t)


def test_no_reflection_through_the_goal_mouth(kf):
    x = np.array([2.484 - R - 0.005, 0.0, 1.0, 0.0, 0.5])  # heading into the away goal
    _, _, bounced = kf.predict(x, np.eye(5) * 1e-6)
    assert not bounced


def test_a_puck_entering_the_goal_clear_of_the_posts_is_not_reflected(kf):
    """Whether the end rim applies is decided where the path crosses the end line: a puck that
    crosses inside the mouth (clear of the post) and ends the step in the goal is not reflected,
    and a puck already past the line never bounces back off it."""
    G = 0.125
    line = 2.484 - R
    x = np.array([line - 0.02, G - R - 0.02, 2.0, 0.3, 0.5])
    x_new, _, bounced = kf.predict(x, np.eye(5) * 1e-6)
    assert x_new[0] > line and not bounced and x_new[2] > 0
    # Already inside the goal.
    x = np.array([line + 0.01, G - R - 0.02, 2.0, 0.1, 0.5])
    _, _, bounced = kf.predict(x, np.eye(5) * 1e-6)
    assert not bounced
    # Crossing the end line beside the goal is still a rim bounce.
    x = np.array([line - 0.02, G + 0.02, 2.0, 0.0, 0.5])
    _, _, bounced = kf.predict(x, np.eye(5) * 1e-6)
    assert bounced


@pytest.mark.parametrize(
    "velocity, normal",
    [
        ((2.5, 0.0), (-0.995, -0.1)),  # nearly head-on at the post
        ((1.5, 1.5), (-0.6, -0.8)),  # entering the mouth, drifting into the post from inside
        ((1.0, 2.0), (-0.3, -0.954)),  # steeply across the mouth
        ((2.0, 0.6), (0.2, -0.98)),  # a graze, already past the goal line
    ],
)
def test_a_goal_post_deflects_the_prediction_as_the_world_does(kf, velocity, normal):
    """The filter's one-step prediction from the exact state matches the world's simulated step
    (1 kHz, the impact law of SPEC section 2) when the puck meets a goal post. ``normal``: from the
    post (T: x 0.974, y 0.125) to the puck's centre at the contact."""
    from airhockey.diagrams.scenario import load_scenario
    from airhockey.diagrams.world import MakeWorld, WorldSimulation

    world = MakeWorld(load_scenario("iiwa"))
    sim = WorldSimulation(world, seed=0)
    frame = world.robot("home").frame
    T = world.control_period
    # Start so that the straight path touches the post 63 % into the step (mid-tick: the world tests
    # for impacts at each 1 ms tick).
    contact = np.array([0.974, 0.125]) + R * np.array(normal) / np.linalg.norm(normal)
    p0 = contact - np.array(velocity) * 0.63 * T
    state = [p0[0], p0[1], 0.0, velocity[0], velocity[1], 0.0]
    world.SetPuckState(sim.context, state)
    x0 = frame.puck_to_robot(np.array(state))
    sim.step()
    truth = frame.puck_to_robot(world.puck_state(sim.context))
    assert np.dot(truth[3:5], x0[3:5]) < 0.9 * np.dot(x0[3:5], x0[3:5])  # the world's puck met the post
    rate = 0.005 / 0.010  # the puck's linear damping over its mass (SPEC section 2)
    x_pred, _, bounced = kf.predict(np.array([x0[0], x0[1], x0[3], x0[4], rate]), np.eye(5) * 1e-8)
    assert bounced
    assert np.linalg.norm(x_pred[:2] - truth[:2]) < 0.002
    # The world tests for impacts at each 1 ms tick, so on a graze its contact normal depends on
    # the tick phase: hence the looser velocity bound.
    assert np.linalg.norm(x_pred[2:4] - truth[3:5]) < 0.08


def test_held_measurements_are_coasted(kf):
    zs = straight([1.0, 0.0], [1.0, 0.0], 20)
    states = run(kf, zs + [zs[-1]] * 5)
    stats_coasted = states[-1][STATS_INDEX["coasted"]]
    assert stats_coasted == 5
    # While coasting the estimate keeps moving with the velocity.
    assert states[-1][0] > states[-6][0] + 4 * 0.02 * 0.9


def test_a_single_outlier_is_rejected(kf):
    zs = straight([1.0, 0.0], [1.0, 0.0], 20)
    states = run(kf, zs)
    bad = list(zs[-1])
    bad[1] += 0.2
    after = kf.step(states[-1], np.array(bad))
    assert after[STATS_INDEX["rejections"]] == states[-1][STATS_INDEX["rejections"]] + 1  # one rejection counted
    assert abs(after[1]) < 0.01  # the estimate ignored it


def test_consecutive_rejections_restart_on_the_data(kf):
    zs = straight([1.0, 0.0], [1.0, 0.0], 20)
    states = run(kf, zs)
    jumped = [[z[0] + 0.3, z[1] + 0.3, 0.0] for z in straight([1.5, 0.0], [1.0, 0.0], 3)]
    after = run(kf, jumped, state=states[-1])
    assert np.allclose(after[-1][0:2], jumped[-1][:2], atol=0.01)


@pytest.mark.slow
def test_accuracy_over_200_noisy_serves():
    errors = EvaluatePuckFilter(episodes=200)
    assert errors.bounces >= 150
    # Far better than the raw signal.
    assert errors.velocity_rms < errors.finite_difference_velocity_rms / 5
    # Position: under 3 mm RMS per axis (measured 2.55 mm; 3.60 mm as the norm's RMS, SPEC noise
    # 5 mm per axis; the first steps of each serve and the tracking dropouts hold most of it).
    assert errors.position_rms_per_axis < 0.003
    assert errors.position_rms < 0.0039
    # Velocity: under 0.1 m/s (measured 0.080; without the split bounce hypotheses, the yaw's
    # spin evidence and the post model, 0.112).
    assert errors.velocity_rms < 0.1
    assert errors.velocity_rms_steady < 0.065
    # Recovered from a bounce within 3 steps: no worse than twice the steady error.
    assert errors.velocity_rms_after_bounce[3] <= 2 * errors.velocity_rms_steady


def test_filter_restarts_on_a_serve():
    from airhockey.diagrams.agent_chain import MakeNoisyWorld
    from airhockey.diagrams.scenario import load_scenario
    from airhockey.diagrams.world import WorldSimulation

    world, chains = MakeNoisyWorld(load_scenario("iiwa"))
    sim = WorldSimulation(world, seed=1)
    world.SetPuckState(sim.context, [0.5, 0.02, 0, 3.0, 0, 0])  # into the away goal
    for _ in range(50):
        _, serve = sim.step()
        if serve is not None:
            break
    assert serve is not None
    sim.step()
    estimate = world.diagram.GetOutputPort("home_puck_estimate").Eval(sim.context)
    serve_R = world.robot("home").frame.point_to_robot(serve[:2])
    assert np.linalg.norm(estimate[:2] - serve_R) < 0.02


def test_an_ambiguous_bounce_keeps_both_hypotheses_until_a_measurement_decides(kf):
    """A straight prediction ending at the rim line: bounced or not is a coin toss, so the filter
    holds both; the next measurement, far from one of them, drops it."""
    T, rate = 0.02, 0.5
    a = np.exp(-rate * T)
    g = (1 - a) / rate
    # A track heading for the +y rim whose next step ends on the line (built backwards from there).
    steps = 30
    p, vel = np.array([1.5, Y_LINE]), np.array([0.5, 2.0])
    zs = []
    for _ in range(steps):
        vel = vel / a
        p = p - g * vel
        zs.insert(0, [p[0], p[1], 0.0])
    p, vel = np.array([1.5, Y_LINE]), np.array([0.5, 2.0])
    s = run(kf, zs)[-1]
    assert len(kf.components(s)) == 1
    # The step to the line: the measurement sits on the line, both hypotheses fit it.
    s = kf.step(s, np.array([p[0], p[1], 0.0]))
    components = kf.components(s)
    assert len(components) == 2
    assert {np.sign(c[1][3]) for c in components} == {-1.0, 1.0}
    # The puck comes back: one step later it is a rebound's travel inside the line.
    v_after = -ImpactLaw().rim_e(np.hypot(*vel)) * vel[1]
    s = kf.step(s, np.array([p[0] + g * 0.85 * vel[0], Y_LINE + g * v_after, 0.0]))
    v_after *= a
    # Left: "bounced" (a step ago, or at this step's start); "not yet" is gone.
    assert all(c[1][3] < 0 for c in kf.components(s))
    assert s[3] == pytest.approx(v_after, abs=0.25)


def test_a_bounce_sets_the_estimated_spin_by_the_law():
    """The world's rim law spins the puck (omega r = 0.3 v_t); the filter predicts that spin at the
    bounce, so its yaw-rate estimate is right one step after the bounce (noise off)."""
    from airhockey.diagrams.agent_chain import MakeNoisyWorld
    from airhockey.diagrams.scenario import load_scenario
    from airhockey.diagrams.world import WorldSimulation
    from airhockey.systems.noise_injector import NoiseModel

    world, _ = MakeNoisyWorld(load_scenario("iiwa"), noise=NoiseModel.off())
    sim = WorldSimulation(world, seed=0)
    world.SetPuckState(sim.context, [-0.2, 0.2, 0.0, 1.2, 2.0, 0.0])
    estimate_port = world.diagram.GetOutputPort("home_puck_estimate")
    frame = world.robot("home").frame
    previous = None
    for _ in range(30):
        sim.step()
        truth = frame.puck_to_robot(world.puck_state(sim.context))
        if previous is not None and truth[4] * previous[4] < 0:  # the bounce happened in this step
            break
        previous = truth
    else:
        pytest.fail("no bounce")
    assert abs(truth[5]) > 5.0  # the world's puck spins after the bounce
    sim.step()
    truth = frame.puck_to_robot(world.puck_state(sim.context))
    estimate = estimate_port.Eval(sim.context)
    assert estimate[5] == pytest.approx(truth[5], abs=1.0)
