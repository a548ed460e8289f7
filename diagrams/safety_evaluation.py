"""Safety layers driven by random inputs in the noisy world, scored by the ConstraintMonitor."""

import dataclasses

import numpy as np

from ..systems.noise_injector import NoiseModel
from .agent_chain import MakeNoisyWorld
from .scenario import load_scenario
from .world import WorldSimulation


@dataclasses.dataclass
class SafetyResult:
    episodes: int
    steps: int
    episodes_with: dict  # violation type -> number of episodes with at least one such step
    steps_with: dict  # violation type -> number of steps
    layer_failures: int  # steps the layer fell back to braking (QP without solution)

    def to_dict(self) -> dict:
        return dataclasses.asdict(self)


def RandomTargetEpisodes(*, episodes: int, steps: int, seed: int = 0, kind: str = "iiwa",
                         hold_steps: int = 10, noise: NoiseModel = NoiseModel()) -> SafetyResult:
    """Episodes of random ee targets through the DiffIkConstraintLayer, in the noisy world.

    A new target is drawn every ``hold_steps`` control steps, uniformly over x in [0.3, 2.6] and y
    in [-0.8, 0.8] in the robot frame: the table in R spans x in [0.536, 2.484] and |y| <= 0.519,
    so many targets are off the table. The puck is served at rest (the referee's rules).
    """
    world, chains = MakeNoisyWorld(load_scenario(kind), noise=noise, layers={"home": "diff_ik"})
    chain = chains["home"]
    sim = WorldSimulation(world, seed=seed)
    rng = np.random.default_rng([seed, 99])
    totals = {name: 0 for name in ("joint_pos", "joint_vel", "ee", "link")}
    episode_counts = dict(totals)
    failures = 0
    for episode in range(episodes):
        sim.reset(seed + episode)
        for k in range(steps):
            if k % hold_steps == 0:
                target = np.array([rng.uniform(0.3, 2.6), rng.uniform(-0.8, 0.8)])
            sim.step(inputs={chain.input_name: target})
        report = chain.constraint_report(sim.context)
        status = chain.layer.GetOutputPort("status").Eval(chain.layer.GetMyContextFromRoot(sim.context))
        failures += int(status[2])
        for name, count in report.violation_steps.items():
            totals[name] += count
            episode_counts[name] += count > 0
    return SafetyResult(episodes=episodes, steps=episodes * steps, episodes_with=episode_counts,
                        steps_with=totals, layer_failures=failures)


def RandomActionEpisodes(*, episodes: int, steps: int, mode: str = "double_integrator", seed: int = 0,
                         kind: str = "iiwa", noise: NoiseModel = NoiseModel()) -> SafetyResult:
    """Episodes of uniformly random actions in [-1, 1]^n through the AtacomLayer, noisy world."""
    layer = "atacom_double" if mode == "double_integrator" else "atacom_single"
    world, chains = MakeNoisyWorld(load_scenario(kind), noise=noise, layers={"home": layer})
    chain = chains["home"]
    n = world.robot("home").num_joints
    sim = WorldSimulation(world, seed=seed)
    rng = np.random.default_rng([seed, 98])
    totals = {name: 0 for name in ("joint_pos", "joint_vel", "ee", "link")}
    episode_counts = dict(totals)
    for episode in range(episodes):
        sim.reset(seed + episode)
        for _ in range(steps):
            sim.step(inputs={chain.input_name: rng.uniform(-1.0, 1.0, n)})
        report = chain.constraint_report(sim.context)
        for name, count in report.violation_steps.items():
            totals[name] += count
            episode_counts[name] += count > 0
    return SafetyResult(episodes=episodes, steps=episodes * steps, episodes_with=episode_counts,
                        steps_with=totals, layer_failures=0)
