"""Plug your own agent into a match (``RunMatch``, the tournament rules of SPEC section 8).

An agent is any object with ``reset()`` and ``draw_action(observation) -> [q_des; dq_des]``; a
side can also be named (``"hierarchical"``, ``"baseline"``, ``"hold"``).

    python examples/match_own_agent.py --steps 100 --opponent hold
"""

import argparse
import json

import numpy as np

from airhockey.diagrams.harness.match import RunMatch
from airhockey.diagrams.robots import robot_spec
from airhockey.diagrams.scenario import load_scenario


class SwayingAgent:
    """Holds the iiwa's home posture and sways the base joint slowly (a stand-in for your policy)."""

    def __init__(self, control_period: float = 0.02):
        self._q_home = robot_spec("iiwa").q_home
        self._dt = control_period
        self._t = 0.0

    def reset(self) -> None:
        self._t = 0.0

    def draw_action(self, observation: np.ndarray) -> np.ndarray:
        self._t += self._dt
        q = self._q_home.copy()
        q[0] += 0.1 * np.sin(2.0 * np.pi * 0.25 * self._t)
        dq = np.zeros_like(q)
        dq[0] = 0.1 * 2.0 * np.pi * 0.25 * np.cos(2.0 * np.pi * 0.25 * self._t)
        return np.concatenate([q, dq])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=100, help="control steps of 20 ms")
    parser.add_argument("--opponent", default="hold", help="hierarchical, baseline or hold")
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()

    summary = RunMatch(
        load_scenario("iiwa_vs_iiwa"),
        {"home": SwayingAgent(), "away": args.opponent},
        steps=args.steps,
        seed=args.seed,
        show_progress=False,
    )
    print(json.dumps({key: summary[key] for key in ("steps", "score", "winner", "penalty_points")}))


if __name__ == "__main__":
    main()
