"""TableGeometry: the rims, goal mouths and puck size that the impact law and the referee share."""

import dataclasses
import math

import numpy as np

# SPEC section 7's hit region (T): where defend and prepare leave the puck, x in (X_MIN, X_MAX] and
# |y| < HIT_WIDTH (the half width less the puck and a mallet's diameter).
HIT_REGION_X = (-0.8, -0.2)
HIT_WIDTH = 0.519 - 0.03165 - 2 * 0.04815  # 0.39105


@dataclasses.dataclass(frozen=True)
class TableGeometry:
    """Rim and goal geometry in the table frame T, with the puck's radius (all in metres)."""

    half_length: float = 0.974
    half_width: float = 0.519
    goal_half_width: float = 0.125
    puck_radius: float = 0.03165

    @property
    def posts(self) -> np.ndarray:
        """The four ends of the short rims at the goal mouths, shape (4, 2)."""
        L, G = self.half_length, self.goal_half_width
        return np.array([[L, G], [L, -G], [-L, G], [-L, -G]])


def fold_between_rims(y_free: float, half: float) -> tuple[float, int]:
    """A straight path's y ``y_free`` folded back between the side rims at +-``half`` (the puck
    centre's limit): (y, number of reflections on the way); an odd count flips the y velocity."""
    y = (y_free + half) % (4 * half)
    y = y - half if y <= 2 * half else 3 * half - y
    return y, math.floor((y_free + half) / (2 * half))


def shot_on_goal(
    puck,
    table: TableGeometry = TableGeometry(),
    damping_rate: float = 0.5,
    rim_restitution: float = 0.77,
    rim_tangential_ratio: float = 0.85,
    max_bounces: int = 8,
) -> int:
    """The goal a free puck is headed into: +1 the away goal (x = +L in T), -1 the home goal, 0 neither.

    ``puck`` is ``[x, y, yaw, x_dot, y_dot, yaw_rate]`` in T. The puck slides unobstructed (no
    mallet) in a straight line, its velocity decaying as exp(-damping_rate t), so it travels at most
    |v| / damping_rate. At a long rim (centre at |y| = half_width - puck_radius) it bounces with
    the rim law's normal restitution and tangential ratio (spin left out), at most ``max_bounces``
    times. It is headed into a goal when its centre reaches that goal line (|x| = half_length)
    with |y| < goal_half_width; one that reaches the line outside the mouth hits the short rim,
    and one that stops first is no shot.
    """
    x, y, vx, vy = (float(puck[i]) for i in (0, 1, 3, 4))
    if vx == 0.0 or not all(math.isfinite(v) for v in (x, y, vx, vy)):
        return 0
    direction = 1 if vx > 0 else -1
    line = direction * table.half_length
    wall = table.half_width - table.puck_radius
    k = float(damping_rate)
    # With v(t) = v0 exp(-k t), the path is p0 + v0 u with u = (1 - exp(-k t)) / k < 1 / k, and
    # the velocity at u is v0 (1 - k u).
    u_max = math.inf if k <= 0.0 else 1.0 / k
    for _ in range(max_bounces + 1):
        if vx == 0.0:  # a tiny x velocity can underflow to zero at a bounce: the puck never gets there
            return 0
        u_line = (line - x) / vx
        if u_line < 0.0:  # already beyond the goal line
            return 0
        u_wall = math.inf if vy == 0.0 else (math.copysign(wall, vy) - y) / vy
        if u_line <= u_wall:
            if u_line >= u_max:
                return 0
            return direction if abs(y + vy * u_line) < table.goal_half_width else 0
        if u_wall >= u_max:
            return 0
        decay = 1.0 - k * u_wall
        x, y = x + vx * u_wall, math.copysign(wall, vy)
        vx, vy = rim_tangential_ratio * decay * vx, -rim_restitution * decay * vy
    return 0
