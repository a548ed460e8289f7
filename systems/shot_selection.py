"""Shot selection: direct and one-rim bank shots at the opponent's goal, scored against its mallet.

Pure functions in the robot frame R (our base at the origin, the opponent's goal line at
x = BASE_X + half_length). A shot is an aim point for the strike: a point on the goal line for a
direct shot, or the bounce point on a long rim's line (the puck centre's) for a bank shot. The
puck's path is the free slide of ``shot_on_goal`` (velocity decaying as exp(-k t)) with the
world's rim law (``ImpactLaw.rim_bounce``, spin left out).
"""

import dataclasses
import math

import numpy as np

from .puck_impacts import ImpactLaw
from .robot_frame import BASE_X
from .table_geometry import TableGeometry

# Shot kinds, by index: the order of ``SHOTS``.
SHOTS = ("direct", "direct_left", "direct_right", "bank_left", "bank_right")
DIRECT, DIRECT_LEFT, DIRECT_RIGHT, BANK_LEFT, BANK_RIGHT = range(len(SHOTS))


@dataclasses.dataclass(frozen=True)
class ShotConfig:
    """How shots are built and scored. Left is +y in R."""

    direct_offset: float = 0.03  # [m] the off-centre direct shots aim this far from the goal's centre
    shot_speed: float = 1.3  # [m/s] the puck's assumed speed as it leaves the mallet
    damping_rate: float = 0.5  # [1/s] the free slide's decay (SPEC section 2)
    opponent_speed: float = 1.0  # [m/s] the opponent's mallet speed toward the path
    opponent_reaction: float = 0.1  # [s] before the opponent's mallet starts to move
    bank_cost: float = 0.05  # [s] a bank shot must beat a direct one by this much margin
    offset_cost: float = 0.02  # [s] an off-centre direct shot must beat the centre one by this much
    switch_cost: float = 0.03  # [s] a new choice must beat the last one by this much
    sample_step: float = 0.02  # [m] along the path, where the opponent's reach is checked

    def __post_init__(self):
        for f in dataclasses.fields(self):
            value = getattr(self, f.name)
            if not (math.isfinite(value) and value >= 0):
                raise ValueError(f"shot {f.name} must be finite and >= 0, got {value!r}")
        if self.shot_speed <= 0 or self.opponent_speed <= 0 or self.sample_step <= 0:
            raise ValueError("shot shot_speed, opponent_speed and sample_step must be > 0")


def _slide_time(u: float, k: float) -> float:
    """The time at which a free slide with decay ``k`` has covered ``u`` (in units of v0)."""
    if k <= 0.0:
        return u
    return math.inf if k * u >= 1.0 else -math.log(1.0 - k * u) / k


def trace_shot(
    start,
    velocity,
    *,
    table: TableGeometry = TableGeometry(),
    law: ImpactLaw = ImpactLaw(),
    damping_rate: float = 0.5,
    max_bounces: int = 1,
):
    """The puck's path from ``start`` (x, y in R) with ``velocity``, to the opponent's goal line.

    Returns (segments, crossing): segments is a list of (p0, v0, t0, t1) straight pieces, each
    with its start point, start velocity and start / end times; crossing is (y, t, speed) where the
    centre reaches the goal line, or None when it stops first, turns back, or needs more than
    ``max_bounces`` rim bounces."""
    x, y = float(start[0]), float(start[1])
    vx, vy = float(velocity[0]), float(velocity[1])
    line = BASE_X + table.half_length
    wall = table.half_width - table.puck_radius
    k = damping_rate
    segments, t = [], 0.0
    for bounce in range(max_bounces + 1):
        if vx <= 0.0:
            return segments, None
        u_line = (line - x) / vx
        u_wall = math.inf if vy == 0.0 else (math.copysign(wall, vy) - y) / vy
        u = min(u_line, u_wall)
        t1 = t + _slide_time(u, k)
        if not math.isfinite(t1):
            return segments, None
        segments.append((np.array([x, y]), np.array([vx, vy]), t, t1))
        decay = math.exp(-k * (t1 - t))
        if u_line <= u_wall:
            return segments, (y + vy * u_line, t1, decay * math.hypot(vx, vy))
        if bounce == max_bounces:
            return segments, None
        x, y = x + vx * u_wall, math.copysign(wall, vy)
        vx, vy, _ = law.long_rim_bounce(decay * vx, decay * vy, 0.0, table.puck_radius)
        t = t1
    return segments, None


def bank_aim(
    puck,
    side: float,
    target_y: float,
    speed: float,
    *,
    table: TableGeometry = TableGeometry(),
    law: ImpactLaw = ImpactLaw(),
    damping_rate: float = 0.5,
    iterations: int = 6,
):
    """The bounce point (x, y on the rim line of ``side``: +1 left, -1 right) that sends a puck
    from ``puck`` at ``speed`` off that rim to ``target_y`` on the goal line, or None."""
    wall = side * (table.half_width - table.puck_radius)
    line = BASE_X + table.half_length
    px, py = float(puck[0]), float(puck[1])
    a, b = abs(wall - py), abs(wall - target_y)
    if a < 1e-6:
        return None
    ratio = law.rim_e(speed) / law.rim_tangential_ratio  # the bounce's slope ratio, after / before
    xb = (b * px + ratio * a * line) / (b + ratio * a)  # a straight-line guess with that ratio
    previous = None
    for _ in range(iterations):
        aim = np.array([xb, wall])
        d = aim - np.array([px, py])
        _, crossing = trace_shot(puck, speed * d / np.linalg.norm(d), table=table, law=law, damping_rate=damping_rate)
        if crossing is None:
            return None
        error = crossing[0] - target_y
        if abs(error) < 1e-4:
            break
        # the crossing moves with the bounce point: secant step, a straight-line slope to start
        slope = -side * (1.0 + ratio) if previous is None else (error - previous[1]) / (xb - previous[0])
        previous = (xb, error)
        if slope == 0.0:
            break
        xb -= error / slope
    if not px < xb < line:
        return None
    return np.array([xb, wall])


