"""Shipping a training run: the artifact where the skills load it by default, with its record.

``ShipRun(run_dir)`` copies

- a SAC run's ``policy.pt`` to ``models/policies/<robot>/<task>.pt``, or a PGPE run's
  ``theta.json`` to ``models/theta/<robot>/<skill>.json`` (the paths of ``diagrams/skills.py``);
- the run's record next to it, in ``<task>_training/``: ``config.yaml``, ``progress.csv``,
  ``learning_curve.png``, ``summary.json`` (and, if the caller measured it, ``evaluation.json``).

A missing record file is an error: an artifact is not shipped without its config and curve.
"""

import json
import shutil
from pathlib import Path

import yaml

from ..diagrams.skills import default_policy_path, default_theta_path
from ..systems.skill import Skill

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
        name, robot = config["task"], config["robot"]
        source, target = run_dir / "policy.pt", default_policy_path(robot, Skill[name.upper()])
    else:
        raise ValueError(f"{run_dir} has neither policy.pt (SAC) nor theta.json (PGPE): has the run finished?")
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
    return target
