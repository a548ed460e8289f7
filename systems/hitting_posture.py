"""Hitting postures: joint positions with the ee at a hit point that give the most ee speed along a strike.

Not a system: the search that the baseline's SMASH (SPEC section 10, by the directional
manipulability) and the hit skill's DiffIK (by the joint-speed ellipsoid) share.
"""

import dataclasses
import math

import numpy as np

from .robot_kinematics import RobotKinematics


@dataclasses.dataclass(frozen=True)
class PostureSearch:
    """Damped least-squares IK on the hit point with a gradient step on a measure in the
    Jacobian's null space; a fixed iteration budget keeps runs deterministic."""

    iterations: int = 6
    damping: float = 1e-3
    tolerance: float = 1e-4  # [m] the IK has converged within this
    max_update: float = 0.1  # [rad] norm of one step (and of the gradient step)
    limit_fraction: float = 0.95  # joints within this part of their position range
    min_progress: float = 1.0 / 20.0  # an update this much smaller than the error: stuck

    def __post_init__(self):
        if not (isinstance(self.iterations, int) and self.iterations >= 0):
            raise ValueError(f"iterations must be an integer >= 0, got {self.iterations!r}")
        if not (math.isfinite(self.limit_fraction) and 0.0 < self.limit_fraction <= 1.0):
            raise ValueError(f"limit_fraction must lie in (0, 1], got {self.limit_fraction!r}")
        for name in ("damping", "tolerance", "max_update", "min_progress"):
            if not (math.isfinite(getattr(self, name)) and getattr(self, name) > 0):
                raise ValueError(f"{name} must be finite and > 0, got {getattr(self, name)!r}")


def directional_manipulability(kin: RobotKinematics, q, direction) -> float:
    """|d^T J(q)|^2 for the ee position Jacobian: how much ee speed along ``direction`` (3) a unit
    joint speed can give (SPEC section 10)."""
    f = np.asarray(direction, float) @ kin.ee_jacobian(q)
    return float(f @ f)


def strike_speed_measure(kin: RobotKinematics, q, direction, velocity_limits) -> float:
    """The squared radius along ``direction`` (x, y) of the ee velocities that joint speeds
    within the ellipsoid of ``velocity_limits`` give with the ee height held: 1 / (d^T (J W^2
    J^T)^-1 d), W = diag(velocity_limits), J the 3-row position Jacobian. Unlike |d^T J|^2 it weighs
    each joint by its own limit and leaves out speed the strike would spend on the height."""
    J = kin.ee_jacobian(q)[:3]
    d = np.array([direction[0], direction[1], 0.0])
    scaled = J * np.asarray(velocity_limits, float)
    return float(1.0 / (d @ np.linalg.solve(scaled @ scaled.T, d)))


def central_gradient(measure, q) -> np.ndarray:
    """The central-difference gradient of ``measure(q)``."""
    eps = math.sqrt(np.finfo(float).eps)
    g = np.zeros(len(q))
    for i in range(len(q)):
        dq = np.zeros(len(q))
        dq[i] = eps
        g[i] = (measure(q + dq) - measure(q - dq)) / (2 * eps)
    return g


def posture_bounds(kin: RobotKinematics, limit_fraction: float):
    """(lower, upper): the middle ``limit_fraction`` of each joint's position range."""
    mid = 0.5 * (kin.q_min + kin.q_max)
    half = 0.5 * (kin.q_max - kin.q_min) * limit_fraction
    return mid - half, mid + half


def hitting_posture(kin: RobotKinematics, search: PostureSearch, x_hit, measure, q_start):
    """(success, q): a posture with the ee at ``x_hit`` (3) that raises ``measure(q)``, by damped
    least squares from ``q_start`` with a gradient step in the null space; joints within
    ``search.limit_fraction`` of their range. Success: the ee within ``search.tolerance`` of the
    hit point at the last iterate, without stalling."""
    lo, hi = posture_bounds(kin, search.limit_fraction)
    q = np.clip(np.asarray(q_start, float).copy(), lo, hi)
    x_hit = np.asarray(x_hit, float)
    success = False
    for i in range(search.iterations + 1):
        error = x_hit - kin.ee_position(q)
        error_norm = float(np.linalg.norm(error))
        if error_norm < search.tolerance:
            success = True
        if i == search.iterations:
            break
        J = kin.ee_jacobian(q)
        g = central_gradient(measure, q)
        g_norm = np.linalg.norm(g)
        if g_norm > search.max_update:
            g = g / g_norm
        update = J.T @ np.linalg.solve(J @ J.T + search.damping * np.eye(3), error)
        null_step = g - np.linalg.pinv(J) @ (J @ g)
        if np.linalg.norm(null_step) < 1e-4:
            break
        update = update + null_step
        update_norm = float(np.linalg.norm(update))
        if update_norm > 0 and error_norm / update_norm > 1.0 / search.min_progress:
            success = False
            break
        if update_norm > search.max_update:
            update *= search.max_update / update_norm
        q = np.clip(q + update, lo, hi)
    return success, q
