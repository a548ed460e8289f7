"""HOME from the arm states where it began in games, replayed with and without the joint-space mode.

    python report/game_tactics/home_joint_space/home_from_game_starts.py harvest STARTS.json [SEEDS]
    python report/game_tactics/home_joint_space/home_from_game_starts.py replay STARTS.json OUT.json

``harvest`` plays games of 15 000 steps against the BaselineAgent (noise on, the game agent as it
ships; game g has seed g, ours at home in even games; SEEDS defaults to 8,9,14,6) and keeps our
robot's (q, v) at every HOME that began with the ee more than 5 cm from home, with the skill before
it. ``replay`` runs the home skill alone (the skill rig, noise on, the shipped residual policy) for
10 s from each of them, with ``ReturnHomeConfig.joint_space_beyond`` as shipped and with None, and
prints the steps until the skill's end (ee within 5 cm of home) and the episodes with a violation.
"""

import json
import sys

import numpy as np


def harvest(path: str, seeds: list[int]) -> None:
    from airhockey.diagrams.harness.match import RunMatch, agent_mode
    from airhockey.diagrams.scenario import load_scenario
    from airhockey.systems.noise_injector import NoiseModel

    rows = []
    for g in seeds:
        ours = "home" if g % 2 == 0 else "away"
        other = "away" if ours == "home" else "home"
        last = {"mode": None}

        def on_step(k, sim, players, g=g, ours=ours, last=last):
            mode, world = agent_mode(players[ours]), sim.world
            ee = world.ee_position(sim.context, ours)
            if mode == "HOME" and last["mode"] not in (None, "HOME") and np.hypot(ee[0] - 0.65, ee[1]) > 0.05:
                state = world.robot_state(sim.context, ours)
                rows.append({"game": g, "step": k, "before": last["mode"], "q": state.tolist()})
            last["mode"] = mode

        agents = {ours: "hierarchical", other: "baseline"}
        summary = RunMatch(
            load_scenario("iiwa_vs_iiwa"),
            agents,
            steps=15000,
            seed=g,
            noise=NoiseModel(),
            show_progress=False,
            on_step=on_step,
        )
        print(
            f"game {g} (ours {ours}): goals {summary['goals']}, faults {summary['faults']}, {len(rows)} starts so far"
        )
    with open(path, "w") as f:
        json.dump(rows, f)


def replay(path: str, out: str) -> None:
    from airhockey.diagrams.harness.skill_rig import MakeSkillRig
    from airhockey.diagrams.harness.task_episodes import HOME_TASK_PUCK
    from airhockey.diagrams.scenario import load_scenario
    from airhockey.diagrams.skills import SkillConfigs
    from airhockey.systems.noise_injector import NoiseModel
    from airhockey.systems.return_home_skill import ReturnHomeConfig

    with open(path) as f:
        rows = json.load(f)
    result = {}
    for beyond in (ReturnHomeConfig().joint_space_beyond, None):
        configs = SkillConfigs(home=ReturnHomeConfig(joint_space_beyond=beyond))
        rig = MakeSkillRig(load_scenario("iiwa"), "home", noise=NoiseModel(), configs=configs)
        done_steps, violated = [], 0
        for i, row in enumerate(rows):
            state = np.array(row["q"])
            rig.reset(i, puck_state=HOME_TASK_PUCK, q=state[:7], v=state[7:])
            done = None
            for k in range(1, 501):
                rig.simulation.step()
                if rig.done():
                    done = k
                    break
            done_steps.append(done)
            violated += any(rig.chain.constraint_report(rig.simulation.context).violated.values())
        steps = np.array([500 if d is None else d for d in done_steps], float)
        key = f"joint_space_beyond={beyond}"
        result[key] = {
            "starts": len(rows),
            "not_home_in_10_s": sum(d is None for d in done_steps),
            "done_step_median": float(np.median(steps)),
            "done_step_mean": float(np.mean(steps)),
            "done_step_p90": float(np.percentile(steps, 90)),
            "done_step_max": float(np.max(steps)),
            "episodes_with_violation": int(violated),
            "done_steps": done_steps,
        }
        print(key, {k: v for k, v in result[key].items() if k != "done_steps"})
    with open(out, "w") as f:
        json.dump(result, f)


if __name__ == "__main__":
    if len(sys.argv) >= 3 and sys.argv[1] == "harvest":
        harvest(sys.argv[2], [int(s) for s in (sys.argv[3] if len(sys.argv) > 3 else "8,9,14,6").split(",")])
    elif len(sys.argv) == 4 and sys.argv[1] == "replay":
        replay(sys.argv[2], sys.argv[3])
    else:
        sys.exit(__doc__)
