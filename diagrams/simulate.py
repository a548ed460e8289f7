"""RunSimulation: the world with every robot holding home while the referee serves the puck."""

import dataclasses
import json
import sys
import time
from pathlib import Path

import numpy as np

from ..systems.referee import RefereeEvent
from .scenario import Scenario
from .world import MakeWorld, WorldSimulation


def late_step_command(agent, previous) -> np.ndarray:
    """The command the world uses after a late agent step (SPEC section 8): ``previous``
    (``[q; dq]``, the command used at the step before) with its velocity zeroed. An agent that has
    ``command_replaced`` (the hierarchical agent) is told, so that its layers continue from it."""
    previous = np.asarray(previous, float)
    n = len(previous) // 2
    command = np.concatenate([previous[:n], np.zeros(n)])
    hook = getattr(agent, "command_replaced", None)
    if hook is not None:
        hook(command)
    return command


class HoldHomeAgent:
    """The trivial agent: always commands its robot's home configuration at rest."""

    def __init__(self, hold_command: np.ndarray):
        self._command = np.asarray(hold_command, float).copy()

    def reset(self) -> None:
        pass

    def draw_action(self, observation: np.ndarray) -> np.ndarray:
        return self._command


def AgentCommands(world, context, agents: dict) -> dict:
    """Each agent's command for its robot's current observation: {side: [q_des; dq_des]}."""
    return {side: agent.draw_action(world.observation(context, side)) for side, agent in agents.items()}


def progress(fraction: float, label: str, stream=sys.stderr) -> None:
    """A one-line progress bar on stderr (only when it is a terminal)."""
    if not stream.isatty():
        return
    width = 30
    filled = int(round(width * fraction))
    stream.write(f"\r{label} [{'#' * filled}{'.' * (width - filled)}] {100 * fraction:5.1f}%")
    if fraction >= 1.0:
        stream.write("\n")
    stream.flush()


def MakeReplayMeshcat():
    """A Meshcat for a recorded replay, looking at the table from above the home side's right corner."""
    from pydrake.geometry import Meshcat

    meshcat = Meshcat()
    meshcat.SetCameraPose([-1.6, -1.9, 1.6], [0.0, 0.0, 0.0])
    meshcat.SetProperty("/Grid", "visible", False)
    meshcat.SetProperty("/Axes", "visible", False)
    return meshcat


def WriteReplay(world, meshcat, html) -> Path:
    """Ends the world's recording and writes it as a self-contained HTML replay."""
    world.visualizer.StopRecording()
    world.visualizer.PublishRecording()
    html = Path(html)
    html.write_text(meshcat.StaticHtml())
    return html


def RunSimulation(
    scenario: Scenario, *, duration: float, seed: int, html: Path | None = None, show_progress: bool = True
) -> dict:
    """Simulates ``duration`` seconds and returns the JSON-ready summary.

    Every robot holds home (a HoldHomeAgent in the loop, fed its observation each control step);
    the referee serves with the scenario's serve rules. With ``html`` a self-contained Meshcat replay
    is written there.
    """
    if not (duration > 0 and np.isfinite(duration)):
        raise ValueError(f"duration must be a positive number of seconds, got {duration!r}")
    if duration < scenario.control_period:
        raise ValueError(
            f"duration must be at least one control period ({scenario.control_period} s), got {duration!r}"
        )
    meshcat = MakeReplayMeshcat() if html is not None else None
    world = MakeWorld(scenario, meshcat=meshcat)
    sim = WorldSimulation(world, seed=seed)
    agents = {side: HoldHomeAgent(robot.hold_home_command) for side, robot in world.robots.items()}
    steps = int(round(duration / scenario.control_period))
    events = []
    if world.visualizer is not None:
        world.visualizer.StartRecording()
    start = time.perf_counter()
    for k in range(steps):
        _, serve = sim.step(AgentCommands(world, sim.context, agents))
        if serve is not None:
            after = world.referee_status(sim.context)
            events.append(
                {
                    "time": round(after["last_event_time"], 6),
                    "event": RefereeEvent(int(after["last_event"])).name.lower(),
                    "serve": [round(float(v), 6) for v in serve[[0, 1, 3, 4]]],
                }
            )
        if show_progress and (k + 1) % max(1, steps // 50) == 0:
            progress((k + 1) / steps, "simulate")
    wall = time.perf_counter() - start
    if world.visualizer is not None:
        WriteReplay(world, meshcat, html)

    status = world.referee_status(sim.context)
    counts = world.contact_counts(sim.context)
    summary = {
        "scenario": scenario.name,
        "seed": seed,
        "duration_s": steps * scenario.control_period,
        "control_steps": steps,
        "goals": {"home": int(status["goals_home"]), "away": int(status["goals_away"])},
        "score": {"home": int(status["score_home"]), "away": int(status["score_away"])},
        "faults": {"home": int(status["faults_home"]), "away": int(status["faults_away"])},
        "stalls": int(status["stalls"]),
        "out_of_table": int(status["out_of_table"]),
        "serves": int(status["serves"]),
        "bounces": {"rim": counts["rim_bounces"], "mallet": counts["mallet_hits"]},
        "events": events,
        "final_state": {
            "time": sim.time,
            "puck": [float(v) for v in world.puck_state(sim.context)],
            "robots": {
                side: {
                    "q": [float(v) for v in world.robot_state(sim.context, side)[: robot.num_joints]],
                    "v": [float(v) for v in world.robot_state(sim.context, side)[robot.num_joints :]],
                }
                for side, robot in world.robots.items()
            },
        },
        "wall_time_s": wall,
        "control_steps_per_s": steps / wall,
        "real_time_factor": steps * scenario.control_period / wall,
    }
    if html is not None:
        summary["html"] = str(html)
    return summary


def WriteJson(data: dict, path: Path) -> None:
    Path(path).write_text(json.dumps(data, indent=2) + "\n")


def scenario_with_serve_speed(scenario: Scenario, speed: tuple[float, float] | None) -> Scenario:
    """A copy of ``scenario`` whose serves have a random speed in ``speed`` (None keeps it)."""
    if speed is None:
        return scenario
    referee = dataclasses.replace(scenario.referee, serve_speed=[float(speed[0]), float(speed[1])])
    return dataclasses.replace(scenario, referee=referee).validate()
