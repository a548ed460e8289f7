"""The hit task's scripted figure-8 opponent (SPEC section 7): its IK path, in the world, and its mallet."""

import math

import numpy as np
import pytest

from airhockey.diagrams.harness.evaluation import MakeTaskWorld
from airhockey.diagrams.world import WorldSimulation
from airhockey.systems.figure_eight_opponent import (
    FigureEightOpponent,
    FigureEightPath,
    figure_eight_point,
    solve_position_ik,
)
from airhockey.systems.noise_injector import NoiseModel
from airhockey.systems.robot_frame import RobotFrame
from airhockey.systems.robot_kinematics import RobotKinematics

EE_HEIGHT = 0.1645


def test_the_curve_is_spec_section_7_s():
    assert np.allclose(figure_eight_point(math.pi / 2, EE_HEIGHT), [0.65, 0.0, EE_HEIGHT])
    t = 0.3
    assert np.allclose(
        figure_eight_point(t, EE_HEIGHT), [0.65 + 0.1 * math.sin(t) * math.cos(t), 0.16 * math.cos(t), EE_HEIGHT]
    )


def test_the_ik_path_traces_the_figure_eight_inside_the_joint_limits():
    path = FigureEightPath()
    kin = RobotKinematics("iiwa")
    qs = np.array([path.q(k) for k in range(400)])  # almost four laps
    for k in (0, 1, 57, 210, 399):
        assert path.t(k) == pytest.approx(math.pi / 2 + 0.06 * k)
        assert np.linalg.norm(kin.ee_position(qs[k]) - figure_eight_point(path.t(k), EE_HEIGHT)) < 1e-5
    assert np.all(qs > 0.95 * kin.q_min) and np.all(qs < 0.95 * kin.q_max)
    dq = np.diff(qs, axis=0) / 0.02
    assert np.all(np.abs(dq) < 0.5 * kin.v_max)
    # The redundant joints do not drift from lap to lap (the curve's period is 2 pi / 0.06 steps).
    lap = int(round(2 * math.pi / 0.06))
    assert np.max(np.abs(qs[3 * lap] - qs[0])) < 0.02
    # The start is the IK solution of t = pi/2 from q_home, which q_home almost is.
    assert np.max(np.abs(qs[0] - path.spec.q_home)) < 1e-4


def test_the_command_is_the_next_solution_with_the_finite_difference():
    path = FigureEightPath()
    command = path.command(5, 0.02)
    assert np.array_equal(command[:7], path.q(6))
    assert np.allclose(command[7:], (path.q(6) - path.q(5)) / 0.02)
    # A fresh path solves the same joints: nothing in it is random or carried between instances.
    assert np.array_equal(FigureEightPath().q(30), path.q(30))


def test_bad_input():
    with pytest.raises(ValueError, match="iiwa"):
        FigureEightPath("planar")
    with pytest.raises(ValueError, match="control_period"):
        FigureEightOpponent(0.0)
    kin = RobotKinematics("iiwa")
    with pytest.raises(ValueError, match="IK did not reach"):
        solve_position_ik(kin, [3.0, 0.0, 0.1645], kin.spec.q_home, kin.spec.q_home)  # out of reach


def _hit_world(opponent=True):
    world, _ = MakeTaskWorld("iiwa", NoiseModel.off(), opponent)
    return WorldSimulation(world, seed=0)


def test_in_the_world_the_opponent_starts_at_rest_and_follows_the_curve():
    sim = _hit_world()
    world = sim.world
    path = world.diagram.GetSubsystemByName("away_figure_eight_opponent").path
    assert np.allclose(world.robot_state(sim.context, "away")[:7], path.q(0))
    assert np.allclose(world.robot_state(sim.context, "away")[7:], 0.0)
    errors = []
    for k in range(1, 201):
        sim.step({"home": world.robot("home").hold_home_command})
        ee = world.ee_position(sim.context, "away")
        errors.append(np.linalg.norm(ee - path.ee_target(k)))
    assert max(errors) < 0.005, max(errors)
    assert max(errors[:5]) < 0.002  # no start transient
    # A new episode starts the path over.
    sim.reset(1)
    assert np.allclose(world.robot_state(sim.context, "away")[:7], path.q(0))
    sim.step({"home": world.robot("home").hold_home_command})
    assert np.linalg.norm(world.ee_position(sim.context, "away") - path.ee_target(1)) < 0.002


def _shoot_at_the_opponent(sim):
    """A puck shot along +x from T x = 0.45 at 2 m/s, at the y where the opponent's mallet will be
    when the puck reaches it; returns (puck state, goals home, mallet hits by side) after 1.2 s."""
    world = sim.world
    path = FigureEightPath()
    away = RobotFrame("away")
    reach = 0.03165 + 0.04815
    x0, speed = 0.45, 2.0
    # The control step at which the puck meets the mallet's front, with the mallet at T x ~ 0.86.
    k = int(round((away.point_to_table(path.ee_target(0))[0] - reach - x0) / speed / 0.02))
    y = away.point_to_table(path.ee_target(k))[1]
    world.SetPuckState(sim.context, [x0, y, 0.0, speed, 0.0, 0.0])
    for _ in range(60):
        sim.step({"home": world.robot("home").hold_home_command})
    status = world.referee_status(sim.context)
    return world.puck_state(sim.context), status["goals_home"], world.contact_counts(sim.context)["mallet_hits_by_side"]


def test_the_opponent_s_mallet_deflects_a_shot_that_scores_without_it():
    puck, goals, hits = _shoot_at_the_opponent(_hit_world(opponent=False))
    assert goals == 1 and hits == {"home": 0}  # the home side's goal, counted from the home side
    puck, goals, hits = _shoot_at_the_opponent(_hit_world(opponent=True))
    assert goals == 0
    assert hits["away"] >= 1 and hits["home"] == 0
    assert puck[0] < 0.5  # sent back toward our half
