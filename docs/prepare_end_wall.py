"""The prepare task's agent (noise off, the shipped tuning off) on back-band pucks that start
under 1 cm off our end wall, with the PrepareConfig fields given on the command line. Run:
``.venv/bin/python docs/prepare_end_wall.py "end_touch_gap=0.03" "end_touch_gap=0.03, end_tilt_deg=45, end_tilt_y=0.0"``;
the figures are in docs/experiments.md ("systems/prepare_skill.py", ``end_touch_gap``).
"""

import dataclasses
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))

from test_skills import play_task_episode  # noqa: E402

from airhockey.diagrams.agent_chain import MakeNoisyWorld  # noqa: E402
from airhockey.diagrams.hierarchical_agent import HierarchicalAgent, HierarchicalAgentConfig  # noqa: E402
from airhockey.diagrams.scenario import load_scenario  # noqa: E402
from airhockey.diagrams.task_episodes import TaskEpisodes, TaskStart  # noqa: E402
from airhockey.diagrams.world import WorldSimulation  # noqa: E402
from airhockey.systems.noise_injector import NoiseModel  # noqa: E402
from airhockey.systems.prepare_skill import PrepareConfig  # noqa: E402

STARTS = [(-0.935, -0.18), (-0.935, 0.30)]  # T; a puck against the wall has x_T -0.942


class FixedStarts(TaskEpisodes):
    def start(self, k):
        return TaskStart(np.array([*STARTS[k], 0.0, 0.0, 0.0, 0.0]))


def main(fields: list[str]) -> None:
    world, chains = MakeNoisyWorld(load_scenario("iiwa"), NoiseModel.off())
    sim = WorldSimulation(world, seed=0)
    episodes = FixedStarts("prepare", "iiwa", 0)
    for text in fields:
        values = {}
        for item in filter(None, (part.strip() for part in text.split(","))):
            name, value = item.split("=")
            values[name.strip()] = None if value.strip() == "None" else float(value)
        config = HierarchicalAgentConfig.for_task("prepare")
        skills = dataclasses.replace(config.skills, prepare=PrepareConfig(**values), use_shipped_theta=False)
        agent = HierarchicalAgent("iiwa", world.control_period, dataclasses.replace(config, skills=skills))
        for k, start in enumerate(STARTS):
            record, end = play_task_episode(world, sim, chains["home"], agent, episodes, k)
            print(f"{text}: start {start} success {record['success']}, puck last at T {np.round(end, 3)}", flush=True)


if __name__ == "__main__":
    main(sys.argv[1:] or ["end_touch_gap=None", "end_touch_gap=0.03"])
