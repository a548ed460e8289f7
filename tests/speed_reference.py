"""Fingerprints of seeded matches, task episodes and env rollouts, for the speed work's
behaviour check (tests/test_speed_reference.py): every per-step state is hashed bit for bit.

``python tests/speed_reference.py`` rewrites tests/data/speed_reference.json from the current code.
"""

import hashlib
import json
import sys
from pathlib import Path

import blas_kernel  # noqa: F401  (before numpy: the kernel the reference is recorded with)
import numpy as np

REFERENCE = Path(__file__).parent / "data" / "speed_reference.json"
MATCH_STEPS = 600


class Hasher:
    def __init__(self):
        self._h = hashlib.sha256()

    def add(self, *arrays) -> None:
        for a in arrays:
            self._h.update(np.ascontiguousarray(np.asarray(a, np.float64)).tobytes())

    def hexdigest(self) -> str:
        return self._h.hexdigest()


def _world_step_state(world, context, sides) -> list:
    """What the world and the harness see after a step (the chain's own agent state is left out:
    a match or a task evaluation need not build it; the envs' rollouts cover it)."""
    plant = world.plant
    parts = [
        plant.GetPositionsAndVelocities(plant.GetMyContextFromRoot(context)),
        world.diagram.GetOutputPort("referee").Eval(context)
        if world.diagram.HasOutputPort("referee")
        else world.referee.GetOutputPort("status").Eval(world.referee.GetMyContextFromRoot(context)),
    ]
    for side in sides:
        parts.append(world.diagram.GetOutputPort(f"{side}_noisy_observation").Eval(context))
        parts.append(world.diagram.GetOutputPort(f"{side}_violations").Eval(context)[:4])
    return parts


def match_fingerprint(steps: int = MATCH_STEPS, seed: int = 11, run_match=None, **kwargs) -> dict:
    """A hierarchical (home) vs baseline (away) match with noise; the deadline is out of reach so
    that the load of the machine cannot make a late step."""
    from airhockey.diagrams.harness.match import RunMatch
    from airhockey.diagrams.scenario import load_scenario

    run_match = run_match or RunMatch
    h = Hasher()

    def on_step(k, sim, players):
        h.add(*_world_step_state(sim.world, sim.context, ("home", "away")))

    summary = run_match(
        load_scenario("iiwa_vs_iiwa"),
        {"home": "hierarchical", "away": "baseline"},
        steps=steps,
        seed=seed,
        show_progress=False,
        step_deadline=10.0,
        on_step=on_step,
        **kwargs,
    )
    keep = (
        "steps",
        "score",
        "goals",
        "shots_on_goal",
        "faults",
        "winner",
        "violation_steps",
        "blocks_with_violation",
        "skill_steps",
        "skill_transitions",
        "late_steps",
        "serves",
        "stalls",
        "out_of_table",
        "bounces",
    )
    return {"trajectory_sha256": h.hexdigest()} | {key: summary[key] for key in keep}


EPISODES = (("defend", 0), ("defend", 1), ("hit", 0), ("prepare", 0), ("counter_attack", 2), ("home", 0))


def episode_fingerprints(seed: int = 0) -> dict:
    """A few task episodes of the hierarchical agent (task configuration) with a fixed step time."""
    from airhockey.diagrams.harness.evaluation import MakeTaskWorld, RunTaskEpisode, load_agent, task_opponent
    from airhockey.diagrams.harness.task_episodes import TaskEpisodes
    from airhockey.diagrams.world import WorldSimulation
    from airhockey.systems.noise_injector import NoiseModel

    out = {}
    for task, k in EPISODES:
        world, chain = MakeTaskWorld("iiwa", NoiseModel(), task_opponent(task, "iiwa", None))
        sim = WorldSimulation(world, seed=seed)
        agent = load_agent("hierarchical", "iiwa", world.control_period, task)
        h = Hasher()

        def on_step(step, context, world=world, h=h):
            h.add(*_world_step_state(world, context, ("home",)))

        record = RunTaskEpisode(
            sim, chain, agent, TaskEpisodes(task, "iiwa", seed), k, seed, fixed_step_time=0.001, on_step=on_step
        )
        record.pop("step_times")
        out[f"{task}/{k}"] = {"trajectory_sha256": h.hexdigest()} | json.loads(json.dumps(record))
    return out


ENVS = ("AirHockeyDefend-v0", "AirHockeyHit-v0", "AirHockeyHome-v0")


def env_fingerprints(steps: int = 120, seed: int = 0) -> dict:
    """Random actions (their own generator) in a few gym envs."""
    import gymnasium as gym

    import airhockey.training  # noqa: F401  (registers the envs)

    out = {}
    for name in ENVS:
        env = gym.make(name, robot="iiwa")
        rng = np.random.default_rng(seed)
        h = Hasher()
        obs, _ = env.reset(seed=seed)
        h.add(obs)
        total = 0.0
        for _ in range(steps):
            obs, reward, terminated, truncated, info = env.step(rng.uniform(-1, 1, env.action_space.shape))
            h.add(obs, [reward, terminated, truncated], list(info["violations"].values()))
            total += reward
            if terminated or truncated:
                obs, _ = env.reset()
                h.add(obs)
        env.close()
        out[name] = {"trajectory_sha256": h.hexdigest(), "return": total}
    return out


def fingerprints() -> dict:
    return {
        "blas_core": blas_kernel.core_name(),
        "match": match_fingerprint(),
        "episodes": episode_fingerprints(),
        "envs": env_fingerprints(),
    }


if __name__ == "__main__":
    data = fingerprints()
    REFERENCE.write_text(json.dumps(data, indent=1, sort_keys=True) + "\n")
    json.dump(data["match"], sys.stdout, indent=1)
    print()
