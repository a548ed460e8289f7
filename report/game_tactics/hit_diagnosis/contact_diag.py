"""Where the hit task's strikes meet the puck: for each of the first N episodes (seed 0, noise on,
the figure-8 opponent, the hit task's agent, the agent's step taken as 1 ms) one line with the
direction from the puck to the goal's centre ("want"), the hit skill's last planned strike
direction ("plan"), the mallet-to-puck direction one control step before the first contact
("normal"), the puck's direction 5 steps after it ("went"), all in degrees in R, and the ee's
offset from the planned strike line at the last planned step [mm]:

    python report/game_tactics/hit_diagnosis/contact_diag.py 40
"""

import math
import sys

import numpy as np

from airhockey.diagrams.harness.evaluation import MakeTaskWorld, RunTaskEpisode
from airhockey.diagrams.harness.task_episodes import TaskEpisodes
from airhockey.diagrams.hierarchical_agent import HierarchicalAgent, HierarchicalAgentConfig
from airhockey.diagrams.world import WorldSimulation
from airhockey.systems.noise_injector import NoiseModel
from airhockey.systems.robot_frame import BASE_X
from airhockey.systems.skill import Skill


def degrees(v) -> float:
    return math.degrees(math.atan2(v[1], v[0]))


def main(episodes: int, seed: int = 0) -> None:
    world, chain = MakeTaskWorld("iiwa", NoiseModel(), opponent=True)
    sim = WorldSimulation(world, seed=seed)
    agent = HierarchicalAgent("iiwa", world.control_period, HierarchicalAgentConfig.for_task("hit"))
    tasks = TaskEpisodes("hit", "iiwa", seed)
    hit = agent.systems.skills[Skill.HIT]
    frame = world.robot("home").frame
    goal = np.array([BASE_X + 0.974, 0.0])
    for k in range(episodes):
        seen = {"hits": None, "plan": None, "last": None, "contact": None, "after": None}

        def on_step(step, context):
            hits = world.contact_counts(context)["mallet_hits_by_side"].get("home", 0)
            state = world.puck_state(context)
            puck = frame.point_to_robot(np.array([state[0], state[1], 0.0]))[:2]
            ee = world.ee_position(context, "home")[:2]
            hit_context = hit.GetMyContextFromRoot(agent.context)
            point = hit.GetOutputPort("strike_point").Eval(hit_context).copy()
            direction = hit.GetOutputPort("strike_direction").Eval(hit_context).copy()
            if seen["hits"] is None:
                seen["hits"] = hits
            if seen["contact"] is None and hits > seen["hits"]:
                seen["contact"] = (step, seen["last"], seen["plan"])
            elif seen["contact"] is not None and seen["after"] is None and step >= seen["contact"][0] + 5:
                seen["after"] = frame.vector_to_robot(np.array([state[3], state[4], 0.0]))[:2]
            if np.all(np.isfinite(point)) and np.linalg.norm(direction) > 0:
                seen["plan"] = (point, direction, ee)
            seen["last"] = (puck, ee)

        record = RunTaskEpisode(sim, chain, agent, tasks, k, seed, fixed_step_time=0.001, on_step=on_step)
        if seen["contact"] is None or seen["after"] is None or seen["contact"][2] is None:
            print(k, record["success"], record["opponent_touches"], "no strike contact")
            continue
        _, (puck, ee), (point, direction, ee_planned) = seen["contact"]
        off = ee_planned - point
        lateral = float(-off[0] * direction[1] + off[1] * direction[0])
        print(
            k,
            record["success"],
            record["opponent_touches"],
            f"want {degrees(goal - puck):.1f} plan {degrees(direction):.1f} normal {degrees(puck - ee):.1f} "
            f"went {degrees(seen['after']):.1f} | ee off the plan line {1000 * lateral:.1f} mm",
            flush=True,
        )


if __name__ == "__main__":
    main(int(sys.argv[1]) if len(sys.argv) > 1 else 40)
