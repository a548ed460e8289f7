"""PuckKalmanFilter: the bounce model, dropouts, outliers, and its accuracy in the noisy world."""

import numpy as np
import pytest

from airhockey.diagrams.filter_evaluation import EvaluatePuckFilter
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
    v_free = 2.0 * np.exp(-0.5 * 0.02)
    assert x_new[3] == pytest.approx(-0.77 * v_free)
    assert x_new[2] == pytest.approx(0.85 * 0.5 * np.exp(-0.5 * 0.02))


def test_no_reflection_through_the_goal_mouth(kf):
    x = np.array([2.484 - R - 0.005, 0.0, 1.0, 0.0, 0.5])  # heading into the away goal
    _, _, bounced = kf.predict(x, np.eye(5) * 1e-6)
    assert not bounced


def test_a_puck_entering_the_goal_beside_a_post_is_not_reflected(kf):
    """Whether the end rim applies is decided where the path crosses the end line: a puck that
    crosses inside the mouth and ends the step beside the post is in the goal, and a puck already
    past the line never bounces back off it."""
    mouth = 0.125 - R
    line = 2.484 - R
    # Crosses the line at |y| just inside the mouth, ends the step just outside it.
    x = np.array([line - 0.02, mouth - 0.02, 2.0, 1.2, 0.5])
    x_new, _, bounced = kf.predict(x, np.eye(5) * 1e-6)
    assert abs(x_new[1]) > mouth and x_new[0] > line
    assert not bounced and x_new[2] > 0
    # Already inside the goal.
    x = np.array([line + 0.01, mouth + 0.002, 2.0, 1.2, 0.5])
    _, _, bounced = kf.predict(x, np.eye(5) * 1e-6)
    assert not bounced
    # Crossing the end line beside the goal is still a rim bounce.
    x = np.array([line - 0.02, mouth + 0.05, 2.0, 0.0, 0.5])
    _, _, bounced = kf.predict(x, np.eye(5) * 1e-6)
    assert bounced


def test_held_measurements_are_coasted(kf):
    zs = straight([1.0, 0.0], [1.0, 0.0], 20)
    states = run(kf, zs + [zs[-1]] * 5)
    stats_coasted = states[-1][STATS_INDEX['coasted']]
    assert stats_coasted == 5
    # While coasting the estimate keeps moving with the velocity.
    assert states[-1][0] > states[-6][0] + 4 * 0.02 * 0.9


def test_a_single_outlier_is_rejected(kf):
    zs = straight([1.0, 0.0], [1.0, 0.0], 20)
    states = run(kf, zs)
    bad = list(zs[-1])
    bad[1] += 0.2
    after = kf.step(states[-1], np.array(bad))
    assert after[STATS_INDEX['rejections']] == states[-1][STATS_INDEX['rejections']] + 1  # one rejection counted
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
    # Position: under 3 mm RMS per axis (4 mm as the norm's RMS; SPEC noise 5 mm per axis).
    assert errors.position_rms_per_axis < 0.003
    assert errors.position_rms < 0.0042
    # Velocity: measured 0.111 m/s, a third of it from the one step of each bounce (whose timing
    # within the step the 5 mm noise hides); the steady error is about 0.07 m/s.
    assert errors.velocity_rms < 0.12
    assert errors.velocity_rms_steady < 0.08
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
