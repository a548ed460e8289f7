"""NoiseInjector: SPEC section 9's disturbances, seeded and reproducible, each part switchable."""

import dataclasses

import numpy as np
import pytest

from airhockey.diagrams.agent_chain import MakeNoisyWorld
from airhockey.diagrams.scenario import load_scenario
from airhockey.diagrams.simulate import scenario_with_serve_speed
from airhockey.diagrams.world import WorldSimulation
from airhockey.systems.noise_injector import NoiseModel
from airhockey.systems.puck_impacts import ImpactLaw


def noisy_run(seed, noise=NoiseModel(), steps=120, scenario="iiwa"):
    sc = scenario_with_serve_speed(load_scenario(scenario), (1.0, 2.0))
    world, chains = MakeNoisyWorld(sc, noise=noise)
    sim = WorldSimulation(world, seed=seed)
    noisy, clean = [], []
    for _ in range(steps):
        sim.step()
        noisy.append(world.diagram.GetOutputPort("home_noisy_observation").Eval(sim.context))
        clean.append(world.observation(sim.context, "home"))
    return np.array(noisy), np.array(clean), world, sim


def test_same_seed_same_noise_other_seed_other_noise():
    a, _, _, _ = noisy_run(4)
    b, _, _, _ = noisy_run(4)
    c, _, _, _ = noisy_run(5)
    assert np.array_equal(a, b)
    assert not np.array_equal(a, c)


def test_noise_statistics_match_the_model():
    noise = dataclasses.replace(NoiseModel(), dropout_probability=0.0)
    noisy, clean, _, _ = noisy_run(1, noise, steps=400)
    err = noisy - clean
    assert np.std(err[:, 0:2]) == pytest.approx(0.005, rel=0.15)
    assert np.std(err[:, 2]) == pytest.approx(0.008, rel=0.15)
    assert np.std(err[:, 6:13]) == pytest.approx(0.001, rel=0.15)
    assert np.array_equal(err[:, 13:20], np.zeros((400, 7)))  # dq passes through


def test_dropouts_hold_the_last_seen_puck():
    noise = dataclasses.replace(NoiseModel(), dropout_probability=0.2)
    noisy, clean, _, _ = noisy_run(2, noise, steps=200)
    held = np.all(noisy[1:, 0:6] == noisy[:-1, 0:6], axis=1)
    assert 0.3 < held.mean() < 0.8  # p = 0.2 per step and 1-10 steps each: often in a dropout
    # Joints are still measured (noisily) while the puck is held.
    assert not np.any(np.all(noisy[1:, 6:13] == noisy[:-1, 6:13], axis=1)[held])


def test_finite_difference_velocity():
    noise = dataclasses.replace(NoiseModel(), dropout_probability=0.0)
    noisy, _, _, _ = noisy_run(3, noise, steps=50)
    assert np.allclose(noisy[1:, 3:5], (noisy[1:, 0:2] - noisy[:-1, 0:2]) / 0.02)


def test_off_is_one_switch():
    noisy, clean, world, sim = noisy_run(3, NoiseModel.off(), steps=60)
    assert np.array_equal(noisy, clean)
    assert world.puck_physics(sim.context)["rim_restitution"] == ImpactLaw().rim_restitution


@pytest.mark.parametrize("field", ["puck_xy_std", "puck_yaw_std", "joint_std"])
def test_each_gaussian_part_switches_off_alone(field):
    noise = dataclasses.replace(NoiseModel(), dropout_probability=0.0, **{field: 0.0})
    noisy, clean, _, _ = noisy_run(3, noise, steps=30)
    column = {"puck_xy_std": slice(0, 2), "puck_yaw_std": slice(2, 3), "joint_std": slice(6, 13)}[field]
    assert np.array_equal(noisy[:, column], clean[:, column])


def test_model_mismatch_is_drawn_per_episode_and_applied():
    sc = load_scenario("iiwa")
    world, chains = MakeNoisyWorld(sc)
    sim = WorldSimulation(world, seed=0)
    seen = []
    for seed in range(6):
        sim.reset(seed)
        physics = world.puck_physics(sim.context)
        seen.append(physics["rim_restitution"])
        assert abs(physics["rim_restitution"] - ImpactLaw().rim_restitution) <= 0.1
        assert abs(physics["mallet_restitution"] - 0.45) <= 0.1
        assert 0.0025 <= physics["linear_damping"] <= 0.0075
        plant_context = world.plant.GetMyContextFromRoot(sim.context)
        damping = world.plant.GetJointByName("puck_planar").GetDampingVector(plant_context)
        assert damping[0] == pytest.approx(physics["linear_damping"])
    assert len(set(seen)) == 6
    sim.reset(3)
    assert world.puck_physics(sim.context)["rim_restitution"] == seen[3]


def test_command_delay_of_one_step():
    sc = load_scenario("planar")
    for delay in (0, 1):
        noise = dataclasses.replace(
            NoiseModel.off(),
            enabled=True,
            puck_xy_std=0,
            puck_yaw_std=0,
            joint_std=0,
            dropout_probability=0,
            rim_restitution_spread=0,
            puck_damping_spread=0,
            mallet_restitution_spread=0,
            command_delay_steps=(delay,),
        )
        world, chains = MakeNoisyWorld(sc, noise=noise)
        sim = WorldSimulation(world, seed=0)
        robot = world.robot("home")
        target = np.concatenate([robot.q_home + 0.2, np.zeros(3)])
        sim.step({"home": target})
        interpolator = robot.interpolator
        prev_command = interpolator.GetMyContextFromRoot(sim.context).get_discrete_state(0).get_value()[:6]
        expected = target if delay == 0 else robot.hold_home_command
        assert np.allclose(prev_command, expected)


def test_bad_noise_model_is_rejected():
    with pytest.raises(ValueError, match="dropout_probability"):
        NoiseModel(dropout_probability=1.5)
    with pytest.raises(ValueError, match="command_delay_steps"):
        NoiseModel(command_delay_steps=(0, 2))
    with pytest.raises(ValueError, match="puck_xy_std"):
        NoiseModel(puck_xy_std=-1.0)
