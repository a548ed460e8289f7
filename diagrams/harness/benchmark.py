"""The world benchmark: control steps per second with a hold-home agent in the loop."""

import statistics
import time

import numpy as np

from ..scenario import load_scenario
from ..simulate import AgentCommands, HoldHomeAgent, scenario_with_serve_speed
from ..world import MakeWorld, WorldSimulation

# SPEC section 12: the challenge's MuJoCo environment on a 2-core machine like ours, "hold home"
# column (control steps per second, single process). Quoted, not measured here.
CHALLENGE_HOLD_HOME = {
    "iiwa": ("7dof-defend", 189.0),
    "iiwa_vs_iiwa": ("7dof-hit (two iiwas)", 88.0),
    "planar": ("3dof-hit", 347.0),
}
# SPEC section 12, "baseline agent" columns: the tournament with both baseline agents (control
# steps/s and both agents' step), the 7dof-defend task with the agent (steps/s; an episode of 500
# steps at that rate is the episodes/s figure) and the 7dof-hit agent step.
CHALLENGE_MATCH = 71.0
CHALLENGE_MATCH_AGENTS_MS = 4.3
CHALLENGE_AGENT_STEP_MS = 2.9
CHALLENGE_DEFEND_STEPS = 133.0
EPISODE_STEPS = 500
# The speed targets (issue 33): quiet-machine medians.
TARGETS = {
    "match_control_steps_per_s": 500.0,
    "match_over_world": 0.6,
    "hierarchical_median_ms": 0.5,
    "hierarchical_p99_ms": 2.0,
    "env_steps_per_s": 1000.0,
    "defend_episodes_per_s": 4.0,
}
# Issue 31: the game tactics may add at most this to the agent's median step, and no step of the
# agent with them may take longer than the max (quiet machine).
TACTICS_EXTRA_MEDIAN_MS = 0.3
TACTICS_MAX_STEP_MS = 20.0


def BenchmarkScenario(name: str, *, steps: int, repeats: int, seed: int = 0) -> dict:
    """Runs ``repeats`` blocks of ``steps`` control steps and reports the median rate.

    The puck is served with a random speed in [1, 3] m/s so that rim bounces and mallet hits are in
    the measurement; each agent reads its observation every step.
    """
    if steps < 1 or repeats < 1:
        raise ValueError(f"bench needs steps >= 1 and repeats >= 1, got steps={steps}, repeats={repeats}")
    scenario = scenario_with_serve_speed(load_scenario(name), (1.0, 3.0))
    world = MakeWorld(scenario)
    sim = WorldSimulation(world, seed=seed)
    agents = {side: HoldHomeAgent(robot.hold_home_command) for side, robot in world.robots.items()}

    def run(n):
        for _ in range(n):
            sim.step(AgentCommands(world, sim.context, agents))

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
        result["challenge_reference"] = {
            "task": task,
            "control_steps_per_s": reference,
            "source": "SPEC section 12 (not measured in this run)",
        }
        result["speedup_vs_challenge_reference"] = median / reference
    return result


def _timed(fn, calls: int) -> dict:
    times = []
    for i in range(calls):
        start = time.perf_counter()
        fn(i)
        times.append(time.perf_counter() - start)
    ms = 1e3 * np.array(times)
    return {
        "median_ms": float(np.median(ms)),
        "p99_ms": float(np.percentile(ms, 99)),
        "max_ms": float(ms.max()),
        "calls": calls,
    }


