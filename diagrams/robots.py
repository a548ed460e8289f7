"""Per-kind robot facts (SPEC section 3 and 4), for the builders: ``systems/robot_specs.py`` holds
them, so that the systems need nothing from ``diagrams``; this module re-exports them."""

from pathlib import Path

from ..systems.robot_specs import IIWA_MALLET_WELD_PITCH, ROBOT_SPECS, RobotSpec, model_path, robot_spec

# The models package's folder, for readers of its policy and theta files (diagrams/skills.py,
# diagrams/report.py). New code reads package files with ``model_path``.
MODELS_DIR = Path(model_path("__init__.py")).parent

__all__ = ["IIWA_MALLET_WELD_PITCH", "MODELS_DIR", "ROBOT_SPECS", "RobotSpec", "model_path", "robot_spec"]
