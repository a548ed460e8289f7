"""The hit task's agent, logging the hit skill's chosen shot at every HIT step (one JSON line per
episode, written at the next reset, to SHOT_LOG):

    SHOT_LOG=shots.jsonl airhockey evaluate --task hit --episodes 200 --seed 0 --fixed-step-ms 1 \
        --workers 1 --agent report/game_tactics/hit_diagnosis/shot_logger.py --json hit200.json

Line 0 is the reset at construction (empty); line i + 1 is episode i; the last episode is not
written. ``summarise_shots.py`` joins them with the episode records.
"""

import json
import os

from airhockey.diagrams.hierarchical_agent import HierarchicalAgent, HierarchicalAgentConfig
from airhockey.systems.skill import Skill


class ShotLogging(HierarchicalAgent):
    def reset(self):
        if getattr(self, "_log", None) is not None:
            with open(os.environ["SHOT_LOG"], "a") as f:
                f.write(json.dumps(self._log) + "\n")
        self._log = []
        super().reset()

    def draw_action(self, observation):
        command = super().draw_action(observation)
        if self.active_skill == Skill.HIT:
            s = self.shot
            self._log.append((self._steps, s["name"], [round(float(v), 3) for v in s["aim"]], round(s["margin"], 3)))
        return command


def make_agent(kind):
    return ShotLogging(kind, 0.02, HierarchicalAgentConfig.for_task("hit"))
