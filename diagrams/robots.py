"""Per-kind robot facts that the SDF files cannot carry (SPEC section 3 and 4).

Joint position, velocity and effort limits and joint damping live in the SDF files and are read back
from the plant; this module holds what the models do not: the home configuration, the reference PD
gains, the acceleration limits, the ee frame and height, and the mallet's contact parameters.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np

MODELS_DIR = Path(__file__).resolve().parent.parent / "models"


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


_IIWA_VEL = np.array([1.4835, 1.4835, 1.7453, 1.3090, 2.2689, 2.3562, 2.3562])

ROBOT_SPECS: dict[str, RobotSpec] = {
    "iiwa": RobotSpec(
        kind="iiwa",
        model_file=MODELS_DIR / "iiwa14.sdf",
        base_link="iiwa_link_0",
        joint_names=tuple(f"iiwa_joint_{i}" for i in range(1, 8)),
        ee_frame="iiwa_ee",
        q_home=np.array([0.0, -0.19607, 0.0, -1.84364, 0.0, 0.97042, 0.0]),
        kp=np.array([1500.0, 1500.0, 1200.0, 1200.0, 1000.0, 1000.0, 500.0]),
        kd=np.array([60.0, 80.0, 60.0, 30.0, 10.0, 1.0, 0.5]),
        acceleration_limits=10.0 * _IIWA_VEL,
        ee_height=0.1645,
        mallet_radius=0.04815,
        mallet_friction=1.0,
        mallet_model_file=MODELS_DIR / "mallet.sdf",
    ),
    "planar": RobotSpec(
        kind="planar",
        model_file=MODELS_DIR / "planar_arm.sdf",
        base_link="planar_base",
        joint_names=("planar_joint_1", "planar_joint_2", "planar_joint_3"),
        ee_frame="planar_ee",
        q_home=np.array([-1.15570723, 1.30024401, 1.44280414]),
        kp=np.array([960.0, 480.0, 240.0]),
        kd=np.array([60.0, 20.0, 4.0]),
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
