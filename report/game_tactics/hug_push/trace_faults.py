"""Games of the game agent against the baseline, as `airhockey tournament` plays them (noise on,
game g with seed 1000 * SEED + g, our agent at home in even games), with the last 16 s before
each 15 s fault logged (the puck in T, both sides' skill or tactic, the referee's fault timer):

    python report/game_tactics/hug_push/trace_faults.py OUT.json GAMES [--seed S] [--steps N] [--hug-push-step none|M] [--only G,G,...]

``--hug-push-step none`` plays the agent with the tuned prepare push along a long rim (the agent
before PrepareConfig.hug_push_step); ``--only`` plays those of the first GAMES games alone. Two
games at a time; prints each game's goals and faults.
"""

import argparse
import dataclasses
import json
import multiprocessing
from pathlib import Path


def play(job) -> dict:
    g, seed, hug, steps = job
    from airhockey.diagrams.harness.match import RunMatch, agent_mode
    from airhockey.diagrams.hierarchical_agent import HierarchicalAgent, HierarchicalAgentConfig
    from airhockey.diagrams.scenario import load_scenario
    from airhockey.systems.noise_injector import NoiseModel

    config = HierarchicalAgentConfig()
    if hug != "shipped":
        prepare = dataclasses.replace(config.skills.prepare, hug_push_step=None if hug == "none" else float(hug))
        config = dataclasses.replace(config, skills=dataclasses.replace(config.skills, prepare=prepare))
    ours = "home" if g % 2 == 0 else "away"
    other = "away" if ours == "home" else "home"
    log, faults, last = [], [], {"home": 0, "away": 0}

    def on_step(k, sim, players):
        puck = sim.world.puck_state(sim.context)
        status = sim.world.referee_status(sim.context)
        log.append(
            [
                k,
                round(float(puck[0]), 4),
                round(float(puck[1]), 4),
                agent_mode(players[ours]),
                agent_mode(players[other]),
                round(float(status["fault_timer"]), 2),
            ]
        )
        del log[:-800]
        for side in last:
            if int(status[f"faults_{side}"]) != last[side]:
                last[side] = int(status[f"faults_{side}"])
                faults.append(
                    {
                        "step": k,
                        "given_by": "ours" if side == ours else "baseline",
                        "last_16_s": list(log) if side == ours else None,
                    }
                )

    agent = HierarchicalAgent("iiwa", 0.02, config)
    s = RunMatch(
        load_scenario("iiwa_vs_iiwa"),
        {ours: agent, other: "baseline"},
        steps=steps,
        seed=1000 * seed + g,
        noise=NoiseModel(),
        show_progress=False,
        on_step=on_step,
    )
    return {"game": g, "ours": ours, "goals": s["goals"], "faults": s["faults"], "fault_events": faults}


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("out", type=Path)
    p.add_argument("games", type=int)
    p.add_argument("--seed", type=int, default=1)
    p.add_argument("--steps", type=int, default=15000)
    p.add_argument("--hug-push-step", default="shipped")
    p.add_argument("--only", help="comma-separated game indices, each below GAMES")
    a = p.parse_args()
    chosen = range(a.games) if a.only is None else sorted({int(g) for g in a.only.split(",")})
    if any(not 0 <= g < a.games for g in chosen):
        p.error(f"--only names games outside 0 ... {a.games - 1}: {a.only}")
    with multiprocessing.get_context("spawn").Pool(2) as pool:
        games = pool.map(play, [(g, a.seed, a.hug_push_step, a.steps) for g in chosen])
    a.out.write_text(json.dumps({"seed": a.seed, "hug_push_step": a.hug_push_step, "games": games}))
    given = taken = goals_for = goals_against = 0
    for r in games:
        other = "away" if r["ours"] == "home" else "home"
        given += r["faults"][r["ours"]]
        taken += r["faults"][other]
        goals_for += r["goals"][r["ours"]]
        goals_against += r["goals"][other]
        print(f"game {r['game']} (ours {r['ours']}): goals {r['goals']}, faults {r['faults']}")
    print(f"goals {goals_for}-{goals_against}, faults given {given}, taken {taken}")


if __name__ == "__main__":
    main()
