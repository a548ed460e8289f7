"""The Referee inside the running world (SPEC section 8)."""

import numpy as np
import pytest
from conftest import make_sim, place_puck

from airhockey.systems.referee import RefereeEvent


def run_until_event(sim, max_steps):
    """Steps until the referee calls something; returns (step count, serve applied)."""
    for k in range(1, max_steps + 1):
        _, serve = sim.step()
        if serve is not None:
            return k, serve
    return None, None


def last_event(sim):
    return RefereeEvent(int(sim.world.referee_status(sim.context)["last_event"]))


@pytest.fixture
def sim():
    return make_sim("planar_vs_planar", seed=3)


def test_first_serve_is_placed_at_rest_inside_the_serve_region(sim):
    for seed in range(20):
        sim.reset(seed)
        x, y, _, vx, vy, _ = sim.world.puck_state(sim.context)
        assert 0.2 <= abs(x) <= 0.7 and abs(y) <= 0.39105
        assert vx == 0 and vy == 0
        assert last_event(sim) == RefereeEvent.SERVE


@pytest.mark.parametrize("direction,scorer", [(1.0, "home"), (-1.0, "away")])
def test_goal_at_each_end_scores_and_conceding_side_serves(direction, scorer):
    # A single arm, on the scoring side, so that no mallet stands in front of the target goal.
    sim = make_sim("planar", f"robots: [{{kind: planar, side: {scorer}}}]")
    place_puck(sim, 0.5 * direction, 0.02, vx=2.0 * direction)
    steps, serve = run_until_event(sim, 100)
    assert steps is not None
    status = sim.world.referee_status(sim.context)
    assert status[f"score_{scorer}"] == 1 and status[f"goals_{scorer}"] == 1
    assert status["score_home"] + status["score_away"] == 1
    assert last_event(sim) == (RefereeEvent.GOAL_HOME if scorer == "home" else RefereeEvent.GOAL_AWAY)
    # The conceding side serves: the away half (x > 0) after a home goal.
    assert np.sign(serve[0]) == direction and 0.2 <= abs(serve[0]) <= 0.7
    # After the reset the puck rests at the serve and the robots are home.
    assert np.allclose(sim.world.puck_state(sim.context)[[0, 1]], serve[:2])
    for side, robot in sim.world.robots.items():
        assert np.allclose(sim.world.robot_state(sim.context, side)[: robot.num_joints], robot.q_home)


def test_puck_beside_the_goal_mouth_bounces_instead_of_scoring(sim):
    place_puck(sim, 0.5, 0.3, vx=2.0)
    steps, _ = run_until_event(sim, 40)
    assert steps is None
    assert sim.world.puck_state(sim.context)[3] < 0  # it came back


def test_fault_after_15_s_on_one_side(sim):
    place_puck(sim, 0.5, 0.2)  # at rest on the away half, |x| >= 0.15
    steps, serve = run_until_event(sim, 800)
    assert last_event(sim) == RefereeEvent.FAULT_AWAY
    # The rule is "more than 15 s": the call comes at the first tick past 15 s.
    assert steps * 0.02 == pytest.approx(15.02, abs=0.021)
    status = sim.world.referee_status(sim.context)
    assert status["faults_away"] == 1 and status["score_home"] == 0
    assert serve[0] < 0  # re-served on the other side


def test_time_in_the_neutral_band_does_not_count(sim):
    place_puck(sim, 0.5, 0.2)
    for _ in range(500):  # 10 s at rest on the away half
        sim.step()
    place_puck(sim, 0.05, 0.2, vx=0.05)  # 1 s in the neutral band, too fast to stall
    for _ in range(50):
        _, serve = sim.step()
        assert serve is None
    place_puck(sim, 0.5, 0.2)
    steps, _ = run_until_event(sim, 800)
    assert last_event(sim) == RefereeEvent.FAULT_AWAY
    assert steps * 0.02 == pytest.approx(5.02, abs=0.021)  # the clock resumed at 10 s


def test_changing_side_restarts_the_fault_clock(sim):
    place_puck(sim, 0.5, 0.2)
    for _ in range(500):  # 10 s on the away half
        sim.step()
    place_puck(sim, -0.5, 0.2)
    steps, _ = run_until_event(sim, 800)
    assert last_event(sim) == RefereeEvent.FAULT_HOME
    assert steps * 0.02 == pytest.approx(15.02, abs=0.021)


def test_every_third_fault_scores_for_the_opponent(sim):
    for n in range(1, 7):
        place_puck(sim, 0.5, 0.2)
        run_until_event(sim, 800)
        status = sim.world.referee_status(sim.context)
        assert status["faults_away"] == n
        assert status["score_home"] == n // 3
        assert status["score_away"] == 0


def test_stall_in_the_neutral_band_resets_without_fault(sim):
    place_puck(sim, 0.05, 0.2, vx=0.01, vy=0.2)
    steps, serve = run_until_event(sim, 5)
    assert steps == 1
    assert last_event(sim) == RefereeEvent.STALL
    status = sim.world.referee_status(sim.context)
    assert status["stalls"] == 1 and status["faults_home"] == status["faults_away"] == 0
    assert 0.2 <= abs(serve[0]) <= 0.7


def test_moving_puck_in_the_neutral_band_is_not_stalled(sim):
    place_puck(sim, -0.1, 0.0, vx=0.5)
    for _ in range(5):
        _, serve = sim.step()
        assert serve is None


def test_out_of_table_resets(sim):
    place_puck(sim, 0.3, 0.6)  # beyond the long rim
    steps, serve = run_until_event(sim, 3)
    assert steps == 1 and last_event(sim) == RefereeEvent.OUT_OF_TABLE
    assert serve[0] > 0  # re-served on the side where it left


def test_goal_can_end_the_episode():
    sim = make_sim("planar", "referee: {end_episode_on_goal: true}")
    place_puck(sim, 0.5, 0.0, vx=3.0)
    for _ in range(100):
        status, _ = sim.step()
        if status.reason() != status.ReturnReason.kReachedBoundaryTime:
            break
    assert status.reason() == status.ReturnReason.kReachedTerminationCondition
    assert "GOAL_HOME" in status.message()


def test_same_seed_same_serves():
    a, b = make_sim("planar", seed=11), make_sim("planar", seed=11)
    c = make_sim("planar", seed=12)
    serves = []
    for sim in (a, b, c):
        out = [sim.world.puck_state(sim.context)[:2].copy()]
        for _ in range(3):
            place_puck(sim, 0.05, 0.0)  # stall -> a new random serve
            _, serve = sim.step()
            out.append(serve[:2])
        serves.append(np.array(out))
    assert np.array_equal(serves[0], serves[1])
    assert not np.array_equal(serves[0], serves[2])
