"""Per-kind robot facts (SPEC section 3 and 4), for the builders: ``systems/robot_specs.py`` holds
them, so that the systems need nothing from ``diagrams``; this module re-exports them."""

from ..systems.robot_specs import IIWA_MALLET_WELD_PITCH, ROBOT_SPECS, RobotSpec, model_path, robot_spec

__all__ = ["IIWA_MALLET_WELD_PITCH", "ROBOT_SPECS", "RobotSpec", "model_path", "robot_spec"]
