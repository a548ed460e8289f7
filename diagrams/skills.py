"""The skills of the hierarchical agent: which layer each drives, their configs, and a factory."""

import dataclasses
import json
import math
from pathlib import Path

from ..systems.counter_attack_skill import CounterAttackConfig, CounterAttackSkill
from ..systems.defend_skill import DefendConfig, DefendSkill
from ..systems.diff_ik_constraint_layer import DiffIkConfig
from ..systems.guard_skill import GuardConfig, GuardSkill
from ..systems.hit_skill import HitConfig, HitSkill
from ..systems.policy_network import MissingArtifactError, PolicyNetwork, artifact_error
from ..systems.prepare_skill import PrepareConfig, PrepareSkill
from ..systems.puck_impacts import ImpactLaw
from ..systems.return_home_skill import ReturnHomeConfig, ReturnHomeSkill
from ..systems.skill import Skill
from ..systems.task_switcher import SwitcherRules
from .robots import model_path, robot_spec

# Hit and prepare move the ee through the DiffIkConstraintLayer; the others act on joint
# accelerations through the AtacomLayer (double integrator).
SKILL_LAYER = {
    Skill.HOME: "atacom_double",
    Skill.HIT: "diff_ik",
    Skill.PREPARE: "diff_ik",
    Skill.DEFEND: "atacom_double",
    Skill.COUNTER_ATTACK: "atacom_double",
    Skill.GUARD: "atacom_double",
}
POLICY_SKILLS = (Skill.HOME, Skill.DEFEND, Skill.COUNTER_ATTACK)
POLICY_DIR = model_path("policies")

# The DiffIkConstraintLayer under the ee skills (hit, prepare) of our agent and of the skill rig.
# Its least-norm speed cut sits above the QP's own joint velocity bounds (0.85 of the limits):
# the QP, using the null space, reaches about a quarter more ee speed along a strike than the
# least-norm solution allows, and scales the velocity down itself where that is not enough.
# The planar arm's ee turns onto the strike line at 8 m/s^2 as the iiwa's does (at the layer's
# 2.5 the strike curved and the puck left up to 7 deg off the aim), but brakes at the box faces
# at no more than its joints deliver.
# While the hit skill circles and strikes, the null space is pulled a long step (1 rad) up the
# directional manipulability: the arm reaches a posture with more ee speed along the strike
# before it strikes (DiffIkConfig.strike_posture_gain). The iiwa's targets may lie 1.32 m from
# its base: at the layer's 1.25 a puck at rest by a long rim near the centre line was out of
# reach, and stayed on our half until the 15 s fault. Figures: docs/game_tactics.md.
SKILLS_DIFF_IK = DiffIkConfig(
    speed_headroom=1.2,
    max_ee_acceleration={"iiwa": 8.0, "planar": 8.0},
    box_braking_limit={"iiwa": math.inf, "planar": 1.28},
    strike_posture_gain=12.0,
    strike_posture_step=1.0,
    reach={"iiwa": 1.32, "planar": 1.3},
)
THETA_DIR = model_path("theta")


def default_policy_path(kind: str, skill: Skill) -> Path:
    """Where a shipped policy of ``skill`` for ``kind`` lives: models/policies/<kind>/<skill>.pt."""
    return POLICY_DIR / kind / f"{skill.name.lower()}.pt"


def default_theta_path(kind: str, skill: Skill) -> Path:
    """Where a shipped tuned theta of hit or prepare lives: models/theta/<kind>/<skill>.json."""
    return THETA_DIR / kind / f"{skill.name.lower()}.json"


SHIPPED_LIST = "shipped.json"  # {kind: [file name, ...]} in POLICY_DIR and THETA_DIR


def listed_as_shipped(artifact: Path) -> bool:
    """Whether ``artifact`` (``<dir>/<kind>/<file>``) is in its ``<dir>/shipped.json``, which
    ``airhockey ship`` keeps. The list installs with the package (the training records do not), so
    a missing listed file is an error, never a silent fall-back to the rule-based skill."""
    listing = artifact.parents[1] / SHIPPED_LIST
    return listing.is_file() and artifact.name in json.loads(listing.read_text()).get(artifact.parent.name, [])


def missing_shipped_artifact(artifact: Path, expected: str) -> MissingArtifactError:
    return artifact_error(
        artifact,
        f"no such {expected}, though {artifact.parents[1] / SHIPPED_LIST} lists it as shipped (a deleted file "
        "or an incomplete install)",
        f"the shipped {expected}",
        MissingArtifactError,
    )


def _number(v) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)


