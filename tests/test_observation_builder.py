"""ObservationBuilder: the skills' agent state, scaled to [-1, 1], in the noisy world."""

import dataclasses

import numpy as np
import pytest

from airhockey.diagrams.agent_chain import MakeNoisyWorld
from airhockey.diagrams.scenario import load_scenario
from airhockey.diagrams.world import WorldSimulation
from airhockey.systems.noise_injector import NoiseModel
from airhockey.systems.observation_builder import ObservationBuilder, agent_state_layout

QUIET = dataclasses.replace(NoiseModel.off())


def make(kind="iiwa", noise=QUIET, **kw):
    world, chains = MakeNoisyWorld(load_scenario(kind), noise=noise, **kw)
    return world, chains, WorldSimulation(world, seed=0)


def test_layout_and_scaling_bounds():
    builder = ObservationBuilder("iiwa")
    names = agent_state_layout(7)
    assert len(names) == len(builder.lower) == 2 + 2 + 7 + 7 + 2 + 2 + 1
    raw = 0.5 * (builder.lower + builder.upper)
    assert np.allclose(builder.scale(raw), 0.0)
    assert np.allclose(builder.scale(builder.upper), 1.0) and np.allclose(builder.scale(builder.lower), -1.0)
    assert np.all(builder.scale(builder.upper + 10) == 1.0)  # clipped
    assert np.allclose(builder.unscale(builder.scale(raw)), raw)
    i = names.index("puck_x")
    assert builder.lower[i] == pytest.approx(1.51 - 0.974) and builder.upper[i] == pytest.approx(1.51 + 0.974)


def test_agent_state_matches_the_world_without_noise():
    world, chains, sim = make()
    world.SetPuckState(sim.context, [-0.4, 0.1, 0, 0.8, -0.3, 0])
    for _ in range(30):
        sim.step()
    raw = world.diagram.GetOutputPort("home_agent_state_raw").Eval(sim.context)
    truth = world.robot("home").frame.puck_to_robot(world.puck_state(sim.context))
    assert np.allclose(raw[0:2], truth[0:2], atol=0.003)
    assert np.allclose(raw[2:4], truth[3:5], atol=0.03)
    assert np.allclose(raw[4:11], world.robot("home").q_home, atol=1e-9)
    assert np.allclose(raw[18:20], world.ee_position(sim.context, "home")[:2], atol=1e-9)
    scaled = world.diagram.GetOutputPort("home_agent_state").Eval(sim.context)
    assert np.all(np.abs(scaled) <= 1.0)
    assert np.allclose(scaled, chains["home"].observation.scale(raw))


def test_collision_flag_marks_the_steps_of_contact():
    world, chains, sim = make()
    ee = world.ee_position(sim.context, "home")
    puck_T = world.robot("home").frame.point_to_table([ee[0] + 0.20, ee[1]])
    world.SetPuckState(sim.context, [puck_T[0], puck_T[1], 0, -1.5, 0, 0])  # straight at the mallet
    flags, mallet_hits = [], []
    for _ in range(20):
        sim.step()
        flags.append(world.diagram.GetOutputPort("home_agent_state_raw").Eval(sim.context)[-1])
        mallet_hits.append(world.contact_counts(sim.context)["mallet_hits"])
    assert max(mallet_hits) >= 1
    assert 1 <= sum(flags) <= 3  # the step or two around the hit, not the whole episode
    assert flags[0] == 0 and flags[-1] == 0


def test_joints_from_the_previous_command_when_asked():
    world, chains, sim = make(noise=NoiseModel(), use_commanded_joints=True)
    robot = world.robot("home")
    target = np.concatenate([robot.q_home + 0.05, np.full(7, 0.01)])
    sim.step({"home": target})
    sim.step({"home": target})
    raw = world.diagram.GetOutputPort("home_agent_state_raw").Eval(sim.context)
    assert np.allclose(raw[4:11], target[:7]) and np.allclose(raw[11:18], target[7:])


def test_challenge_layout_with_the_filtered_puck():
    world, chains, sim = make()
    for _ in range(5):
        sim.step()
    challenge = world.diagram.GetOutputPort("home_challenge_observation").Eval(sim.context)
    estimate = world.diagram.GetOutputPort("home_puck_estimate").Eval(sim.context)
    assert challenge.shape == (20,)
    assert np.allclose(challenge[[0, 1, 3, 4]], estimate[0:4])
    assert np.allclose(challenge[6:], world.observation(sim.context, "home")[6:])
