"""The evaluation harness: an agent on the tasks of SPEC section 7, scored like the challenge (section 6).

``Evaluate(task, agent=..., episodes=N)`` plays N seeded episodes of one task with a whole agent
(a plain object with ``reset()`` and ``draw_action(observation)``) in the noisy world: the
single-robot world, or for the 7-DoF hit task by default the two-robot world with the scripted
figure-8 opponent on the away side (SPEC section 7; the agent then gets the 23-value observation).
The same initial states for every agent (``TaskEpisodes``), the ConstraintMonitor's violations and
penalty points per episode (with the computation-time rule on the measured agent step), success
with a Wilson 95 % interval, penalty scaled to 1000 episodes and its deployability class. Episodes
run in worker processes (by default one per idle core); each builds its own world and agent from
picklable arguments, and the result does not depend on the number of workers.
"""

import importlib
import importlib.util
import math
import multiprocessing
import os
import pickle
import time
from pathlib import Path

import numpy as np

from ...systems.constraint_monitor import VIOLATION_TYPES
from ...systems.figure_eight_opponent import FigureEightOpponent
from ...systems.noise_injector import NoiseModel
from ..agent_chain import MakeNoisyWorld
from ..baseline_agent import BaselineAgent, BaselineAgentConfig
from ..hierarchical_agent import HierarchicalAgent, HierarchicalAgentConfig
from ..robots import robot_spec
from ..scenario import load_scenario
from ..simulate import HoldHomeAgent, MakeReplayMeshcat, WriteReplay, late_step_command, progress
from ..world import WorldSimulation
from .episode_records import EpisodeRecords, append_record
from .match import RunMatch
from .strikes import StrikeRecorder, strike_summary
from .task_episodes import HORIZON, TASKS, TaskEpisodes

BUILTIN_AGENTS = ("hierarchical", "baseline", "hold", "hierarchical-full", "baseline-full")
STEP_DEADLINE = 0.02  # [s] a slower agent step: the previous command, at rest (SPEC section 8)
# A worker costs a process start and its own world and agent (seconds): below this many episodes
# each, a second worker does not pay for itself.
EPISODES_PER_WORKER = 25


def idle_cores() -> int:
    """The cores this process may run on, less those other processes keep busy (the 1-minute load
    average, this process counted as one); at least 1. A core shared with another job gives a
    worker no speed-up."""
    try:
        cores = len(os.sched_getaffinity(0))
    except AttributeError:  # not on Linux
        cores = os.cpu_count() or 1
    try:
        busy = max(0.0, os.getloadavg()[0] - 1.0)
    except (AttributeError, OSError):
        busy = 0.0
    return max(1, min(cores, int(cores - busy + 0.5)))


def _picklable(*objects) -> bool:
    try:
        pickle.dumps(objects)
    except (pickle.PicklingError, AttributeError, TypeError):
        return False
    return True


