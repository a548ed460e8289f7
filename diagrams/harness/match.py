"""A match: two agents (plain objects) play in the noisy world under the tournament rules (SPEC section 8).

``RunMatch`` steps the world one control period at a time. Each side's agent reads its noisy
observation (the NoiseInjector's, in the challenge layout of its own frame) and returns
``[q_des; dq_des]``; its step is timed, and a step slower than ``step_deadline`` makes the world
reuse the previous command with its velocity zeroed (SPEC section 8). The ConstraintMonitor scores
every 500-step block; a side's penalty is the sum over blocks. The winner has the higher score,
but only if its penalty sum is at most 1.5 per block; otherwise the match is a draw.

An agent that fails a step (``draw_action`` raises, or returns a command that is not 2n finite
values) is treated as late at that step: the world uses the previous command at rest, so it never
receives a non-finite command and one bad step cannot end a tournament game. The summary's
``agent_errors`` counts such steps per side with the first one's step and message. After
``max_agent_errors_in_a_row`` failed steps in a row (the agent is broken, not unlucky) the match
stops: ``stopped`` names the side, the step and the last error, and the summary covers the steps
played.

``diagrams/match_diagram.py: MakeMatchDiagram`` builds the same match with both agents embedded
in one diagram, for ``airhockey graph --agents``.
"""

import math
import time
from collections import Counter
from pathlib import Path

import numpy as np

from ...systems.constraint_monitor import VIOLATION_TYPES
from ...systems.noise_injector import NoiseModel
from ...systems.table_geometry import TableGeometry, shot_on_goal
from ..agent_chain import MakeNoisyWorld
from ..baseline_agent import BaselineAgent
from ..hierarchical_agent import HierarchicalAgent
from ..scenario import Scenario
from ..simulate import HoldHomeAgent, MakeReplayMeshcat, WriteReplay, late_step_command, progress
from ..world import WorldSimulation
from .strikes import percentiles

AGENTS = ("hierarchical", "baseline", "hold")
BLOCK_STEPS = 500
PENALTY_PER_BLOCK = 1.5
# One second of play: a robot held at rest that long has lost its agent, not a step.
MAX_AGENT_ERRORS_IN_A_ROW = 50
# Colours of the skill marker in the replay (r, g, b).
SKILL_COLOURS = {
    "HOME": (0.6, 0.6, 0.6),
    "HIT": (0.9, 0.1, 0.1),
    "PREPARE": (0.95, 0.6, 0.1),
    "DEFEND": (0.1, 0.3, 0.9),
    "COUNTER_ATTACK": (0.6, 0.1, 0.8),
    "GUARD": (0.1, 0.7, 0.6),
    "INIT": (0.6, 0.6, 0.6),
    "READY": (0.6, 0.6, 0.6),
    "SMASH": (0.9, 0.1, 0.1),
}


def MakeAgent(name: str, kind: str, control_period: float, hold_command=None):
    """A plain-object agent by name: ``hierarchical``, ``baseline`` or ``hold`` (holds home)."""
    if name == "hierarchical":
        return HierarchicalAgent(kind, control_period)
    if name == "baseline":
        return BaselineAgent(kind, control_period)
    if name == "hold":
        return HoldHomeAgent(hold_command)
    raise ValueError(f"unknown agent {name!r}; expected one of {list(AGENTS)}")


def agent_mode(agent) -> str:
    """What the agent is doing now: its skill or tactic name."""
    if isinstance(agent, HierarchicalAgent):
        return agent.active_skill.name
    if isinstance(agent, BaselineAgent):
        return agent.active_tactic.name
    return "HOLD"


def draw_checked(agent, observation, size: int):
    """(command, None) for a good step of ``agent``, or (None, why) when ``draw_action`` raised or
    its command is not ``size`` finite values."""
    try:
        raw = agent.draw_action(observation)
    except Exception as e:  # any failure of the agent's code is its step's failure, not the match's
        return None, f"draw_action raised {type(e).__name__}: {e}"
    try:
        command = np.asarray(raw, float).reshape(-1)
    except (TypeError, ValueError) as e:
        return None, f"command is not an array of numbers ({type(raw).__name__}: {e})"
    if command.shape != (size,):
        return None, f"command has shape {command.shape}, expected ({size},)"
    bad = np.flatnonzero(~np.isfinite(command))
    if bad.size:
        return None, f"command has non-finite entries at {bad.tolist()}"
    return command, None