def aim_point(
    shot: int,
    puck,
    config: ShotConfig = ShotConfig(),
    table: TableGeometry = TableGeometry(),
    law: ImpactLaw = ImpactLaw(),
):
    """The strike's aim point for ``shot`` (an index into SHOTS) of a puck at ``puck``, or None."""
    line = BASE_X + table.half_length
    if shot == DIRECT:
        return np.array([line, 0.0])
    if shot in (DIRECT_LEFT, DIRECT_RIGHT):
        return np.array([line, config.direct_offset if shot == DIRECT_LEFT else -config.direct_offset])
    side = 1.0 if shot == BANK_LEFT else -1.0
    return bank_aim(puck, side, 0.0, config.shot_speed, table=table, law=law, damping_rate=config.damping_rate)


def shot_margin(
    segments,
    opponent_xy,
    config: ShotConfig = ShotConfig(),
    table: TableGeometry = TableGeometry(),
    mallet_radius: float = 0.04815,
) -> float:
    """The least lead [s] of the puck over the opponent's mallet along the path on the opponent's
    half: min over its points of (the mallet's time to reach the point) - (the puck's); +inf
    without an opponent position. Negative: the mallet can be there first."""
    o = np.asarray(opponent_xy, float)[:2]
    if not np.all(np.isfinite(o)):
        return math.inf
    reach = table.puck_radius + mallet_radius
    k = config.damping_rate
    margin = math.inf
    for p0, v0, t0, t1 in segments:
        speed0 = float(np.linalg.norm(v0))
        if speed0 == 0.0:
            continue
        u_end = (1.0 - math.exp(-k * (t1 - t0))) / k if k > 0 else t1 - t0
        count = max(1, int(math.ceil(speed0 * u_end / config.sample_step)))
        u = np.linspace(0.0, u_end, count + 1)
        points = p0[None, :] + u[:, None] * v0[None, :]
        mine = points[:, 0] >= BASE_X  # our half: the opponent's mallet cannot be there
        if not np.any(mine):
            continue
        u, points = u[mine], points[mine]
        t_puck = t0 + (-np.log1p(-k * u) / k if k > 0 else u)
        gap = np.maximum(0.0, np.linalg.norm(points - o[None, :], axis=1) - reach)
        margin = min(margin, float(np.min(config.opponent_reaction + gap / config.opponent_speed - t_puck)))
    return margin


def evaluate_shots(
    puck,
    opponent_xy,
    config: ShotConfig = ShotConfig(),
    table: TableGeometry = TableGeometry(),
    law: ImpactLaw = ImpactLaw(),
) -> list:
    """[(shot, aim point, margin)] of every shot that can be built from ``puck`` (one that reaches
    the goal mouth along the slide)."""
    shots = []
    for shot in range(len(SHOTS)):
        aim = aim_point(shot, puck, config, table, law)
        if aim is None:
            continue
        d = aim - np.asarray(puck, float)[:2]
        distance = float(np.linalg.norm(d))
        if distance < 1e-6 or d[0] <= 0.0:
            continue
        segments, crossing = trace_shot(
            puck, config.shot_speed * d / distance, table=table, law=law, damping_rate=config.damping_rate
        )
        if crossing is None or abs(crossing[0]) >= table.goal_half_width - table.puck_radius:
            continue
        shots.append((shot, aim, shot_margin(segments, opponent_xy, config, table)))
    return shots


def choose_shot(
    puck,
    opponent_xy,
    previous: int | None = None,
    config: ShotConfig = ShotConfig(),
    table: TableGeometry = TableGeometry(),
    law: ImpactLaw = ImpactLaw(),
):
    """(shot, aim point, margin) of the shot with the largest margin after its cost (bank and
    off-centre shots pay ``bank_cost`` / ``offset_cost``; a change from ``previous`` pays
    ``switch_cost``). Without an opponent position every margin is +inf and the direct shot at
    the centre is taken. None when no shot reaches the mouth."""
    shots = evaluate_shots(puck, opponent_xy, config, table, law)
    if not shots:
        return None
    cost = {
        DIRECT: 0.0,
        DIRECT_LEFT: config.offset_cost,
        DIRECT_RIGHT: config.offset_cost,
        BANK_LEFT: config.bank_cost,
        BANK_RIGHT: config.bank_cost,
    }

    def score(entry):
        shot, _, margin = entry
        return margin - cost[shot] - (config.switch_cost if previous is not None and shot != previous else 0.0)

    # ties (no opponent: every margin infinite) go to the earlier shot in SHOTS, the direct one
    return max(shots, key=lambda entry: (score(entry), -entry[0]))
