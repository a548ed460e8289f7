"""Per-kind robot facts that the SDF files cannot carry (SPEC section 3 and 4).

Joint position, velocity and effort limits and joint damping live in the SDF files and are read back
from the plant; this module holds what the models do not: the home configuration, the reference PD
gains, the acceleration limits, the ee frame and height, and the mallet's contact parameters.
Systems and builders alike read them here (``diagrams.robots`` re-exports them).
"""

from __future__ import annotations

import dataclasses
from importlib import resources
from pathlib import Path

import numpy as np


def model_path(name: str) -> Path:
    """A file of the ``airhockey.models`` package (an SDFormat file, a scenario YAML) on disk.

    Drake's parser reads files, and the package is always installed as a folder (the editable
    install's is the repository's ``models/``), so the resource is a real path.
    """
    return Path(str(resources.files("airhockey.models").joinpath(name)))


@dataclasses.dataclass(frozen=True)
class RobotSpec:
    """What the world needs to know about one kind of robot."""

    kind: str
    model_file: Path
    base_link: str
    joint_names: tuple[str, ...]
    ee_frame: str
    q_home: np.ndarray
    kp: np.ndarray
    kd: np.ndarray
    acceleration_limits: np.ndarray
    ee_height: float  # desired ee height in the robot frame R
    mallet_radius: float
    mallet_friction: float  # Coulomb coefficient of the mallet-puck impact
    # A separate mallet model welded to the ee frame, if any. The mallet disk is centred below the ee
    # frame origin: the impact law uses the ee origin's (x, y), i.e. a mallet that hangs vertically.
    mallet_model_file: Path | None

    @property
    def num_joints(self) -> int:
        return len(self.joint_names)


# Tracking gains. SPEC section 4 gives reference gains (iiwa Kp [1500, 1500, 1200, 1200, 1000, 1000,
# 500], Kd [60, 80, 60, 30, 10, 1, 0.5]; planar Kp [960, 480, 240], Kd [60, 20, 4]) and lets the
# gains be ours if tracking is at least as good. We keep the reference Kp on the iiwa and double it
# on the planar arm, whose torque limits allow it (end-of-motion error 6 mm -> 3 mm). With our inertias the
# reference Kd leaves the iiwa wrist almost undamped (damping ratio 0.04 on joint 6), so Kd is
# 1.6 sqrt(Kp M_ii) (damping ratio 0.8 at q_home), capped at tau_max / (1.2 v_max): the D term is
# implicit joint damping (stable at 1 ms) outside the torque clip, and a larger Kd would keep a
# torque-limited joint from reaching its velocity limit. tests/test_tracking.py measures the result.
_IIWA_VEL = np.array([1.4835, 1.4835, 1.7453, 1.3090, 2.2689, 2.3562, 2.3562])

ROBOT_SPECS: dict[str, RobotSpec] = {
    "iiwa": RobotSpec(
        kind="iiwa",
        model_file=model_path("iiwa14.sdf"),
        base_link="iiwa_link_0",
        joint_names=tuple(f"iiwa_joint_{i}" for i in range(1, 8)),
        ee_frame="iiwa_ee",
        q_home=np.array([0.0, -0.19607, 0.0, -1.84364, 0.0, 0.97042, 0.0]),
        kp=np.array([1500.0, 1500.0, 1200.0, 1200.0, 1000.0, 1000.0, 500.0]),
        kd=np.array([56.0, 102.0, 56.0, 64.0, 18.0, 14.0, 1.6]),
        acceleration_limits=10.0 * _IIWA_VEL,
        ee_height=0.1645,
        mallet_radius=0.04815,
        mallet_friction=1.0,
        mallet_model_file=model_path("mallet.sdf"),
    ),
    "planar": RobotSpec(
        kind="planar",
        model_file=model_path("planar_arm.sdf"),
        base_link="planar_base",
        joint_names=("planar_joint_1", "planar_joint_2", "planar_joint_3"),
        ee_frame="planar_ee",
        q_home=np.array([-1.15570723, 1.30024401, 1.44280414]),
        kp=2.0 * np.array([960.0, 480.0, 240.0]),
        kd=np.array([53.0, 26.0, 10.0]),
        acceleration_limits=np.array([2 * np.pi, 2 * np.pi, 8 * np.pi / 3]),
        ee_height=0.1,
        mallet_radius=0.04815,
        mallet_friction=0.0,
        mallet_model_file=None,
    ),
}

# At q_home the iiwa's link 7 is pitched by q2 - q4 + q6 = 2.61799 rad about y (the tool is 30 deg
# from vertical). Welding the mallet with the inverse rotation makes it hang vertically at home.
IIWA_MALLET_WELD_PITCH = -(-0.19607 + 1.84364 + 0.97042)


def robot_spec(kind: str) -> RobotSpec:
    try:
        return ROBOT_SPECS[kind]
    except KeyError:
        raise ValueError(f"unknown robot kind {kind!r}; expected one of {sorted(ROBOT_SPECS)}") from None