class ShotCounter:
    """Shots on goal per side, counted once per strike.

    A *strike* is a run of consecutive control steps each of which has a mallet hit (any mallet)
    or a reversal of the puck's x velocity (a nonzero x velocity whose sign differs from the
    previous step's). At every step of a strike the puck's free path is checked with
    :func:`shot_on_goal` (straight, damped, long-rim bounces, no mallet in the way); a path into the
    away goal is a shot by home, one into the home goal a shot by away, and a strike counts at most
    one shot per side.
    """

    def __init__(self, table: TableGeometry, damping_rate: float, rim_restitution: float, rim_tangential_ratio: float):
        self._law = dict(
            table=table,
            damping_rate=damping_rate,
            rim_restitution=rim_restitution,
            rim_tangential_ratio=rim_tangential_ratio,
        )
        self.shots = {"home": 0, "away": 0}
        self.speeds = {"home": [], "away": []}  # the puck's speed [m/s] at the step each shot was counted
        self._vx = 0.0
        self._hits = None
        self._counted = set()  # the sides credited in the current strike

    @classmethod
    def for_world(cls, world, context, table: TableGeometry) -> "ShotCounter":
        """A counter with the world's puck law in ``context``: its damping rate (damping over the
        puck's mass), rim restitution and tangential ratio."""
        physics = world.puck_physics(context)
        mass = world.plant.GetBodyByName("puck", world.puck_instance).default_mass()
        return cls(
            table,
            damping_rate=physics["linear_damping"] / mass,
            rim_restitution=physics["rim_restitution"],
            rim_tangential_ratio=physics["rim_tangential_ratio"],
        )

    @property
    def law(self) -> dict:
        """The puck law the free paths follow: damping rate, rim restitution and tangential ratio."""
        return {k: v for k, v in self._law.items() if k != "table"}

    def update(self, puck, mallet_hits: int) -> None:
        """One control step: the puck (T) after it, and the world's mallet hit count so far."""
        vx = float(puck[3])
        hit = self._hits is not None and mallet_hits > self._hits
        reversed_ = vx != 0.0 and self._vx != 0.0 and (vx > 0) != (self._vx > 0)
        self._hits, self._vx = mallet_hits, (vx if vx != 0.0 else self._vx)
        if not (hit or reversed_):
            self._counted.clear()
            return
        goal = shot_on_goal(puck, **self._law)
        side = {1: "home", -1: "away"}.get(goal)
        if side is not None and side not in self._counted:
            self.shots[side] += 1
            self.speeds[side].append(math.hypot(float(puck[3]), float(puck[4])))
            self._counted.add(side)


def winner(score: dict, penalty: dict, blocks: int) -> str:
    """SPEC section 8: the higher score wins if its penalty sum is within 1.5 per block; else a draw."""
    if score["home"] == score["away"]:
        return "draw"
    leader = "home" if score["home"] > score["away"] else "away"
    return leader if penalty[leader] <= PENALTY_PER_BLOCK * blocks else "draw"


class SkillMarkers:
    """A sphere per side beside the table whose colour shows the active skill in the replay."""

    def __init__(self, meshcat, sides):
        from pydrake.geometry import Rgba, Sphere

        self._meshcat = meshcat
        self._last = {}
        self._shots = set()
        for side in sides:
            x = -1.2 if side == "home" else 1.2
            for mode, rgb in SKILL_COLOURS.items():
                path = f"/skills/{side}/{mode}"
                meshcat.SetObject(path, Sphere(0.06), Rgba(*rgb, 1.0))
                from pydrake.math import RigidTransform

                meshcat.SetTransform(path, RigidTransform([x, -0.75, 0.15]))
                meshcat.SetProperty(path, "visible", False, 0.0)

    def show_shot(self, side: str, aim_T, t: float) -> None:
        """A small sphere at the aim point (table frame T) of the side's chosen shot, hidden
        while it has none."""
        from pydrake.geometry import Rgba, Sphere
        from pydrake.math import RigidTransform

        path = f"/shots/{side}"
        if side not in self._shots:
            self._meshcat.SetObject(path, Sphere(0.025), Rgba(1.0, 0.85, 0.1, 0.9))
            self._shots.add(side)
        visible = aim_T is not None
        if visible:
            self._meshcat.SetTransform(path, RigidTransform([float(aim_T[0]), float(aim_T[1]), 0.02]), t)
        self._meshcat.SetProperty(path, "visible", visible, t)

    def show(self, side: str, mode: str, t: float) -> None:
        if self._last.get(side) == mode or mode not in SKILL_COLOURS:
            return
        if side in self._last:
            self._meshcat.SetProperty(f"/skills/{side}/{self._last[side]}", "visible", False, t)
        self._meshcat.SetProperty(f"/skills/{side}/{mode}", "visible", True, t)
        self._last[side] = mode


