"""Shipping a training run: the artifact where the skills load it by default, with its record.

``ShipRun(run_dir)`` copies

- a SAC run's ``policy.pt`` to ``models/policies/<robot>/<task>.pt``, or a PGPE run's
  ``theta.json`` to ``models/theta/<robot>/<skill>.json`` (the paths of ``diagrams/skills.py``);
- the run's record next to it, in ``<task>_training/``: ``config.yaml``, ``progress.csv``,
  ``learning_curve.png``, ``summary.json`` (and, if the caller measured it, ``evaluation.json``);

and lists the artifact in ``shipped.json`` (``models/policies/`` or ``models/theta/``), which
installs with the package while the records stay in the repository.

A missing record file is an error: an artifact is not shipped without its config and curve. The
artifact is loaded and checked before anything is written (``validate_artifact``): a policy the
task's skill cannot host, or a theta file its skill config rejects, is refused with the reason.
"""

import json
import shutil
from pathlib import Path

import yaml

from ..diagrams.robots import robot_spec
from ..diagrams.skills import (
    SHIPPED_LIST,
    MakeSkill,
    SkillConfigs,
    default_policy_path,
    default_theta_path,
    load_tuning,
)
from ..systems.policy_network import artifact_error
from ..systems.skill import Skill
from .sac import SacConfig

RECORD = ("config.yaml", "progress.csv", "learning_curve.png", "summary.json")


def ShipRun(run_dir, evaluation: dict | None = None, *, destination_root: Path | None = None) -> Path:
    """Copies the run's artifact and record into ``models/``; returns the artifact's new path.

    ``destination_root`` replaces the ``models/`` folder (tests).
    """
    run_dir = Path(run_dir)
    config_file = run_dir / "config.yaml"
    if not config_file.is_file():
        raise ValueError(f"{run_dir} has no config.yaml: not a training run folder")
    config = yaml.safe_load(config_file.read_text())
    if (run_dir / "theta.json").is_file():
        name, robot = config["skill"], config["robot"]
        source, target = run_dir / "theta.json", default_theta_path(robot, Skill[name.upper()])
    elif (run_dir / "policy.pt").is_file():
        env = SacConfig.from_yaml(config_file).env  # also a record from before SacConfig.env
        name, robot = env.task, env.robot
        source, target = run_dir / "policy.pt", default_policy_path(robot, Skill[name.upper()])
    else:
        raise ValueError(f"{run_dir} has neither policy.pt (SAC) nor theta.json (PGPE): has the run finished?")
    validate_artifact(source, Skill[name.upper()], robot)
    if destination_root is not None:
        target = Path(destination_root) / target.relative_to(target.parents[2])
    missing = [f for f in RECORD if not (run_dir / f).is_file()]
    if missing:
        raise ValueError(f"{run_dir}: the record is incomplete, missing {missing} (run `airhockey plot {run_dir}`)")
    record = target.parent / f"{name}_training"
    record.mkdir(parents=True, exist_ok=True)
    for f in RECORD:
        shutil.copy2(run_dir / f, record / f)
    if evaluation is not None:
        (record / "evaluation.json").write_text(json.dumps(evaluation, indent=1) + "\n")
    shutil.copy2(source, target)
    list_as_shipped(target)
    return target


def list_as_shipped(target: Path) -> None:
    """Adds ``target`` (``<dir>/<kind>/<file>``) to ``<dir>/shipped.json``: from now on a missing
    copy of it is an error, not the rule-based fallback (``diagrams/skills.py: listed_as_shipped``)."""
    listing = target.parents[1] / SHIPPED_LIST
    shipped = json.loads(listing.read_text()) if listing.is_file() else {}
    shipped[target.parent.name] = sorted({*shipped.get(target.parent.name, []), target.name})
    listing.write_text(json.dumps(dict(sorted(shipped.items())), indent=1) + "\n")


def validate_artifact(path, skill: Skill, robot: str) -> None:
    """Loads ``path`` as the ``skill``'s artifact for ``robot`` and checks it fits: ArtifactError
    (naming the file and what is wrong) if not. A policy is hosted by the skill (its observation
    and action sizes must be the skill's); a theta file must hold values the skill config accepts."""
    robot_spec(robot)  # an unknown robot fails here, by name
    path = Path(path)
    if skill in (Skill.HIT, Skill.PREPARE):
        load_tuning(path, skill)
        data = json.loads(path.read_text())
        if data.get("robot", robot) != robot:
            raise artifact_error(path, f"is a theta file of the {data['robot']!r} robot", f"one of {robot!r}")
        return
    MakeSkill(skill, robot, 0.02, SkillConfigs(policies={skill.name.lower(): str(path)}))
