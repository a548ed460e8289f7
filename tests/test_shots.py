"""Shots on goal: the free-path rule (table_geometry.shot_on_goal) and their count per strike in a match."""

import numpy as np
import pytest
from conftest import make_sim, place_puck

from airhockey.diagrams.harness.match import ShotCounter
from airhockey.systems.table_geometry import TableGeometry, shot_on_goal


def puck(x, y, vx, vy):
    return np.array([x, y, 0.0, vx, vy, 0.0])


def test_a_straight_shot_at_the_mouth_counts_toward_the_goal_it_heads_for():
    assert shot_on_goal(puck(0.0, 0.05, 2.0, 0.0)) == 1  # the away goal: a shot by home
    assert shot_on_goal(puck(0.2, -0.1, -1.5, 0.0)) == -1  # the home goal: a shot by away
    assert shot_on_goal(puck(0.0, 0.0, 0.0, 1.0)) == 0  # not moving along x


def test_a_shot_at_the_short_rim_far_from_the_mouth_does_not_count():
    assert shot_on_goal(puck(0.0, 0.35, 2.0, 0.0)) == 0
    assert shot_on_goal(puck(0.0, 0.2, 1.5, 0.8)) == 0  # bounces off the long rim into the corner


def test_a_banked_shot_into_the_mouth_counts_and_the_rim_law_matters():
    assert shot_on_goal(puck(0.0, 0.2, 1.5, 1.2)) == 1  # one bounce off the +y rim
    # With a lossless mirror bounce the same puck would reach the line elsewhere for some aims: the
    # rim law (restitution 0.77, tangential ratio 0.85) is part of the prediction.
    assert shot_on_goal(puck(0.0, 0.2, 1.5, 1.4)) == 1
    assert shot_on_goal(puck(0.0, 0.2, 1.5, 1.4), rim_restitution=1.0, rim_tangential_ratio=1.0) == 0


def test_a_puck_that_stops_before_the_line_is_no_shot():
    # Speed decays as exp(-0.5 t): a puck travels at most |v| / 0.5.
    assert shot_on_goal(puck(0.0, 0.0, 0.3, 0.0)) == 0  # 0.6 m short of 0.974
    assert shot_on_goal(puck(0.5, 0.0, 0.3, 0.0)) == 1
    assert shot_on_goal(puck(0.5, 0.0, 0.3, 0.0), damping_rate=1.0) == 0
    assert shot_on_goal(puck(0.99, 0.0, 0.3, 0.0)) == 0  # already in the goal
    assert shot_on_goal(puck(0.0, 0.0, float("nan"), 0.0)) == 0


@pytest.mark.parametrize("vy,scores", [(0.0, True), (0.8, False), (1.2, True), (2.0, False)])
def test_the_prediction_agrees_with_the_world_s_own_puck(vy, scores):
    """Shots from the centre line in the single planar-arm world (its arm holds at our end): the
    referee's goal comes exactly when shot_on_goal says the free path enters the away goal."""
    sim = make_sim("planar")
    world = sim.world
    physics = world.puck_physics(sim.context)
    law = dict(
        table=TableGeometry(),
        damping_rate=physics["linear_damping"] / 0.010,
        rim_restitution=physics["rim_restitution"],
        rim_tangential_ratio=physics["rim_tangential_ratio"],
    )
    place_puck(sim, 0.0, 0.2 if vy else 0.05, 1.5, vy)
    predicted = shot_on_goal(world.puck_state(sim.context), **law)
    for _ in range(100):
        sim.step({"home": world.robot("home").hold_home_command})
    assert (predicted == 1) == scores
    assert (world.referee_status(sim.context)["goals_home"] >= 1) == scores


def test_a_strike_counts_once_per_side():
    counter = ShotCounter(TableGeometry(), 0.5, 0.77, 0.85)
    on_target = puck(-0.5, 0.0, 2.0, 0.0)
    counter.update(puck(-0.5, 0.0, -0.5, 0.0), 0)  # coming toward us
    counter.update(on_target, 1)  # our mallet turns it toward the away goal
    counter.update(on_target, 2)  # a second contact of the same strike
    assert counter.shots == {"home": 1, "away": 0}
    counter.update(puck(0.2, 0.0, 1.9, 0.0), 2)  # free flight: the strike is over
    counter.update(puck(0.8, 0.0, -1.5, 0.0), 3)  # the away mallet returns it at our goal
    assert counter.shots == {"home": 1, "away": 1}
    counter.update(puck(0.6, 0.4, -1.5, 0.0), 3)  # no contact, no reversal: nothing new
    counter.update(puck(0.5, 0.4, 1.0, 0.3), 3)  # a reversal (e.g. off a rim) not aimed at a mouth
    assert counter.shots == {"home": 1, "away": 1}
    counter.update(puck(0.4, 0.3, 1.0, 0.0), 4)  # a contact, then at the short rim: no shot
    assert counter.shots == {"home": 1, "away": 1}


def test_a_match_summary_reports_shots_on_goal():
    from airhockey.diagrams.harness.match import RunMatch
    from airhockey.diagrams.scenario import load_scenario

    summary = RunMatch(
        load_scenario("iiwa_vs_iiwa"), {"home": "hold", "away": "hold"}, steps=20, seed=0, show_progress=False
    )
    assert summary["shots_on_goal"] == {"home": 0, "away": 0}  # a served puck at rest, never struck


def test_a_match_summary_splits_each_side_s_steps_by_the_puck_s_half():
    """Each side's skill steps, split by whether the puck lay on that side's own half (home's is
    T x < 0) after the step: the two halves add up to the side's steps."""
    from airhockey.diagrams.harness.match import RunMatch
    from airhockey.diagrams.scenario import load_scenario

    xs = []
    summary = RunMatch(
        load_scenario("iiwa_vs_iiwa"),
        {"home": "hold", "away": "hold"},
        steps=30,
        seed=1,
        show_progress=False,
        on_step=lambda k, sim, players: xs.append(sim.world.puck_state(sim.context)[0]),
    )
    xs = np.array(xs)
    split = summary["skill_steps_by_puck_half"]
    assert sum(split["home"]["own"].values()) == int((xs < 0).sum())
    assert sum(split["away"]["own"].values()) == int((xs > 0).sum())
    for side in ("home", "away"):
        halves = split[side]
        assert sum(halves["own"].values()) + sum(halves["other"].values()) == sum(summary["skill_steps"][side].values())


def test_an_x_velocity_that_underflows_at_a_bounce_is_no_shot():
    """The smallest x velocity vanishes at a rim bounce (x 0.85 x decay): no shot, not a division by zero."""
    assert shot_on_goal([0.0, 0.0, 0.0, 5e-324, 3.0, 0.0]) == 0
