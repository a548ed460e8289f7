"""The gym envs' throughput for ``airhockey bench``: steps per second with each env's own skill
choosing the actions (the harness's benchmark measures the world, the layers and the matches)."""

import time

import gymnasium as gym
import numpy as np

from ..diagrams.skills import MakeSkill, SkillConfigs
from ..systems.observation_builder import agent_state_bounds
from ..systems.skill import Skill


def BenchmarkEnvs(steps: int = 300, seed: int = 0) -> dict:
    """Steps per second of each gym env with an agent in the loop: the env's own skill (its
    rule-based fallback or shipped policy, or the default theta) chooses the actions."""
    if steps < 1:
        raise ValueError(f"env benchmark needs steps >= 1, got {steps}")
    results = {}
    for name, skill in (
        ("AirHockeyDefend-v0", Skill.DEFEND),
        ("AirHockeyCounterAttack-v0", Skill.COUNTER_ATTACK),
        ("AirHockeyHome-v0", Skill.HOME),
        ("AirHockeyHit-v0", Skill.HIT),
        ("AirHockeyPrepare-v0", Skill.PREPARE),
    ):
        env = gym.make(name, robot="iiwa")
        base = env.unwrapped
        controller = MakeSkill(skill, "iiwa", 0.02, SkillConfigs())
        context = controller.CreateDefaultContext()
        lo, hi = agent_state_bounds(base._chain.observation.kinematics)
        obs, _ = env.reset(seed=seed)
        start = time.perf_counter()
        for _ in range(steps):
            raw = lo + 0.5 * (np.asarray(obs, float) + 1.0) * (hi - lo)
            controller.GetInputPort("agent_state").FixValue(context, raw)
            out = controller.get_command_output_port().Eval(context)
            context.SetDiscreteState(controller.next_state(context))
            if skill in (Skill.HIT, Skill.PREPARE):  # an ee target back onto the env's [-1, 1] box
                x_lo, x_hi = base._x_range
                out = np.array([2 * (out[0] - x_lo) / (x_hi - x_lo) - 1, out[1] / base._y_max])
            obs, _, terminated, truncated, _ = env.step(np.clip(out, -1, 1).astype(np.float32))
            if terminated or truncated:
                obs, _ = env.reset()
        results[name] = {"env_steps_per_s": steps / (time.perf_counter() - start), "steps": steps}
        env.close()
    return results