def BenchmarkLayers(kind: str = "iiwa", calls: int = 500, seed: int = 0) -> dict:
    """Per-step cost (one 50 Hz control step) of each perception and safety layer.

    Each layer runs its step function on a realistic stream: the safety layers on random targets
    and actions (their own state carried over), the filter on a noisy bouncing puck.
    """
    from ...systems.atacom_layer import AtacomLayer
    from ...systems.diff_ik_constraint_layer import DiffIkConstraintLayer
    from ...systems.puck_impacts import ImpactLaw
    from ...systems.puck_kalman_filter import STATE_SIZE, PuckKalmanFilter

    if calls < 1:
        raise ValueError(f"layer benchmark needs calls >= 1, got {calls}")
    rng = np.random.default_rng(seed)
    results = {}
    ik = DiffIkConstraintLayer(kind, 0.02)
    n = ik.kinematics.n
    state = {"x": np.concatenate([ik.kinematics.spec.q_home, np.zeros(n), np.zeros(3)])}
    targets = rng.uniform([0.3, -0.8], [2.6, 0.8], size=(calls // 10 + 1, 2))

    def ik_step(i):
        state["x"] = ik.step(state["x"], targets[i // 10])

    results["diff_ik_constraint_layer"] = _timed(ik_step, calls)
    for mode in ("double_integrator", "single_integrator"):
        atacom = AtacomLayer(kind, 0.02, mode)
        state[mode] = np.concatenate([atacom.kinematics.spec.q_home, np.zeros(n), np.zeros(2)])
        actions = rng.uniform(-1, 1, size=(calls, n))

        def atacom_step(i, atacom=atacom, mode=mode):
            state[mode] = atacom.step(state[mode], actions[i])

        results[f"atacom_layer_{mode}"] = _timed(atacom_step, calls)
    kf = PuckKalmanFilter(num_joints=n, control_period=0.02)
    state["kf"] = np.zeros(STATE_SIZE)
    p, v = np.array([1.2, 0.0]), np.array([1.5, 2.0])
    zs = []
    for _ in range(calls):  # a puck bouncing between the long rims
        p = p + 0.02 * v
        if abs(p[1]) > 0.487:
            v[1] = -ImpactLaw().rim_e(float(np.hypot(*v))) * v[1]
            p[1] = np.clip(p[1], -0.487, 0.487)
        if p[0] > 2.3 or p[0] < 0.7:
            v[0] = -v[0]
        zs.append(np.array([p[0], p[1], 0.0]) + rng.normal(0, [0.005, 0.005, 0.008]))

    def kf_step(i):
        state["kf"] = kf.step(state["kf"], zs[i])

    results["puck_kalman_filter"] = _timed(kf_step, calls)
    return results


def BenchmarkMatch(steps: int = 1500, seed: int = 0) -> dict:
    """The agents' step cost measured inside a match (``airhockey play``'s loop): hierarchical
    (home) against baseline (away) in iiwa_vs_iiwa, noise on."""
    from .match import RunMatch

    if steps < 1:
        raise ValueError(f"match benchmark needs steps >= 1, got {steps}")
    summary = RunMatch(
        load_scenario("iiwa_vs_iiwa"),
        {"home": "hierarchical", "away": "baseline"},
        steps=steps,
        seed=seed,
        show_progress=False,
    )
    per_side = summary["agent_step_ms"]["per_side"]
    return {
        "steps": steps,
        "control_steps_per_s": summary["control_steps_per_s"],
        "hierarchical_step_ms": per_side["home"],
        "baseline_step_ms": per_side["away"],
        "targets": {
            "hierarchical_median_ms": TARGETS["hierarchical_median_ms"],
            "hierarchical_p99_ms": TARGETS["hierarchical_p99_ms"],
            "control_steps_per_s": TARGETS["match_control_steps_per_s"],
        },
    }


def BenchmarkEvaluationScaling(episodes: int = 8, workers=(1, 2), seed: int = 0) -> dict:
    """Episodes per second of ``Evaluate`` (hit, hierarchical agent, noise on) for each worker count."""
    import os

    from .evaluation import Evaluate

    rows = {}
    for w in workers:
        if w > (os.cpu_count() or 1):
            continue
        result = Evaluate("hit", agent="hierarchical", episodes=episodes, seed=seed, workers=w, show_progress=False)
        rows[str(w)] = {"episodes_per_s": result["episodes_per_s"], "wall_time_s": result["wall_time_s"]}
    base = rows.get("1", {}).get("episodes_per_s")
    for row in rows.values():
        row["speedup"] = row["episodes_per_s"] / base if base else None
    return {"episodes": episodes, "workers": rows, "cpu_count": os.cpu_count()}


def BenchmarkEvaluate(task: str = "defend", episodes: int = 6, seed: int = 0) -> dict:
    """Episodes per second of one worker of ``airhockey evaluate --task`` (hierarchical, noise on),
    the world and agent built before the clock starts, as in a long run."""
    from ...systems.noise_injector import NoiseModel
    from .evaluation import MakeTaskWorld, RunTaskEpisode, load_agent, task_opponent
    from .task_episodes import TaskEpisodes

    if episodes < 1:
        raise ValueError(f"evaluation benchmark needs episodes >= 1, got {episodes}")
    world, chain = MakeTaskWorld("iiwa", NoiseModel(), task_opponent(task, "iiwa", None))
    sim = WorldSimulation(world, seed=seed)
    agent = load_agent("hierarchical", "iiwa", world.control_period, task)
    starts = TaskEpisodes(task, "iiwa", seed)
    steps = 0
    start = time.perf_counter()
    for k in range(episodes):
        steps += RunTaskEpisode(sim, chain, agent, starts, k, seed)["length"]
    wall = time.perf_counter() - start
    return {
        "task": task,
        "episodes": episodes,
        "episodes_per_s": episodes / wall,
        "control_steps_per_s": steps / wall,
        "mean_episode_steps": steps / episodes,
    }


def _target_row(name, value, target, *, higher_is_better=True, challenge=None, world=None) -> dict:
    met = value >= target if higher_is_better else value <= target
    # How far off: the factor the figure must still improve by (1.0 when met).
    factor = (target / value if higher_is_better else value / target) if value > 0 else float("inf")
    row = {
        "figure": name,
        "value": value,
        "target": target,
        "met": bool(met),
        "missed_by": None if met else f"{100 * (factor - 1):.0f} % ({factor:.2f}x to go)",
    }
    if challenge is not None:
        row["vs_challenge"] = (value / challenge) if higher_is_better else (challenge / value)
    if world is not None:
        row["vs_world_alone"] = value / world
    return row


def without_game_tactics(config):
    """``config`` without the game tactics: no shot selection (the hit aims at the goal centre),
    no strike-posture pull (local or solved) in the skills' DiffIK, the tuned prepare push along a
    long rim, and SPEC section 11's switcher rules (no guard: home while the puck is the opponent's)."""
    import dataclasses

    skills = dataclasses.replace(
        config.skills,
        hit=dataclasses.replace(config.skills.hit, shot_selection=False),
        prepare=dataclasses.replace(config.skills.prepare, hug_push_step=None),
    )
    return dataclasses.replace(
        config,
        skills=skills,
        diff_ik=dataclasses.replace(
            config.diff_ik, strike_posture_gain=0.0, strike_posture_iterations={"iiwa": 0, "planar": 0}
        ),
        rules=dataclasses.replace(
            config.rules,
            slowing_damping_rate=None,
            allowed=tuple(name for name in config.rules.allowed if name != "guard"),
        ),
    )


def RecordMatchObservations(steps: int, seed: int = 0) -> list:
    """The home side's observations in a match of the shipped hierarchical agent (home) against the
    baseline (iiwa_vs_iiwa, noise on, ``seed``), with None where the match reset the agents (a
    serve): the inputs on which two versions of an agent can be timed in turn."""
    from ..hierarchical_agent import HierarchicalAgent
    from .match import RunMatch

    observations = []

    class Recording(HierarchicalAgent):
        def draw_action(self, observation):
            observations.append(np.array(observation, float))
            return super().draw_action(observation)

        def reset(self):
            if hasattr(self, "_steps"):
                observations.append(None)
            super().reset()

    RunMatch(
        load_scenario("iiwa_vs_iiwa"),
        {"home": Recording("iiwa"), "away": "baseline"},
        steps=steps,
        seed=seed,
        show_progress=False,
    )
    return observations


def TimeInTurn(agents: dict, observations: list, *, same_commands: bool = False) -> dict:
    """One pass of ``observations`` (None: reset) to every agent of ``agents`` ({name: agent}) in
    turn, the order reversed every step: {name: step times [s]}. With ``same_commands`` the agents'
    commands must be bit-identical at every step (two versions of one agent); ValueError if not."""
    times = {name: [] for name in agents}
    for agent in agents.values():
        agent.reset()
    names = list(agents)
    for k, observation in enumerate(observations):
        if observation is None:
            for agent in agents.values():
                agent.reset()
            continue
        commands = []
        for name in names if k % 2 == 0 else names[::-1]:
            start = time.perf_counter()
            commands.append(agents[name].draw_action(observation))
            times[name].append(time.perf_counter() - start)
        if same_commands and any(not np.array_equal(commands[0], c) for c in commands[1:]):
            raise ValueError(f"step {k}: the agents' commands differ")
    return times


def BenchmarkTactics(steps: int = 1500, repeats: int = 3, seed: int = 0) -> dict:
    """The game tactics' cost on the agent's step: the hierarchical agent as it ships and
    :func:`without_game_tactics`, timed on the same observations. The observations are the home
    side's in one match of the shipped agent against the baseline (iiwa_vs_iiwa, noise on,
    ``seed``); each pass replays them to both agents in turn, the order swapped every step, so
    that the machine's drift falls on both alike (two separate matches compare the machine's
    moments as much as the agents). Per agent: the median step of each pass, their median, the
    mean, and the largest step."""
    from ..hierarchical_agent import HierarchicalAgent, HierarchicalAgentConfig

    if steps < 1 or repeats < 1:
        raise ValueError(f"tactics benchmark needs steps >= 1 and repeats >= 1, got {steps} and {repeats}")
    period = 0.02
    variants = {
        "with_tactics": HierarchicalAgentConfig(),
        "without_tactics": without_game_tactics(HierarchicalAgentConfig()),
    }
    observations = RecordMatchObservations(steps, seed)
    agents = {name: HierarchicalAgent("iiwa", period, config) for name, config in variants.items()}
    medians = {name: [] for name in variants}
    means = {name: [] for name in variants}
    largest = {name: 0.0 for name in variants}
    for _ in range(repeats):
        times = TimeInTurn(agents, observations)
        for name in variants:
            medians[name].append(1e3 * statistics.median(times[name]))
            means[name].append(1e3 * statistics.fmean(times[name]))
            largest[name] = max(largest[name], 1e3 * max(times[name]))
    result = {
        name: {
            "median_ms": statistics.median(medians[name]),
            "medians_ms": medians[name],
            "mean_ms": statistics.median(means[name]),
            "max_ms": largest[name],
        }
        for name in variants
    }
    result["extra_median_ms"] = result["with_tactics"]["median_ms"] - result["without_tactics"]["median_ms"]
    # the mean counts the strikes' steps, where the shot selection and the posture pull work
    result["extra_mean_ms"] = result["with_tactics"]["mean_ms"] - result["without_tactics"]["mean_ms"]
    result["steps"] = steps
    result["repeats"] = repeats
    return result


def TargetTable(report: dict) -> list:
    """Each speed target against the same run's figures: met or missed by how much, the ratio to
    the challenge's SPEC section 12 figure (> 1: faster here) and to the world alone."""
    rows = []
    world = report.get("scenarios", {}).get("iiwa_vs_iiwa", {}).get("control_steps_per_s")
    match = report.get("match_agents")
    if match is not None:
        rate = match["control_steps_per_s"]
        rows.append(
            _target_row(
                "match control steps/s",
                rate,
                TARGETS["match_control_steps_per_s"],
                challenge=CHALLENGE_MATCH,
                world=world,
            )
        )
        if world:
            rows.append(_target_row("match / world alone (two iiwas)", rate / world, TARGETS["match_over_world"]))
        h = match["hierarchical_step_ms"]
        rows.append(
            _target_row(
                "hierarchical step median ms",
                h["median"],
                TARGETS["hierarchical_median_ms"],
                higher_is_better=False,
                challenge=CHALLENGE_AGENT_STEP_MS,
            )
        )
        rows.append(
            _target_row(
                "hierarchical step p99 ms",
                h["p99"],
                TARGETS["hierarchical_p99_ms"],
                higher_is_better=False,
                challenge=CHALLENGE_AGENT_STEP_MS,
            )
        )
    for name, r in (report.get("gym_envs") or {}).items():
        rows.append(
            _target_row(
                f"{name} env steps/s",
                r["env_steps_per_s"],
                TARGETS["env_steps_per_s"],
                challenge=CHALLENGE_DEFEND_STEPS,
            )
        )
    tactics = report.get("game_tactics")
    if tactics is not None:
        rows.append(
            _target_row(
                "game tactics' extra step median ms",
                tactics["extra_median_ms"],
                TACTICS_EXTRA_MEDIAN_MS,
                higher_is_better=False,
            )
        )
        rows.append(
            _target_row(
                "agent with tactics, largest step ms",
                tactics["with_tactics"]["max_ms"],
                TACTICS_MAX_STEP_MS,
                higher_is_better=False,
            )
        )
    evaluate = report.get("evaluate")
    if evaluate is not None:
        rows.append(
            _target_row(
                f"evaluate {evaluate['task']} episodes/s (1 worker)",
                evaluate["episodes_per_s"],
                TARGETS["defend_episodes_per_s"],
                challenge=CHALLENGE_DEFEND_STEPS / EPISODE_STEPS,
            )
        )
    return rows
