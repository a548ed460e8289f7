"""Same seed, same episode: bit-identical state trajectories; contact gating changes nothing."""

import numpy as np

from airhockey.diagrams.scenario import load_scenario
from airhockey.diagrams.simulate import scenario_with_serve_speed
from airhockey.diagrams.world import MakeWorld, WorldSimulation


def trajectory(seed: int, overrides: str | None = None, steps: int = 150) -> np.ndarray:
    scenario = scenario_with_serve_speed(load_scenario("iiwa_vs_iiwa", overrides), (1.5, 3.0))
    sim = WorldSimulation(MakeWorld(scenario), seed=seed)
    # Commands wobble around home, drawn from their own seeded generator.
    rng = np.random.default_rng(1000 + seed)
    out = []
    plant = sim.world.plant
    plant_context = plant.GetMyContextFromRoot(sim.context)
    for _ in range(steps):
        commands = {}
        for side, robot in sim.world.robots.items():
            q = robot.q_home + rng.uniform(-0.15, 0.15, robot.num_joints)
            commands[side] = np.concatenate([q, np.zeros(robot.num_joints)])
        sim.step(commands)
        out.append(
            np.concatenate(
                [
                    plant.GetPositionsAndVelocities(plant_context),
                    sim.world.diagram.GetOutputPort("referee").Eval(sim.context),
                    sim.world.diagram.GetOutputPort("contact_counts").Eval(sim.context),
                ]
            )
        )
    return np.array(out)


def test_same_seed_gives_bit_identical_trajectories():
    a = trajectory(5)
    b = trajectory(5)
    assert np.array_equal(a, b)
    assert not np.array_equal(a, trajectory(6))


def test_contact_gating_is_exact():
    gated = trajectory(7, steps=400)
    ungated = trajectory(7, "puck: {gate_contacts: false}", steps=400)
    rim_bounces, mallet_hits = gated[-1, -2:]
    assert rim_bounces >= 3 and mallet_hits >= 1  # the comparison covers both kinds of contact
    assert np.array_equal(gated, ungated)


def test_reset_replays_the_episode():
    scenario = scenario_with_serve_speed(load_scenario("planar"), (1.0, 2.0))
    sim = WorldSimulation(MakeWorld(scenario), seed=3)
    first = [sim.world.puck_state(sim.context)]
    for _ in range(60):
        sim.step()
        first.append(sim.world.puck_state(sim.context))
    sim.reset(3)
    second = [sim.world.puck_state(sim.context)]
    for _ in range(60):
        sim.step()
        second.append(sim.world.puck_state(sim.context))
    assert np.array_equal(np.array(first), np.array(second))
