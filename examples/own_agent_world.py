"""Build a world from a scenario and drive it with a hand-written agent, then read the score.

The agent is a plain function of the robot's observation (SPEC section 5 layout, in the robot's
own frame) that returns the joint command ``[q_des; dq_des]``. Here it turns the planar arm's base
joint a little toward the puck's side of the table.

    python examples/own_agent_world.py --steps 250
"""

import argparse

import numpy as np

from airhockey.diagrams.scenario import load_scenario
from airhockey.diagrams.world import MakeWorld, WorldSimulation


def shadow_the_puck(observation: np.ndarray, q_home: np.ndarray) -> np.ndarray:
    """Home, with the base joint turned by up to 0.2 rad toward the puck's y."""
    puck_y = observation[1]
    q = q_home.copy()
    q[0] += float(np.clip(0.4 * puck_y, -0.2, 0.2))
    return np.concatenate([q, np.zeros_like(q)])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenario", default="planar")
    parser.add_argument("--steps", type=int, default=250, help="control steps of 20 ms")
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()

    world = MakeWorld(load_scenario(args.scenario))
    sim = WorldSimulation(world, seed=args.seed)
    q_home = world.robot("home").spec.q_home
    for _ in range(args.steps):
        command = shadow_the_puck(world.observation(sim.context, "home"), q_home)
        sim.step({"home": command})

    status = world.referee_status(sim.context)
    counts = world.contact_counts(sim.context)
    print(f"simulated {sim.time:.2f} s in {args.scenario!r}")
    print(
        f"score home {int(status['score_home'])} away {int(status['score_away'])}, "
        f"serves {int(status['serves'])}, rim bounces {counts['rim_bounces']}, mallet hits {counts['mallet_hits']}"
    )
    print("puck state", np.round(world.puck_state(sim.context), 3))


if __name__ == "__main__":
    main()
