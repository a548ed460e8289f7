"""The world benchmark: control steps per second with a hold-home agent in the loop."""

import statistics
import time

from .scenario import load_scenario
from .simulate import HoldHomeAgent, scenario_with_serve_speed
from .world import MakeWorld, WorldSimulation

# SPEC section 12: the challenge's MuJoCo environment on a 2-core machine like ours, "hold home"
# column (control steps per second, single process). Quoted, not measured here.
CHALLENGE_HOLD_HOME = {"iiwa": ("7dof-defend", 189.0), "iiwa_vs_iiwa": ("7dof-hit (two iiwas)", 88.0),
                       "planar": ("3dof-hit", 347.0)}


def BenchmarkScenario(name: str, *, steps: int, repeats: int, seed: int = 0) -> dict:
    """Runs ``repeats`` blocks of ``steps`` control steps and reports the median rate.

    The puck is served with a random speed in [1, 3] m/s so that rim bounces and mallet hits are in
    the measurement; each agent reads its observation every step.
    """
    scenario = scenario_with_serve_speed(load_scenario(name), (1.0, 3.0))
    world = MakeWorld(scenario)
    sim = WorldSimulation(world, seed=seed)
    agents = {side: HoldHomeAgent(robot.hold_home_command) for side, robot in world.robots.items()}

    def run(n):
        for _ in range(n):
            sim.step({side: agent.draw_action(world.observation(sim.context, side))
                      for side, agent in agents.items()})

    run(min(50, steps))  # warm-up: first-call allocations and caches
    rates = []
    for _ in range(repeats):
        start = time.perf_counter()
        run(steps)
        rates.append(steps / (time.perf_counter() - start))
    median = statistics.median(rates)
    result = {
        "control_steps_per_s": median,
        "real_time_factor": median * scenario.control_period,
        "control_steps_per_s_all": rates,
        "steps_per_repeat": steps,
        "repeats": repeats,
        "robots": [f"{r.side}:{r.kind}" for r in scenario.robots],
    }
    if name in CHALLENGE_HOLD_HOME:
        task, reference = CHALLENGE_HOLD_HOME[name]
        result["challenge_reference"] = {"task": task, "control_steps_per_s": reference,
                                         "source": "SPEC section 12 (not measured in this run)"}
        result["speedup_vs_challenge_reference"] = median / reference
    return result