def load_tuning(path, skill: Skill):
    """A PGPE result file (``theta.json`` of a run, or its shipped copy): (theta, {field: value}),
    checked through: ArtifactError naming the file, what was expected and how to get a good one.
    ``parameters`` (optional) name float fields of the skill's config; the config must accept them."""
    path = Path(path)
    cls = HitConfig if skill == Skill.HIT else PrepareConfig
    fields = {f.name for f in dataclasses.fields(cls)} - {"theta"}
    expected = (
        f"a JSON object with a 'theta' list of 4 numbers and optional 'parameters' mapping float fields "
        f"of {cls.__name__} to numbers"
    )
    if not path.is_file():
        raise artifact_error(path, f"no such {skill.name.lower()} theta file", expected, MissingArtifactError)
    try:
        data = json.loads(path.read_text())
    except (UnicodeDecodeError, json.JSONDecodeError) as e:
        raise artifact_error(path, f"is not valid JSON (truncated or corrupt: {e})", expected) from None
    if not isinstance(data, dict):
        raise artifact_error(path, f"holds a JSON {type(data).__name__}, not an object", expected)
    theta = data.get("theta")
    if not (isinstance(theta, list) and len(theta) == 4 and all(_number(v) for v in theta)):
        raise artifact_error(path, f"'theta' is {theta!r}", expected)
    parameters = data.get("parameters", {})
    if (
        not isinstance(parameters, dict)
        or not set(parameters) <= fields
        or not all(_number(v) for v in parameters.values())
    ):
        raise artifact_error(path, f"'parameters' is {parameters!r}", expected)
    if data.get("skill", skill.name.lower()) != skill.name.lower():
        raise artifact_error(
            path, f"is a theta file of the {data['skill']!r} skill", f"{expected}, of {skill.name.lower()}"
        )
    tuning = tuple(float(v) for v in theta), {k: float(v) for k, v in parameters.items()}
    try:
        dataclasses.replace(cls(), theta=tuning[0], **tuning[1])
    except ValueError as e:
        raise artifact_error(path, f"its values are out of {cls.__name__}'s range ({e})", expected) from None
    return tuning


def shipped_tuning(kind: str, skill: Skill):
    """The tuning shipped for ``skill`` (a PGPE result file, see ``load_tuning``): (theta,
    {field: value}), or None when none was shipped for ``kind``."""
    path = default_theta_path(kind, skill)
    if not path.is_file():
        if listed_as_shipped(path):
            raise missing_shipped_artifact(path, f"{skill.name.lower()} theta file")
        return None
    return load_tuning(path, skill)


def apply_shipped_tuning(config, kind: str, skill: Skill):
    """``config`` with the shipped tuning of ``skill`` in every field it still has at the default
    (theta and each tuned parameter on its own); a field the caller set stays as set."""
    tuning = shipped_tuning(kind, skill)
    if tuning is None:
        return config
    theta, parameters = tuning
    default = type(config)()
    changes = {name: value for name, value in parameters.items() if getattr(config, name) == getattr(default, name)}
    if config.theta == default.theta:
        changes["theta"] = theta
    return dataclasses.replace(config, **changes)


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
    guard: GuardConfig = GuardConfig()
    policies: dict = dataclasses.field(default_factory=lambda: {s.name.lower(): "default" for s in POLICY_SKILLS})
    # The puck's impact law the skills' path predictions use: the world's scenario's
    # (``PuckPhysicsConfig.impact_law()``); the default is the world's default.
    impact_law: ImpactLaw = ImpactLaw()
    # Hit and prepare take the shipped PGPE tuning (models/theta/<kind>/<skill>.json: theta and
    # any tuned parameters) in the fields their config still has at the default.
    use_shipped_theta: bool = True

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
            if not path.is_file():
                if listed_as_shipped(path):
                    raise missing_shipped_artifact(path, "policy file")
                return None  # none shipped for this robot: the rule-based fallback
            return PolicyNetwork.load(path)
        return PolicyNetwork.load(choice)


def MakeSkill(
    skill: Skill,
    kind: str,
    control_period: float,
    configs: SkillConfigs = SkillConfigs(),
    rules: SwitcherRules | None = None,
):
    """The LeafSystem of ``skill`` for a robot of ``kind``. Guard, which ends when the switcher's
    ``rules`` stop proposing it, needs the agent's rules."""
    skill = Skill(skill)
    if skill == Skill.GUARD:
        if rules is None:
            raise ValueError("MakeSkill(GUARD) needs the switcher's rules: guard ends when they stop proposing it")
        return GuardSkill(kind, control_period, configs.guard, rules=rules)
    spec = robot_spec(kind)
    n = spec.num_joints
    if skill in (Skill.HIT, Skill.PREPARE):
        config = configs.hit if skill == Skill.HIT else configs.prepare
        if configs.use_shipped_theta:
            config = apply_shipped_tuning(config, kind, skill)
        if skill == Skill.HIT:
            return HitSkill(
                n,
                spec.mallet_radius,
                control_period,
                config,
                mallet_friction=spec.mallet_friction,
                impact_law=configs.impact_law,
                kind=kind,
            )
        return PrepareSkill(n, spec.mallet_radius, control_period, config)
    policy = configs.policy(kind, skill)
    if skill == Skill.HOME:
        return ReturnHomeSkill(kind, control_period, configs.home, policy=policy)
    if skill == Skill.DEFEND:
        return DefendSkill(kind, control_period, configs.defend, policy=policy)
    return CounterAttackSkill(kind, control_period, configs.counter_attack, policy=policy)
