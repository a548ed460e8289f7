"""RobotFrame: conversions between the table frame T and a robot's frame R (SPEC section 1)."""

import dataclasses
import math

import numpy as np

from .table_geometry import TableGeometry

BASE_X = 1.51  # |x| of each robot base in T
BASE_Z = -0.1  # z of each robot base in T
MALLET_RADIUS = 0.04815  # both robots' (RobotSpec.mallet_radius)


def ee_box(table: TableGeometry = TableGeometry(), mallet_radius: float = MALLET_RADIUS) -> tuple[float, float]:
    """(x_min, |y| max) of the box the mallet centre keeps to in R (SPEC section 6's ee
    constraint): x from our end rim plus a mallet radius, |y| up to a long rim less one. Rounded to
    the inputs' digits, so that a sum's last-bit error does not move the bound."""
    return round(BASE_X - table.half_length + mallet_radius, 9), round(table.half_width - mallet_radius, 9)


EE_BOX_X_MIN, EE_BOX_Y_MAX = ee_box()  # 0.58415, 0.47085


@dataclasses.dataclass(frozen=True)
class RobotFrame:
    """The frame R of the robot on ``side``: home at (-1.51, 0, -0.1), away there mirrored and yawed pi.

    ``sign`` is +1 for home and -1 for away: x_R = sign * x_T + 1.51, y_R = sign * y_T.
    """

    side: str

    def __post_init__(self):
        if self.side not in ("home", "away"):
            raise ValueError(f"side must be 'home' or 'away', got {self.side!r}")

    @property
    def sign(self) -> float:
        return 1.0 if self.side == "home" else -1.0

    @property
    def yaw(self) -> float:
        """Yaw of R in T."""
        return 0.0 if self.side == "home" else math.pi

    @property
    def base_in_table(self) -> np.ndarray:
        return np.array([-self.sign * BASE_X, 0.0, BASE_Z])

    def point_to_robot(self, p_T) -> np.ndarray:
        """A point (x, y[, z]) in T, expressed in R."""
        p = np.asarray(p_T, float)
        out = np.empty_like(p)
        out[..., 0] = self.sign * p[..., 0] + BASE_X
        out[..., 1] = self.sign * p[..., 1]
        if p.shape[-1] > 2:
            out[..., 2] = p[..., 2] - BASE_Z
        return out

    def point_to_table(self, p_R) -> np.ndarray:
        """A point (x, y[, z]) in R, expressed in T."""
        p = np.asarray(p_R, float)
        out = np.empty_like(p)
        out[..., 0] = self.sign * (p[..., 0] - BASE_X)
        out[..., 1] = self.sign * p[..., 1]
        if p.shape[-1] > 2:
            out[..., 2] = p[..., 2] + BASE_Z
        return out

    def vector_to_robot(self, v_T) -> np.ndarray:
        """A free vector (x, y[, z]) in T (a velocity), expressed in R."""
        v = np.array(v_T, float)
        v[..., 0:2] *= self.sign
        return v

    vector_to_table = vector_to_robot  # the rotation is its own inverse

    def puck_to_robot(self, puck_T) -> np.ndarray:
        """Puck state [x, y, yaw, vx, vy, yaw_rate] in T, expressed in R (yaw wrapped to [-pi, pi])."""
        x, y, yaw, vx, vy, w = (float(v) for v in puck_T)
        k = self.sign
        return np.array([k * x + BASE_X, k * y, wrap_angle(yaw - self.yaw), k * vx, k * vy, w])


def wrap_angle(a: float) -> float:
    """Wraps an angle to [-pi, pi]."""
    return math.remainder(a, 2 * math.pi)
