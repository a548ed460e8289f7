"""Safety layers driven by random inputs in the noisy world, scored by the ConstraintMonitor."""

import dataclasses

import numpy as np

from ...systems.diff_ik_constraint_layer import DiffIkConstraintLayer
from ...systems.noise_injector import NoiseModel
from ..agent_chain import MakeNoisyWorld
from ..robots import robot_spec
from ..scenario import load_scenario
from ..world import WorldSimulation


@dataclasses.dataclass
class SafetyResult:
    episodes: int
    steps: int
    episodes_with: dict  # violation type -> number of episodes with at least one such step
    steps_with: dict  # violation type -> number of steps
    layer_failures: int  # DiffIkConstraintLayer: steps it fell back to braking (QP without solution)

    def to_dict(self) -> dict:
        return dataclasses.asdict(self)


def _run_episodes(
    *, kind: str, layer: str, noise: NoiseModel, seed: int, episodes: int, steps: int, next_input
) -> SafetyResult:
    """Runs episodes of ``next_input(step, rng)`` through ``layer`` and adds up the violations."""
    world, chains = MakeNoisyWorld(load_scenario(kind), noise=noise, layers={"home": layer})
    chain = chains["home"]
    sim = WorldSimulation(world, seed=seed)
    rng = np.random.default_rng([seed, 99])
    totals = {name: 0 for name in ("joint_pos", "joint_vel", "ee", "link")}
    episode_counts = dict(totals)
    failures = 0
    for episode in range(episodes):
        sim.reset(seed + episode)
        for k in range(steps):
            sim.step(inputs={chain.input_name: next_input(k, rng)})
        report = chain.constraint_report(sim.context)
        if isinstance(chain.layer, DiffIkConstraintLayer):
            status = chain.layer.GetOutputPort("status").Eval(chain.layer.GetMyContextFromRoot(sim.context))
            failures += int(status[2])
        for name, count in report.violation_steps.items():
            totals[name] += count
            episode_counts[name] += count > 0
    return SafetyResult(
        episodes=episodes,
        steps=episodes * steps,
        episodes_with=episode_counts,
        steps_with=totals,
        layer_failures=failures,
    )


def RandomTargetEpisodes(
    *,
    episodes: int,
    steps: int,
    seed: int = 0,
    kind: str = "iiwa",
    hold_steps: int = 10,
    noise: NoiseModel = NoiseModel(),
) -> SafetyResult:
    """Episodes of random ee targets through the DiffIkConstraintLayer, in the noisy world.

    A new target is drawn every ``hold_steps`` control steps, uniformly over x in [0.3, 2.6] and y
    in [-0.8, 0.8] in the robot frame: the table in R spans x in [0.536, 2.484] and |y| <= 0.519,
    so many targets are off the table. The puck is served at rest (the referee's rules).
    """
    held = {}

    def target(k, rng):
        if k % hold_steps == 0:
            held["target"] = np.array([rng.uniform(0.3, 2.6), rng.uniform(-0.8, 0.8)])
        return held["target"]

    return _run_episodes(
        kind=kind, layer="diff_ik", noise=noise, seed=seed, episodes=episodes, steps=steps, next_input=target
    )


def RandomActionEpisodes(
    *,
    episodes: int,
    steps: int,
    mode: str = "double_integrator",
    seed: int = 0,
    kind: str = "iiwa",
    noise: NoiseModel = NoiseModel(),
) -> SafetyResult:
    """Episodes of uniformly random actions in [-1, 1]^n through the AtacomLayer, noisy world."""
    layer = "atacom_double" if mode == "double_integrator" else "atacom_single"
    n = robot_spec(kind).num_joints
    return _run_episodes(
        kind=kind,
        layer=layer,
        noise=noise,
        seed=seed,
        episodes=episodes,
        steps=steps,
        next_input=lambda k, rng: rng.uniform(-1.0, 1.0, n),
    )
