"""The skills of the hierarchical agent: which layer each drives, their configs, and a factory."""

import dataclasses
from pathlib import Path

from ..systems.counter_attack_skill import CounterAttackConfig, CounterAttackSkill
from ..systems.defend_skill import DefendConfig, DefendSkill
from ..systems.hit_skill import HitConfig, HitSkill
from ..systems.policy_network import PolicyNetwork
from ..systems.prepare_skill import PrepareConfig, PrepareSkill
from ..systems.return_home_skill import ReturnHomeConfig, ReturnHomeSkill
from ..systems.skill import Skill
from .robots import MODELS_DIR, robot_spec

# Hit and prepare move the ee through the DiffIkConstraintLayer; the others act on joint
# accelerations through the AtacomLayer (double integrator).
SKILL_LAYER = {Skill.HOME: "atacom_double", Skill.HIT: "diff_ik", Skill.PREPARE: "diff_ik",
               Skill.DEFEND: "atacom_double", Skill.COUNTER_ATTACK: "atacom_double"}
POLICY_SKILLS = (Skill.HOME, Skill.DEFEND, Skill.COUNTER_ATTACK)
POLICY_DIR = MODELS_DIR / "policies"


def default_policy_path(kind: str, skill: Skill) -> Path:
    """Where a shipped policy of ``skill`` for ``kind`` lives: models/policies/<kind>/<skill>.pt."""
    return POLICY_DIR / kind / f"{skill.name.lower()}.pt"


@dataclasses.dataclass(frozen=True)
class SkillConfigs:
    """Every skill's parameters. ``policies`` maps a skill name (``home``, ``defend``,
    ``counter_attack``) to a policy file; ``"default"`` takes the shipped one when it exists (else
    the rule-based fallback), ``None`` forces the fallback."""

    hit: HitConfig = HitConfig()
    prepare: PrepareConfig = PrepareConfig()
    home: ReturnHomeConfig = ReturnHomeConfig()
    defend: DefendConfig = DefendConfig()
    counter_attack: CounterAttackConfig = CounterAttackConfig()
    policies: dict = dataclasses.field(default_factory=lambda: {s.name.lower(): "default" for s in POLICY_SKILLS})

    def __post_init__(self):
        known = {s.name.lower() for s in POLICY_SKILLS}
        unknown = set(self.policies) - known
        if unknown:
            raise ValueError(f"policies name skills without a policy: {sorted(unknown)}; expected {sorted(known)}")

    def policy(self, kind: str, skill: Skill) -> PolicyNetwork | None:
        choice = self.policies.get(skill.name.lower(), "default")
        if choice is None:
            return None
        if choice == "default":
            path = default_policy_path(kind, skill)
            return PolicyNetwork.load(path) if path.is_file() else None
        return PolicyNetwork.load(choice)


def MakeSkill(skill: Skill, kind: str, control_period: float, configs: SkillConfigs = SkillConfigs()):
    """The LeafSystem of ``skill`` for a robot of ``kind``."""
    skill = Skill(skill)
    spec = robot_spec(kind)
    n = spec.num_joints
    if skill == Skill.HIT:
        return HitSkill(n, spec.mallet_radius, control_period, configs.hit)
    if skill == Skill.PREPARE:
        return PrepareSkill(n, spec.mallet_radius, control_period, configs.prepare)
    policy = configs.policy(kind, skill)
    if skill == Skill.HOME:
        return ReturnHomeSkill(kind, control_period, configs.home, policy=policy)
    if skill == Skill.DEFEND:
        return DefendSkill(kind, control_period, configs.defend, policy=policy)
    return CounterAttackSkill(kind, control_period, configs.counter_attack, policy=policy)
