"""Harvesting home-task starts: joint configurations visited while the skills play other tasks.

The seed trains the home skill from configurations the arm reaches in the other tasks.
``HarvestConfigurations`` runs the defend, counter-attack, hit and prepare skills on their seeded
task starts (SPEC section 7) in the noisy world and keeps the measured joint positions and
velocities every ``every`` control steps. ``airhockey harvest`` writes them to an ``.npz`` file
(``q``, ``v``, ``task``) that ``TaskEpisodes("home", starts=FILE)`` and the home env draw from.
"""

from pathlib import Path

import numpy as np

from ...systems.noise_injector import NoiseModel
from ..robots import robot_spec
from ..scenario import load_scenario
from ..simulate import progress
from .skill_rig import MakeSkillRig
from .task_episodes import LoadHarvest, TaskEpisodes  # noqa: F401  (LoadHarvest: the reader, kept here too)

SOURCE_TASKS = ("defend", "counter_attack", "hit", "prepare")


def HarvestConfigurations(
    *, episodes: int, kind: str = "iiwa", seed: int = 0, every: int = 10, steps: int = 150, show_progress: bool = True
) -> dict:
    if episodes < 1 or every < 1 or steps < 1:
        raise ValueError("episodes, every and steps must be >= 1")
    n = robot_spec(kind).num_joints
    qs, vs, tasks = [], [], []
    total = episodes * len(SOURCE_TASKS)
    done = 0
    for task_index, task in enumerate(SOURCE_TASKS):
        rig = MakeSkillRig(load_scenario(kind), task, noise=NoiseModel())
        gen = TaskEpisodes(task, kind, seed)
        for k in range(episodes):
            start = gen.start(k)
            rig.reset(seed * 100_003 + k, puck_state=start.puck)
            for step in range(1, steps + 1):
                rig.simulation.step()
                if step % every == 0:
                    x = rig.world.robot_state(rig.simulation.context, "home")
                    qs.append(x[:n].copy())
                    vs.append(x[n : 2 * n].copy())
                    tasks.append(task_index)
            done += 1
            if show_progress:
                progress(done / total, "harvest")
    return {"q": np.array(qs), "v": np.array(vs), "task": np.array(tasks), "tasks": np.array(SOURCE_TASKS)}


def WriteHarvest(data: dict, path: Path) -> Path:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    np.savez_compressed(path, **data)
    return path