def RunMatch(
    scenario: Scenario,
    agents: dict,
    *,
    steps: int = 3000,
    seed: int = 0,
    noise: NoiseModel = NoiseModel(),
    html: Path | None = None,
    step_deadline: float = 0.02,
    show_progress: bool = True,
    max_agent_errors_in_a_row: int = MAX_AGENT_ERRORS_IN_A_ROW,
    on_step=None,
) -> dict:
    """Plays ``steps`` control steps; ``agents`` maps each side to an agent name (see MakeAgent)
    or a plain object with ``reset()`` and ``draw_action(observation)``. Returns the summary.

    A failed agent step (it raises, or its command is not 2n finite values) is played as a late
    step, the previous command at rest, and counted in ``agent_errors`` (per side: ``count`` and
    the ``first`` failure's ``step`` and ``message``); after ``max_agent_errors_in_a_row`` failures
    of one side in a row the match stops and ``stopped`` says where and why (else it is None);
    ``steps`` in the summary is then the steps played. ``on_step(step, sim, players)`` is called
    after each world step (``step`` counts from 1)."""
    if not isinstance(steps, int) or steps < 1:
        raise ValueError(f"steps must be a positive integer, got {steps!r}")
    if not isinstance(max_agent_errors_in_a_row, int) or max_agent_errors_in_a_row < 1:
        raise ValueError(f"max_agent_errors_in_a_row must be a positive integer, got {max_agent_errors_in_a_row!r}")
    meshcat = MakeReplayMeshcat() if html is not None else None
    # The agents filter their noisy observations themselves: the chains need no agent state.
    world, chains = MakeNoisyWorld(scenario, noise, meshcat=meshcat, agent_state=False)
    missing = set(world.sides) - set(agents)
    if missing or set(agents) - set(world.sides):
        raise ValueError(f"agents must name exactly the sides {world.sides}, got {sorted(agents)}")
    T = world.control_period
    players = {}
    names = {}
    for side, agent in agents.items():
        robot = world.robot(side)
        if isinstance(agent, str):
            names[side] = agent
            agent = MakeAgent(agent, robot.spec.kind, T, robot.hold_home_command)
        else:
            names[side] = type(agent).__name__
        players[side] = agent
    sim = WorldSimulation(world, seed=seed)
    for agent in players.values():
        agent.reset()
    observation_ports = {side: world.diagram.GetOutputPort(f"{side}_noisy_observation") for side in world.sides}
    time_ports = {side: world.diagram.GetInputPort(f"{side}_agent_step_time") for side in world.sides}
    markers = SkillMarkers(meshcat, world.sides) if meshcat is not None else None
    if world.visualizer is not None:
        world.visualizer.StartRecording()
    step_times = {side: [] for side in world.sides}
    modes = {side: Counter() for side in world.sides}
    # the same steps split by where the puck lay: on that side's own half or the other's
    modes_by_half = {side: {"own": Counter(), "other": Counter()} for side in world.sides}
    own_half_sign = {"home": -1.0, "away": 1.0}  # the home robot defends T x < 0
    transitions = {side: Counter() for side in world.sides}
    last_mode = {side: None for side in world.sides}
    late = {side: 0 for side in world.sides}
    previous = {side: world.robot(side).hold_home_command.copy() for side in world.sides}
    agent_errors = {side: {"count": 0, "first": None} for side in world.sides}
    errors_in_a_row = {side: 0 for side in world.sides}
    stopped = None
    penalty = {side: 0.0 for side in world.sides}
    violations = {side: {name: 0 for name in VIOLATION_TYPES} for side in world.sides}
    block_violations = {side: {name: 0 for name in VIOLATION_TYPES} for side in world.sides}
    blocks = 0
    shots = ShotCounter.for_world(world, sim.context, scenario.table.geometry())
    start = time.perf_counter()
    played = 0
    for k in range(steps):
        commands = {}
        for side, agent in players.items():
            observation = observation_ports[side].Eval(sim.context)
            t0 = time.perf_counter()
            command, error = draw_checked(agent, observation, len(previous[side]))
            elapsed = time.perf_counter() - t0
            step_times[side].append(elapsed)
            if error is not None:  # a failed step: as a late one, the previous command at rest
                agent_errors[side]["count"] += 1
                if agent_errors[side]["first"] is None:
                    agent_errors[side]["first"] = {"step": k + 1, "message": error}
                errors_in_a_row[side] += 1
                if errors_in_a_row[side] >= max_agent_errors_in_a_row and stopped is None:
                    stopped = {
                        "side": side,
                        "step": k + 1,
                        "reason": f"the {side} agent ({names[side]}) failed {errors_in_a_row[side]} steps "
                        f"in a row, the last at step {k + 1}: {error}",
                    }
                command = late_step_command(agent, previous[side])
            elif elapsed > step_deadline:  # too slow: the previous command, at rest
                errors_in_a_row[side] = 0
                late[side] += 1
                command = late_step_command(agent, previous[side])
            else:
                errors_in_a_row[side] = 0
            previous[side] = command
            commands[side] = command
            time_ports[side].FixValue(sim.context, [elapsed])
            mode = agent_mode(agent)
            modes[side][mode] += 1
            if last_mode[side] is not None and mode != last_mode[side]:
                transitions[side][f"{last_mode[side]}->{mode}"] += 1
            last_mode[side] = mode
            if markers is not None:
                markers.show(side, mode, sim.time)
                shot = getattr(agent, "shot", None)
                aim = None
                if mode == "HIT" and shot is not None and np.all(np.isfinite(shot["aim"])):
                    aim = world.robot(side).frame.point_to_table(shot["aim"])
                markers.show_shot(side, aim, sim.time)
        _, serve = sim.step(commands)
        played = k + 1
        puck = world.puck_state(sim.context)
        shots.update(puck, world.mallet_hit_count(sim.context))
        for side in players:
            half = "own" if own_half_sign[side] * puck[0] > 0.0 else "other"
            modes_by_half[side][half][last_mode[side]] += 1
        if serve is not None:  # the robots went home with the serve: the agents start over
            for agent in players.values():
                agent.reset()
        if on_step is not None:
            on_step(k + 1, sim, players)
        if (k + 1) % BLOCK_STEPS == 0 or k + 1 == steps or stopped is not None:
            blocks += 1
            for side, chain in chains.items():
                report = chain.constraint_report(sim.context)
                penalty[side] += report.penalty_points
                for name in VIOLATION_TYPES:
                    violations[side][name] += report.violation_steps[name]
                    block_violations[side][name] += report.violated[name]
                chain.monitor.Reset(chain.monitor.GetMyMutableContextFromRoot(sim.context))
        if stopped is not None:
            break
        if show_progress and (k + 1) % max(1, steps // 50) == 0:
            progress((k + 1) / steps, "play")
    wall = time.perf_counter() - start
    if world.visualizer is not None:
        WriteReplay(world, meshcat, html)
    status = world.referee_status(sim.context)
    score = {"home": int(status["score_home"]), "away": int(status["score_away"])}
    ms = {side: np.asarray(t) * 1e3 for side, t in step_times.items()}
    counts = world.contact_counts(sim.context)
    summary = {
        "scenario": scenario.name,
        "seed": seed,
        "steps": played,
        "steps_requested": steps,
        "agents": names,
        "noise": noise.enabled,
        "score": score,
        "goals": {"home": int(status["goals_home"]), "away": int(status["goals_away"])},
        "shots_on_goal": dict(shots.shots),
        "shot_speeds": {side: percentiles(shots.speeds[side]) for side in shots.speeds},
        "faults": {"home": int(status["faults_home"]), "away": int(status["faults_away"])},
        "winner": winner(score, penalty, blocks),
        "penalty_points": {side: float(p) for side, p in penalty.items()},
        "penalty_blocks": blocks,
        "penalty_limit": PENALTY_PER_BLOCK * blocks,
        "violation_steps": violations,
        "blocks_with_violation": block_violations,
        "skill_steps": {side: dict(modes[side]) for side in world.sides},
        "skill_steps_by_puck_half": {
            side: {half: dict(counts) for half, counts in modes_by_half[side].items()} for side in world.sides
        },
        "skill_transitions": {side: dict(transitions[side]) for side in world.sides},
        "agent_step_ms": {
            "median": float(np.median(np.concatenate(list(ms.values())))),
            "max": float(max(t.max() for t in ms.values())),
            "per_side": {
                side: {"median": float(np.median(t)), "p99": float(np.percentile(t, 99)), "max": float(t.max())}
                for side, t in ms.items()
            },
        },
        "late_steps": late,
        "agent_errors": agent_errors,
        "stopped": stopped,
        "serves": int(status["serves"]),
        "stalls": int(status["stalls"]),
        "out_of_table": int(status["out_of_table"]),
        "bounces": {"rim": counts["rim_bounces"], "mallet": counts["mallet_hits"]},
        "wall_time_s": wall,
        "control_steps_per_s": played / wall,
    }
    if html is not None:
        summary["html"] = str(html)
    return summary
