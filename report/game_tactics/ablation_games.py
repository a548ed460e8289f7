"""Games of the game's agent with config fields overridden from the ABLATION environment variable
(JSON, as ``ablation_agent.py`` reads it), for the paired game figures of README.md:

    ABLATION='{"diff_ik": {"strike_posture_iterations": 0, "reach": 1.32}}' \\
        python report/game_tactics/ablation_games.py OUT.json GAMES [baseline] [--first K]

Plays GAMES games of 15 000 steps (noise on; game g has seed g, our agent at home in even games;
the games are K .. K + GAMES - 1, K 0 unless given)
against the same agent, or with ``baseline`` against the BaselineAgent, two at a time, and
prints each game's goals, shots on goal, shot speeds and faults (by the side that gave them).
"""

import json
import multiprocessing
import os
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).parent))
os.environ["ABLATION_TASK"] = "full"


def play(job) -> dict:
    g, opponent = job
    from ablation_agent import make_agent

    from airhockey.diagrams.harness.match import RunMatch
    from airhockey.diagrams.scenario import load_scenario
    from airhockey.systems.noise_injector import NoiseModel

    ours = "home" if g % 2 == 0 else "away"
    other = "away" if ours == "home" else "home"
    agents = {ours: make_agent("iiwa"), other: make_agent("iiwa") if opponent == "ours" else "baseline"}
    s = RunMatch(load_scenario("iiwa_vs_iiwa"), agents, steps=15000, seed=g, noise=NoiseModel(), show_progress=False)
    keep = ("goals", "shots_on_goal", "shot_speeds", "faults", "skill_steps")
    return {"game": g, "ours": ours, **{k: s[k] for k in keep}}


def main() -> None:
    args = sys.argv[1:]
    first = 0
    if len(args) >= 2 and args[-2] == "--first":
        first, args = int(args[-1]), args[:-2]
    if len(args) not in (2, 3) or (len(args) == 3 and args[2] != "baseline"):
        sys.exit(__doc__)
    out, games = Path(args[0]), int(args[1])
    opponent = "baseline" if len(args) == 3 else "ours"
    with multiprocessing.get_context("spawn").Pool(2) as pool:
        results = pool.map(play, [(g, opponent) for g in range(first, first + games)])
    out.write_text(json.dumps({"ablation": os.environ.get("ABLATION", "{}"), "opponent": opponent, "games": results}))
    for r in results:
        speeds = {side: round(v["median"], 2) for side, v in r["shot_speeds"].items()}
        print(
            f"game {r['game']} (ours {r['ours']}): goals {r['goals']}, shots {r['shots_on_goal']}, "
            f"median shot speed {speeds}, faults {r['faults']}"
        )
    print(f"goals per game: {sum(sum(r['goals'].values()) for r in results) / games:.2f}")


if __name__ == "__main__":
    main()
