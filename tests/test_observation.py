"""Observations in the challenge's layout, in each robot's own frame (SPEC sections 1 and 5)."""

import numpy as np
import pytest
from conftest import advance_ms, make_sim

from airhockey.systems.robot_frame import RobotFrame
from airhockey.systems.robot_kinematics import RobotKinematics


def test_each_robot_sees_the_puck_in_its_own_frame():
    sim = make_sim("iiwa_vs_iiwa")
    sim.world.SetPuckState(sim.context, [-0.3, 0.2, 0.4, 1.0, -0.5, 2.0])
    home = sim.world.observation(sim.context, "home")
    away = sim.world.observation(sim.context, "away")
    assert home.shape == (23,) and away.shape == (23,)  # two robots: the opponent's ee appended
    assert np.allclose(home[:6], [-0.3 + 1.51, 0.2, 0.4, 1.0, -0.5, 2.0])
    assert np.allclose(away[:6], [1.51 + 0.3, -0.2, 0.4 - np.pi, -1.0, 0.5, 2.0])
    for side, obs in (("home", home), ("away", away)):
        robot = sim.world.robot(side)
        assert np.allclose(obs[6:13], robot.q_home)
        assert np.allclose(obs[13:20], 0.0)


def test_planar_layout_has_12_entries():
    sim = make_sim("planar")
    assert sim.world.observation(sim.context, "home").shape == (12,)
    # SPEC section 5 defines the opponent's ee only for the iiwa: two planar arms keep 12.
    sim = make_sim("planar_vs_planar")
    for side in ("home", "away"):
        assert sim.world.observation(sim.context, side).shape == (12,)


def test_a_single_iiwa_sees_20_values():
    sim = make_sim("iiwa")
    assert sim.world.observation(sim.context, "home").shape == (20,)


def _expected_in_observer_frame(p_other_R, observer):
    """SPEC section 1 by hand: home's base at (-1.51, 0, -0.1) in T, away's at (+1.51, 0, -0.1)
    yawed by 180 degrees."""
    x, y, z = p_other_R
    if observer == "home":  # the point is in away's frame
        p_T = np.array([1.51 - x, -y, z - 0.1])
        return np.array([p_T[0] + 1.51, p_T[1], p_T[2] + 0.1])
    p_T = np.array([x - 1.51, y, z - 0.1])
    return np.array([1.51 - p_T[0], -p_T[1], p_T[2] + 0.1])


def test_in_a_two_robot_world_each_side_sees_the_other_s_ee_in_its_own_frame():
    sim = make_sim("iiwa_vs_iiwa")
    world = sim.world
    kin = RobotKinematics("iiwa")
    q = {
        "home": world.robot("home").q_home + np.array([0.3, 0.2, -0.1, 0.2, 0.1, -0.2, 0.0]),
        "away": world.robot("away").q_home + np.array([-0.4, 0.1, 0.2, -0.1, 0.0, 0.3, 0.5]),
    }
    for side in ("home", "away"):
        world.SetRobotState(sim.context, side, q[side])
    for observer, other in (("home", "away"), ("away", "home")):
        seen = world.observation(sim.context, observer)[20:]
        expected = _expected_in_observer_frame(kin.ee_position(q[other]), observer)
        assert np.allclose(seen, expected, atol=1e-9), (observer, seen, expected)
        assert np.allclose(
            seen,
            world.robot(observer).frame.point_to_robot(
                world.robot(other).frame.point_to_table(world.ee_position(sim.context, other))
            ),
            atol=1e-12,
        )
    # After the arms move, the entries follow.
    for _ in range(5):
        sim.step(
            {
                "home": np.concatenate([world.robot("home").q_home, np.zeros(7)]),
                "away": np.concatenate([q["away"] + 0.1, np.zeros(7)]),
            }
        )
    away_q = world.robot_state(sim.context, "away")[:7]
    assert np.allclose(
        world.observation(sim.context, "home")[20:],
        _expected_in_observer_frame(kin.ee_position(away_q), "home"),
        atol=1e-9,
    )


def test_the_noise_chain_passes_the_opponent_s_ee_through_and_keeps_the_noise_stream():
    """The agent's noisy observation in a two-robot world is 23 long: the first 20 are noisy
    exactly as in the single-robot world with the same seed, the last 3 are the world's."""
    from airhockey.diagrams.agent_chain import MakeNoisyWorld
    from airhockey.diagrams.scenario import load_scenario
    from airhockey.diagrams.world import WorldSimulation

    sims = {}
    for name in ("iiwa", "iiwa_vs_iiwa"):
        world, _ = MakeNoisyWorld(load_scenario(name))
        sims[name] = WorldSimulation(world, seed=5)
        world.SetPuckState(sims[name].context, [-0.4, 0.1, 0.0, 0.0, 0.0, 0.0])
    for _ in range(30):
        seen = {}
        for name, sim in sims.items():
            seen[name] = sim.world.diagram.GetOutputPort("home_noisy_observation").Eval(sim.context).copy()
            sim.step({side: sim.world.robot(side).hold_home_command for side in sim.world.sides})
        assert seen["iiwa"].shape == (20,) and seen["iiwa_vs_iiwa"].shape == (23,)
        assert np.array_equal(seen["iiwa"], seen["iiwa_vs_iiwa"][:20])
    two = sims["iiwa_vs_iiwa"]
    world = two.world
    now = world.diagram.GetOutputPort("home_noisy_observation").Eval(two.context)
    assert np.array_equal(now[20:], world.observation(two.context, "home")[20:])


def test_observed_velocity_is_the_1khz_ema():
    sim = make_sim("planar")
    robot = sim.world.robot("home")
    target = robot.q_home + np.array([0.3, -0.2, 0.2])
    for _ in range(10):
        sim.step({"home": np.concatenate([target, np.zeros(3)])})
    # Recompute the EMA from the true velocity at every physics step of one more control step.
    obs = sim.world.observation(sim.context, "home")
    ema = obs[9:12].copy()
    plant_context = sim.world.plant.GetMyContextFromRoot(sim.context)
    for _ in range(20):
        v = sim.world.plant.GetVelocities(plant_context, robot.model_instance)
        ema = 0.274 * v + 0.726 * ema
        advance_ms(sim)
    assert np.allclose(sim.world.observation(sim.context, "home")[9:12], ema, atol=1e-12)


@pytest.mark.parametrize("side", ["home", "away"])
def test_frame_round_trip(side):
    frame = RobotFrame(side)
    p = np.array([[0.3, -0.2, 0.05], [-0.9, 0.4, 0.0]])
    assert np.allclose(frame.point_to_table(frame.point_to_robot(p)), p)
    # The table surface is at z = 0.1 in R; our goal line at x = 1.51 - 0.974.
    assert frame.point_to_robot([0.0, 0.0, 0.0])[2] == pytest.approx(0.1)
    goal_line_T = -0.974 * frame.sign
    assert frame.point_to_robot([goal_line_T, 0.0])[0] == pytest.approx(0.536)