def default_workers(jobs: int, jobs_per_worker: int = 1) -> int:
    """Workers for ``jobs`` independent jobs: one per idle core, with at least ``jobs_per_worker`` jobs each."""
    return max(1, min(idle_cores(), jobs // max(1, jobs_per_worker)))


def wilson_interval(successes: int, n: int, z: float = 1.959964) -> tuple[float, float]:
    """The Wilson score interval of a success rate (95 % by default)."""
    if n == 0:
        return (0.0, 1.0)
    p = successes / n
    centre = (p + z * z / (2 * n)) / (1 + z * z / n)
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / (1 + z * z / n)
    return (max(0.0, centre - half), min(1.0, centre + half))


def deployability(points_per_1000: float) -> str:
    """SPEC section 6: <= 500 deployable, <= 1500 improvable, else not deployable."""
    if points_per_1000 <= 500:
        return "deployable"
    if points_per_1000 <= 1500:
        return "improvable"
    return "not deployable"


def load_agent(spec: str, kind: str, control_period: float = 0.02, task: str | None = None):
    """An agent by name (``hierarchical``, ``baseline``, ``hold``) or by path.

    With ``task``, the built-in agents are configured for that task's evaluation: they use only the
    task's skills (tactics), as the challenge scores one task at a time; ``hierarchical-full`` and
    ``baseline-full`` keep every skill.

    A path is ``FILE.py`` or ``package.module``, optionally ``:callable``; the callable (default
    ``make_agent``) is called with the robot kind and returns an object with ``reset()`` and
    ``draw_action(observation)``.
    """
    if callable(spec):
        return spec(kind)
    if spec in ("hierarchical", "hierarchical-full"):
        return HierarchicalAgent(
            kind, control_period, HierarchicalAgentConfig.for_task(None if spec.endswith("-full") else task)
        )
    if spec in ("baseline", "baseline-full"):
        return BaselineAgent(
            kind, control_period, BaselineAgentConfig.for_task(None if spec.endswith("-full") else task)
        )
    if spec == "hold":
        spec_ = robot_spec(kind)
        return HoldHomeAgent(np.concatenate([spec_.q_home, np.zeros(spec_.num_joints)]))
    target, _, attr = spec.partition(":")
    attr = attr or "make_agent"
    if target.endswith(".py"):
        path = Path(target)
        if not path.is_file():
            raise ValueError(f"agent file {target!r} does not exist")
        module_spec = importlib.util.spec_from_file_location(path.stem, path)
        module = importlib.util.module_from_spec(module_spec)
        module_spec.loader.exec_module(module)
    else:
        try:
            module = importlib.import_module(target)
        except ImportError as e:
            raise ValueError(
                f"agent {spec!r} is neither {list(BUILTIN_AGENTS)} nor an importable module: {e}"
            ) from None
    factory = getattr(module, attr, None)
    if not callable(factory):
        raise ValueError(f"agent {spec!r}: {target} has no callable {attr!r}")
    agent = factory(kind)
    for method in ("reset", "draw_action"):
        if not callable(getattr(agent, method, None)):
            raise ValueError(f"agent {spec!r} has no {method}() method")
    return agent


def task_opponent(task: str, kind: str, opponent: bool | None) -> bool:
    """Whether a task's evaluation has the figure-8 opponent: by default the 7-DoF hit task's
    (SPEC section 7); asked for elsewhere it is a ValueError."""
    if opponent is None:
        return task == "hit" and kind == "iiwa"
    if opponent and (task != "hit" or kind != "iiwa"):
        raise ValueError(
            f"the figure-8 opponent belongs to the 7-DoF hit task (SPEC section 7), not to {task!r} on the {kind}"
        )
    return bool(opponent)


def MakeTaskWorld(kind: str, noise: NoiseModel, opponent: bool = False, meshcat=None, agent_state: bool = False):
    """(world, home chain) of a task evaluation: the single-robot world, or with ``opponent`` the
    two-robot world with the FigureEightOpponent driving the away iiwa. The agent filters the
    noisy observation itself, so the chain has no agent state unless ``agent_state`` asks for it."""
    if not opponent:
        world, chains = MakeNoisyWorld(load_scenario(kind), noise, meshcat=meshcat, agent_state=agent_state)
        return world, chains["home"]
    scenario = load_scenario("iiwa_vs_iiwa")
    scripted = {"away": FigureEightOpponent(scenario.control_period, name="away_figure_eight_opponent")}
    world, chains = MakeNoisyWorld(scenario, noise, meshcat=meshcat, scripted=scripted, agent_state=agent_state)
    return world, chains["home"]


def StartTaskEpisode(sim: WorldSimulation, chain, start, episode_seed: int) -> None:
    """Resets the world with ``episode_seed`` and places a task start (puck, and the robot of the
    chain's side when the start gives one); the chain's filter starts over from there."""
    sim.reset(episode_seed)
    if start.q is not None:
        sim.world.SetRobotState(sim.context, chain.side, start.q, start.v)
    sim.world.SetPuckState(sim.context, start.puck)
    if chain.filter is not None:
        chain.filter.Reset(chain.filter.GetMyMutableContextFromRoot(sim.context))


def RunTaskEpisode(
    sim: WorldSimulation,
    chain,
    agent,
    episodes,
    k: int,
    seed: int,
    *,
    fixed_step_time: float | None = None,
    on_step=None,
) -> dict:
    """Plays episode ``k`` of a task (``episodes``: a ``TaskEpisodes``) with ``agent``; returns its
    record. The episode's world seed is ``seed * 100_003 + k``. The agent's step is timed for the
    computation rule, or taken as ``fixed_step_time`` [s] (a run that must not depend on the
    machine's load, e.g. a PGPE fitness); ``step_times`` holds the measured times either way.
    ``on_step(step, context)`` is called after each step. ``opponent_touches`` counts the control
    periods in which the away robot's mallet struck the puck (0 without an away robot)."""
    world = sim.world
    side = chain.side
    observation = world.diagram.GetOutputPort(f"{side}_noisy_observation")
    step_time = world.diagram.GetInputPort(f"{side}_agent_step_time")
    n = world.robot(side).num_joints
    StartTaskEpisode(sim, chain, episodes.start(k), seed * 100_003 + k)
    context = sim.context
    agent.reset()
    serves = world.referee_status(context)["serves"]
    touches = world.contact_counts(context)["mallet_hits_by_side"].get("away", 0)
    previous = None
    times = []
    success = False
    strikes = StrikeRecorder(world, side, context)
    for step in range(1, HORIZON + 1):
        t0 = time.perf_counter()
        command = np.asarray(agent.draw_action(observation.Eval(context)), float).reshape(-1)
        measured = time.perf_counter() - t0
        elapsed = measured if fixed_step_time is None else fixed_step_time
        times.append(measured)
        if elapsed > STEP_DEADLINE and previous is not None:
            command = late_step_command(agent, previous)
        previous = command
        step_time.FixValue(context, [elapsed])
        sim.step({side: command})
        strikes.observe(context)
        if on_step is not None:
            on_step(step, context)
        status = world.referee_status(context)
        ended, success = episodes.status(
            world.puck_state(context),
            goals_for=status["goals_home"],
            goals_against=status["goals_away"],
            reset=status["serves"] > serves,
            q=world.robot_state(context, side)[:n],
            steps=step,
        )
        if ended:
            break
    report = chain.constraint_report(context)
    touches = world.contact_counts(context)["mallet_hits_by_side"].get("away", 0) - touches
    return {
        "episode": int(k),
        "success": bool(success),
        "length": step,
        "opponent_touches": int(touches),
        "penalty_points": float(report.penalty_points),
        "violated": {name: bool(report.violated[name]) for name in VIOLATION_TYPES},
        "computation_penalty": float(report.computation_penalty),
        "step_times": times,
    } | strikes.record()


def _run_episodes(args) -> list[dict]:
    """Worker: episodes ``indices`` of one task; returns one record per episode."""
    task, kind, agent_spec, indices, seed, noise_on, show, episodes, fixed_step_time, opponent, *sink = args
    world, chain = MakeTaskWorld(kind, NoiseModel() if noise_on else NoiseModel.off(), opponent)
    sim = WorldSimulation(world, seed=seed)
    agent = load_agent(agent_spec, kind, world.control_period, task)
    episodes = episodes or TaskEpisodes(task, kind, seed)
    records = []
    for count, k in enumerate(indices):
        records.append(RunTaskEpisode(sim, chain, agent, episodes, k, seed, fixed_step_time=fixed_step_time))
        if sink and sink[0] is not None:  # kept as it goes, for --resume
            append_record(sink[0], records[-1])
        if show:
            progress((count + 1) / len(indices), f"evaluate {task}")
    return records


def Evaluate(
    task: str,
    *,
    agent: str = "hierarchical",
    kind: str = "iiwa",
    episodes: int = 100,
    seed: int = 0,
    noise: bool = True,
    workers: int | None = None,
    show_progress: bool = True,
    task_episodes=None,
    fixed_step_time: float | None = None,
    opponent: bool | None = None,
    records_file=None,
    resume: bool = False,
) -> dict:
    """Scores ``agent`` on ``task`` over ``episodes`` seeded episodes; returns the JSON-ready result.

    ``agent`` is a name or path (see ``load_agent``) or a picklable factory ``kind -> agent``.
    ``task_episodes`` replaces the task's start generator (an object like ``TaskEpisodes``; tests
    use it for controlled cases). ``fixed_step_time`` [s] replaces the measured agent step in the
    computation rule, so that the episodes do not depend on the machine's load (a late step
    reuses the previous command, and a loaded machine makes some); the step times reported stay
    the measured ones. ``opponent``: the figure-8 opponent on the away side (default: on for the
    7-DoF hit task, the only task that has it; False gives the single-robot hit task). The result's
    ``opponent_touches`` counts the episodes in which its mallet struck the puck.

    ``records_file``: each episode's record is appended there as it finishes (JSON Lines, see
    ``episode_records``); with ``resume`` the episodes already in it are not played again, and the
    result equals an uninterrupted run's but for the timings (``wall_time_s``, ``episodes_per_s``,
    the agent step times of the episodes played in each part) and ``episodes_resumed``. A file
    written with other arguments is refused.

    ``workers``: processes playing the episodes; None (the default) takes one per idle core, with
    at least ``EPISODES_PER_WORKER`` episodes each. The result does not depend on it.
    """
    if task not in TASKS:
        raise ValueError(f"unknown task {task!r}; expected one of {list(TASKS)}")
    if kind not in ("iiwa", "planar"):
        raise ValueError(f"unknown robot {kind!r}; expected 'iiwa' or 'planar'")
    if task == "prepare" and kind != "iiwa":
        raise ValueError("the prepare task is 7-DoF only (SPEC section 7)")
    if not isinstance(episodes, int) or episodes < 1:
        raise ValueError(f"episodes must be a positive integer, got {episodes!r}")
    if workers is not None and (not isinstance(workers, int) or workers < 1):
        raise ValueError(f"workers must be a positive integer, got {workers!r}")
    if fixed_step_time is not None and not (math.isfinite(fixed_step_time) and fixed_step_time > 0.0):
        raise ValueError(f"fixed_step_time must be None or a positive number of seconds, got {fixed_step_time!r}")
    opponent = task_opponent(task, kind, opponent)
    load_agent(agent, kind, task=task)  # fail early on a bad agent, in this process
    store = _episode_records(
        records_file,
        resume,
        task=task,
        robot=kind,
        agent=agent,
        episodes=episodes,
        seed=seed,
        noise=noise,
        fixed_step_time=fixed_step_time,
        task_episodes=task_episodes,
        opponent=opponent,
    )
    done = store.done if store is not None else {}
    sink = str(store.path) if store is not None else None
    start = time.perf_counter()
    indices = [k for k in range(episodes) if k not in done]
    if workers is None:
        # a local agent factory or episode generator cannot reach a worker process: play here
        workers = default_workers(len(indices), EPISODES_PER_WORKER) if _picklable(agent, task_episodes) else 1
    elif workers > 1 and not _picklable(agent, task_episodes):
        raise ValueError(
            f"workers={workers} needs an agent and task_episodes that pickle (a name, a path or a "
            f"module-level factory); {agent!r} or {task_episodes!r} does not: use workers=1"
        )
    if not indices:
        records = []
    elif workers == 1:
        records = _run_episodes(
            (task, kind, agent, indices, seed, noise, show_progress, task_episodes, fixed_step_time, opponent, sink)
        )
    else:
        chunks = [indices[i::workers] for i in range(workers)]
        jobs = [
            (task, kind, agent, chunk, seed, noise, False, task_episodes, fixed_step_time, opponent, sink)
            for chunk in chunks
            if chunk
        ]
        with multiprocessing.get_context("spawn").Pool(len(jobs)) as pool:
            records = [r for part in pool.map(_run_episodes, jobs) for r in part]
    records = sorted(records + list(done.values()), key=lambda r: r["episode"])
    wall = time.perf_counter() - start
    successes = sum(r["success"] for r in records)
    points = sum(r["penalty_points"] for r in records)
    per_1000 = points * 1000.0 / episodes
    ms = 1e3 * np.concatenate([r["step_times"] for r in records])
    return {
        "task": task,
        "robot": kind,
        "agent": agent if isinstance(agent, str) else getattr(agent, "__name__", repr(agent)),
        "episodes": episodes,
        "seed": seed,
        "noise": noise,
        "opponent": opponent,
        "opponent_touches": sum(r["opponent_touches"] > 0 for r in records),
        "fixed_step_time": fixed_step_time,
        "success_rate": successes / episodes,
        "success_ci95": list(wilson_interval(successes, episodes)),
        "penalty_points": points,
        "penalty_points_per_1000": per_1000,
        "deployability": deployability(per_1000),
        "violations": {name: sum(r["violated"][name] for r in records) for name in VIOLATION_TYPES}
        | {"computation_time": sum(r["computation_penalty"] > 0 for r in records)},
        "agent_step_ms": {
            "mean": float(ms.mean()),
            "median": float(np.median(ms)),
            "p99": float(np.percentile(ms, 99)),
            "max": float(ms.max()),
        },
        "agent_step_ms_histogram": _histogram(ms),
        "episode_length": {
            "mean": float(np.mean([r["length"] for r in records])),
            "max": int(max(r["length"] for r in records)),
        },
        "workers": workers,
        "wall_time_s": wall,
        "episodes_per_s": episodes / wall,
        "successes": [r["episode"] for r in records if r["success"]],
        "strikes": strike_summary(records),
        "records_file": sink,
        "episodes_resumed": len(done),
    }


def _episode_records(path, resume: bool, *, task_episodes, **arguments):
    """The run's EpisodeRecords at ``path`` (None without one), keyed by the arguments that fix
    its episodes' results."""
    if path is None:
        if resume:
            raise ValueError("resume needs a records file (records_file; on the command line --json or --records)")
        return None
    if not isinstance(arguments["agent"], str) or task_episodes is not None:
        raise ValueError(
            "a records file needs the agent given by name or path and the task's own starts: "
            "a factory or a task_episodes object cannot be checked on resume"
        )
    return EpisodeRecords(path, arguments, resume)


def _histogram(ms: np.ndarray) -> dict:
    edges = np.concatenate([np.arange(0.0, 5.0001, 0.1), [np.inf]])
    counts, _ = np.histogram(ms, bins=edges)
    return {"edges_ms": [float(e) for e in edges[:-1]] + ["inf"], "counts": [int(c) for c in counts]}


def ReplayEpisode(
    task: str,
    html: Path,
    *,
    agent: str = "hierarchical",
    kind: str = "iiwa",
    episode: int = 0,
    seed: int = 0,
    noise: bool = True,
    opponent: bool | None = None,
) -> Path:
    """One episode of ``task`` recorded as a self-contained Meshcat replay (``opponent``: as in
    :func:`Evaluate`)."""
    opponent = task_opponent(task, kind, opponent)
    meshcat = MakeReplayMeshcat()
    world, chain = MakeTaskWorld(kind, NoiseModel() if noise else NoiseModel.off(), opponent, meshcat=meshcat)
    sim = WorldSimulation(world, seed=seed)
    player = load_agent(agent, kind, world.control_period, task)
    episodes = TaskEpisodes(task, kind, seed)
    StartTaskEpisode(sim, chain, episodes.start(episode), seed * 100_003 + episode)
    player.reset()
    observation = world.diagram.GetOutputPort("home_noisy_observation")
    n = robot_spec(kind).num_joints
    serves = world.referee_status(sim.context)["serves"]
    world.visualizer.StartRecording()
    for step in range(1, HORIZON + 1):
        sim.step({"home": player.draw_action(observation.Eval(sim.context))})
        status = world.referee_status(sim.context)
        ended, _ = episodes.status(
            world.puck_state(sim.context),
            goals_for=status["goals_home"],
            goals_against=status["goals_away"],
            reset=status["serves"] > serves,
            q=world.robot_state(sim.context, "home")[:n],
            steps=step,
        )
        if ended:
            break
    return WriteReplay(world, meshcat, html)


def Tournament(
    *,
    games: int,
    steps: int = 45_000,
    ours: str = "hierarchical",
    opponent: str = "baseline",
    seed: int = 0,
    noise: bool = True,
    workers: int | None = None,
    show_progress: bool = True,
    step_deadline: float = STEP_DEADLINE,
) -> dict:
    """Games under SPEC section 8, ``ours`` against ``opponent``, sides alternating (ours at home
    in even games). Per game and in the totals, from ``ours``' point of view: goals for and
    against, and shots on goal for and against (``match.ShotCounter``: strikes whose free path
    enters the goal mouth). ``workers``: games in parallel; None (the default) plays one per
    idle core. The result does not depend on it. ``step_deadline``: RunMatch's late-step rule."""
    if not isinstance(games, int) or games < 1:
        raise ValueError(f"games must be a positive integer, got {games!r}")
    if workers is None:
        workers = default_workers(games)
    if not isinstance(workers, int) or workers < 1:
        raise ValueError(f"workers must be a positive integer, got {workers!r}")
    jobs = [(g, steps, ours, opponent, seed, noise, step_deadline) for g in range(games)]
    start = time.perf_counter()
    if workers == 1:
        results = []
        for i, job in enumerate(jobs):
            results.append(_play_game(job))
            if show_progress:
                progress((i + 1) / games, "tournament")
    else:
        with multiprocessing.get_context("spawn").Pool(min(workers, games)) as pool:
            results = pool.map(_play_game, jobs)
    wins = sum(r["result"] == "win" for r in results)
    draws = sum(r["result"] == "draw" for r in results)
    losses = sum(r["result"] == "loss" for r in results)
    totals = {"wins": wins, "draws": draws, "losses": losses, "win_rate": wins / games}
    for key in ("goals_for", "goals_against", "shots_for", "shots_against"):
        totals[key] = sum(r[key] for r in results)
    totals["goals_per_game"] = {"for": totals["goals_for"] / games, "against": totals["goals_against"] / games}
    totals["home_share"] = float(np.mean([r["home_share"] for r in results]))
    totals["guard_share"] = float(np.mean([r["guard_share"] for r in results]))
    totals["puck_on_our_half"] = float(np.mean([r["puck_on_our_half"] for r in results]))
    totals["home_share_puck_on_our_half"] = float(np.mean([r["home_share_puck_on_our_half"] for r in results]))
    totals["faults_for"] = sum(r["faults_for"] for r in results)
    totals["faults_against"] = sum(r["faults_against"] for r in results)
    totals["drawn_on_our_penalty"] = sum(r["drawn_on_penalty"]["ours"] for r in results)
    return {
        "ours": ours,
        "opponent": opponent,
        "games": results,
        "steps_per_game": steps,
        "seed": seed,
        "noise": noise,
        "totals": totals,
        "wall_time_s": time.perf_counter() - start,
    }


def _play_game(job) -> dict:
    g, steps, ours, opponent, seed, noise, step_deadline = job
    our_side = "home" if g % 2 == 0 else "away"
    other = "away" if our_side == "home" else "home"
    summary = RunMatch(
        load_scenario("iiwa_vs_iiwa"),
        {our_side: ours, other: opponent},
        steps=steps,
        seed=seed * 1000 + g,
        noise=NoiseModel() if noise else NoiseModel.off(),
        show_progress=False,
        step_deadline=step_deadline,
    )
    result = "draw" if summary["winner"] == "draw" else ("win" if summary["winner"] == our_side else "loss")
    keep = (
        "score",
        "goals",
        "shots_on_goal",
        "faults",
        "winner",
        "penalty_points",
        "penalty_limit",
        "violation_steps",
        "blocks_with_violation",
        "agent_step_ms",
        "skill_steps",
        "skill_steps_by_puck_half",
    )
    keep += ("agent_errors", "stopped")  # failed agent steps (RunMatch): played as late steps
    ours_view = {
        "goals_for": summary["goals"][our_side],
        "goals_against": summary["goals"][other],
        "shots_for": summary["shots_on_goal"][our_side],
        "shots_against": summary["shots_on_goal"][other],
        "shot_speed_for": summary["shot_speeds"][our_side],
        "shot_speed_against": summary["shot_speeds"][other],
    }
    steps_by_skill = summary["skill_steps"][our_side]
    ours_view["home_share"] = steps_by_skill.get("HOME", 0) / max(1, sum(steps_by_skill.values()))
    # With guard on (an option) the agent waits in front of its goal where SPEC section 11's rules
    # wait at home: the two shares together are the time spent waiting.
    ours_view["guard_share"] = steps_by_skill.get("GUARD", 0) / max(1, sum(steps_by_skill.values()))
    # Where the puck lay: the share of steps on our half, and our HOME share of those steps (on
    # the opponent's half the switcher's rules send us home, or with guard on to guard).
    own = summary["skill_steps_by_puck_half"][our_side]["own"]
    ours_view["puck_on_our_half"] = sum(own.values()) / max(1, sum(steps_by_skill.values()))
    ours_view["home_share_puck_on_our_half"] = own.get("HOME", 0) / max(1, sum(own.values()))
    ours_view["faults_for"] = summary["faults"][our_side]  # 15 s faults given away by us
    ours_view["faults_against"] = summary["faults"][other]
    # a goal lead that the penalty rule turned into a draw (SPEC section 8)
    score = summary["score"]
    ours_view["drawn_on_penalty"] = {
        "ours": result == "draw" and score[our_side] > score[other],
        "theirs": result == "draw" and score[other] > score[our_side],
    }
    return {"game": g, "our_side": our_side, "result": result} | ours_view | {key: summary[key] for key in keep}
