"""The long game: a match of the tournament's full length (SPEC section 8: 45 000 steps) watched
for what only a long run shows: memory that grows, a solver that starts failing, a state that
turns non-finite.

``RunSoak`` plays ``RunMatch`` (our hierarchical agent against the baseline, noise on, as
``airhockey play``) and, after every world step, checks that the puck's and both robots' states
are finite and counts the QP solves a hierarchical agent's DiffIkConstraintLayer failed (its status
output's counter; the baseline agent is not looked into). The process's resident memory (VmRSS) is sampled every
``sample_every`` steps; the figure is its growth from step ``warmup`` to the end, since the first
thousands of steps still fill caches and allocator pools.
"""

import time
from pathlib import Path

import numpy as np

from ...systems.noise_injector import NoiseModel
from ..hierarchical_agent import HierarchicalAgent
from ..scenario import load_scenario
from .match import RunMatch

RSS_GROWTH_LIMIT_MB = 50.0  # the bound on growth after the warm-up


def resident_mb() -> float:
    """This process's resident set size [MB], from /proc (Linux)."""
    for line in Path("/proc/self/status").read_text().splitlines():
        if line.startswith("VmRSS:"):
            return int(line.split()[1]) / 1024.0
    raise RuntimeError("/proc/self/status has no VmRSS line: RSS sampling needs Linux")


def _diff_ik_failed_solves(agent) -> int:
    """The agent's DiffIk layer's count of failed QP solves since the agent's last reset."""
    layer = agent.systems.diff_ik
    status = layer.GetOutputPort("status").Eval(layer.GetMyContextFromRoot(agent.context))
    return int(status[2])


def RunSoak(
    *,
    steps: int = 45_000,
    seed: int = 0,
    warmup: int = 5_000,
    sample_every: int = 500,
    scenario: str = "iiwa_vs_iiwa",
    home: str = "hierarchical",
    away: str = "baseline",
    noise: bool = True,
    show_progress: bool = True,
) -> dict:
    """Plays the long game and returns its record: RSS samples and growth after ``warmup``,
    solver failures per side, the first non-finite state (None if none) and the match summary."""
    if not isinstance(steps, int) or steps < 1:
        raise ValueError(f"steps must be a positive integer, got {steps!r}")
    if not isinstance(warmup, int) or not 0 < warmup < steps:
        raise ValueError(f"warmup must be an integer in (0, steps = {steps}), got {warmup!r}")
    if not isinstance(sample_every, int) or sample_every < 1:
        raise ValueError(f"sample_every must be a positive integer, got {sample_every!r}")
    samples = [(0, resident_mb())]
    failures = {}
    last_count = {}
    non_finite = []

    def on_step(step, sim, players):
        world, context = sim.world, sim.context
        state = np.concatenate([world.puck_state(context)] + [world.robot_state(context, s) for s in world.sides])
        if not non_finite and not np.all(np.isfinite(state)):
            non_finite.append({"step": step, "state": [float(v) for v in state]})
        for side, agent in players.items():
            failures.setdefault(side, 0)
            if isinstance(agent, HierarchicalAgent):
                # the layer's counter restarts with each serve's agent reset
                count, before = _diff_ik_failed_solves(agent), last_count.get(side, 0)
                failures[side] += count - before if count >= before else count
                last_count[side] = count
        if step % sample_every == 0 or step in (warmup, steps):
            samples.append((step, resident_mb()))

    start = time.perf_counter()
    summary = RunMatch(
        load_scenario(scenario),
        {"home": home, "away": away},
        steps=steps,
        seed=seed,
        noise=NoiseModel() if noise else NoiseModel.off(),
        show_progress=show_progress,
        on_step=on_step,
    )
    wall = time.perf_counter() - start
    rss = dict(samples)
    end = max(rss)
    growth = rss[end] - rss[warmup] if warmup in rss else float("nan")
    return {
        "steps": summary["steps"],
        "seed": seed,
        "agents": summary["agents"],
        "rss_mb": {"start": rss[0], "at_warmup": rss.get(warmup), "end": rss[end], "max": max(rss.values())},
        "rss_growth_after_warmup_mb": growth,
        "rss_growth_limit_mb": RSS_GROWTH_LIMIT_MB,
        "warmup_steps": warmup,
        "rss_samples": [[step, mb] for step, mb in samples],
        "diff_ik_failed_steps": failures,
        "non_finite_state": non_finite[0] if non_finite else None,
        "agent_errors": summary["agent_errors"],
        "stopped": summary["stopped"],
        "late_steps": summary["late_steps"],
        "score": summary["score"],
        "penalty_points": summary["penalty_points"],
        "wall_time_s": wall,
        "control_steps_per_s": summary["control_steps_per_s"],
        "passed": bool(
            growth < RSS_GROWTH_LIMIT_MB
            and not non_finite
            and not any(failures.values())
            and summary["stopped"] is None
        ),
    }
