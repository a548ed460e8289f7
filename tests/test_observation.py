"""Observations in the challenge's layout, in each robot's own frame (SPEC sections 1 and 5)."""

import numpy as np
import pytest

from airhockey.systems.robot_frame import RobotFrame
from conftest import advance_ms, make_sim


def test_each_robot_sees_the_puck_in_its_own_frame():
    sim = make_sim("iiwa_vs_iiwa")
    sim.world.SetPuckState(sim.context, [-0.3, 0.2, 0.4, 1.0, -0.5, 2.0])
    home = sim.world.observation(sim.context, "home")
    away = sim.world.observation(sim.context, "away")
    assert home.shape == (20,) and away.shape == (20,)
    assert np.allclose(home[:6], [-0.3 + 1.51, 0.2, 0.4, 1.0, -0.5, 2.0])
    assert np.allclose(away[:6], [1.51 + 0.3, -0.2, 0.4 - np.pi, -1.0, 0.5, 2.0])
    for side, obs in (("home", home), ("away", away)):
        robot = sim.world.robot(side)
        assert np.allclose(obs[6:13], robot.q_home)
        assert np.allclose(obs[13:20], 0.0)


def test_planar_layout_has_12_entries():
    sim = make_sim("planar")
    assert sim.world.observation(sim.context, "home").shape == (12,)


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
