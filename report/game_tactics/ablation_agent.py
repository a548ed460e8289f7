"""The task's hierarchical agent with config fields overridden from the ABLATION environment
variable (JSON), for the paired runs of report/game_tactics/README.md:

    ABLATION='{"diff_ik": {"strike_posture_gain": 0.0}}' \
        airhockey evaluate --task hit --agent report/game_tactics/ablation_agent.py ...

Keys: ``hit`` (HitConfig fields; ``shots`` a dict of ShotConfig fields), ``diff_ik``
(DiffIkConfig fields; ``max_ee_acceleration``, ``reach`` and ``strike_posture_iterations`` for the iiwa), ``rules``
(SwitcherRules fields), ``prepare`` (PrepareConfig fields), ``home`` (ReturnHomeConfig fields), ``guard``
(GuardConfig fields). ABLATION_TASK names the task whose agent is built (default hit; ``full``:
the game's agent).
"""

import dataclasses
import json
import os

from airhockey.diagrams.hierarchical_agent import HierarchicalAgent, HierarchicalAgentConfig
from airhockey.systems.shot_selection import ShotConfig


def make_agent(kind: str):
    task = os.environ.get("ABLATION_TASK", "hit")
    config = HierarchicalAgentConfig.for_task(None if task == "full" else task)
    overrides = json.loads(os.environ.get("ABLATION", "{}"))
    unknown = set(overrides) - {"hit", "diff_ik", "rules", "prepare", "home", "guard"}
    if unknown:
        raise ValueError(f"ABLATION keys must be hit, diff_ik, rules, prepare, home or guard, got {sorted(unknown)}")
    for name in ("home", "prepare", "guard"):
        if name in overrides:
            skill = dataclasses.replace(getattr(config.skills, name), **overrides[name])
            config = dataclasses.replace(config, skills=dataclasses.replace(config.skills, **{name: skill}))
    if "hit" in overrides:
        hit = dict(overrides["hit"])
        if "shots" in hit:
            hit["shots"] = ShotConfig(**hit["shots"])
        if isinstance(hit.get("head_on_fallback"), list):  # JSON has no tuples
            hit["head_on_fallback"] = tuple(hit["head_on_fallback"])
        skills = dataclasses.replace(config.skills, hit=dataclasses.replace(config.skills.hit, **hit))
        config = dataclasses.replace(config, skills=skills)
    if "diff_ik" in overrides:
        diff_ik = dict(overrides["diff_ik"])
        for name in ("max_ee_acceleration", "reach", "strike_posture_iterations"):
            if name in diff_ik:
                diff_ik[name] = getattr(config.diff_ik, name) | {"iiwa": diff_ik[name]}
        config = dataclasses.replace(config, diff_ik=dataclasses.replace(config.diff_ik, **diff_ik))
    if "rules" in overrides:
        rules = dict(overrides["rules"])
        if "allowed" in rules:
            rules["allowed"] = tuple(rules["allowed"])
        config = dataclasses.replace(config, rules=dataclasses.replace(config.rules, **rules))
    return HierarchicalAgent(kind, 0.02, config)
