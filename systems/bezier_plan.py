"""BezierPlan: the baseline's planar ee plans, a cubic Bezier path with a cubic Bezier time law (SPEC section 10)."""

import dataclasses
import math

import numpy as np


@dataclasses.dataclass(frozen=True)
class MalletBox:
    """The rectangle the mallet centre's plan keeps to, in R: x from ``x_min`` to ``x_max``,
    |y| <= ``y_max``. The inner control points are clipped against it."""

    x_min: float
    x_max: float
    y_max: float

    def ray_exit(self, p, v) -> float:
        """The least h > 0 at which p + h v meets a side of the box's lines (inf when none)."""
        h = math.inf
        for axis, lo, hi in ((0, self.x_min, self.x_max), (1, -self.y_max, self.y_max)):
            if v[axis] != 0.0:
                for line in (lo, hi):
                    t = (line - p[axis]) / v[axis]
                    if t > 0.0:
                        h = min(h, t)
        return h


def closest_on_segment(a, b, p, lo: float = 0.0, hi: float = 1.0) -> np.ndarray:
    """The point of segment a-b nearest p, its parameter kept in [lo, hi]."""
    d = b - a
    dd = float(d @ d)
    s = 0.0 if dd == 0.0 else float(np.clip(-((a - p) @ d) / dd, 0.0, 1.0))
    s = min(max(s, lo), hi)
    return a + s * d


def closest_between_segments(a0, a1, b0, b1, range_a=(0.0, 1.0), range_b=(0.0, 1.0)):
    """Points of segments a0-a1 and b0-b1 nearest each other (the unconstrained pair's
    parameters clipped to [0, 1] and then to each segment's range); parallel segments fall back
    to a point against a segment."""
    w, u, v = a1 - a0, b1 - b0, a0 - b0
    A = np.array([[w @ w, -(u @ w)], [w @ u, -(u @ u)]])
    det = A[0, 0] * A[1, 1] - A[0, 1] * A[1, 0]
    if det != 0.0:
        mu = np.linalg.solve(A, -np.array([v @ w, v @ u]))
        mu = np.clip(mu, 0.0, 1.0)
        mu = np.array([min(max(mu[0], range_a[0]), range_a[1]), min(max(mu[1], range_b[0]), range_b[1])])
        return a0 + mu[0] * w, b0 + mu[1] * u
    if not np.any(u):
        return closest_on_segment(a0, a1, b1, *range_a), b0
    if not np.any(w):
        return a0, closest_on_segment(b0, b1, a0, *range_b)
    return a0 + 0.5 * w, b0 + 0.5 * u


class BezierPlan:
    """A planar path ``p(z)``, a cubic Bezier in its parameter z in [0, 1], timed by a second
    cubic Bezier z(t) from (0, 0) to (t_final, 1) whose end slopes give the start and end speeds.

    ``plan`` starts one: from p0 at velocity v0 to p3 at velocity v3 in ``duration`` (rounded
    to the step). The inner control points lie on the velocity lines, p1 on p0 + h v0 and p2 on
    p3 - h v3, each line cut where it leaves the mallet box; of each line the point nearest the
    other one is taken, kept at least ``min_run`` (in units of the line's length in seconds, so
    0.15 / h of it) from its end point. ``replan`` keeps the part of the path still ahead from
    time ``t`` (split there) and aims its end at a new target, with the current speed as the new
    start speed. ``sample`` gives points at every step.
    """

    def __init__(self, box: MalletBox, step: float, min_run: float = 0.15, replan_min_run: float = 0.1):
        self.box = box
        self.step = step
        self.min_run = min_run
        self.replan_min_run = replan_min_run
        self.points = np.zeros((4, 2))
        self.time_points = np.array([[0.0, 0.0], [1 / 3, 1 / 3], [2 / 3, 2 / 3], [1.0, 1.0]])
        self.t_final = 0.0

    def copy(self) -> "BezierPlan":
        other = BezierPlan(self.box, self.step, self.min_run, self.replan_min_run)
        other.points, other.time_points, other.t_final = self.points.copy(), self.time_points.copy(), self.t_final
        return other

    def _round(self, t: float) -> float:
        return round(t / self.step) * self.step

    def _line_length(self, p, v) -> float:
        """h of the velocity line from p along v (0 for a velocity below 1 mm/s, or a line that
        never leaves the box's lines)."""
        h = self.box.ray_exit(p, v) if np.linalg.norm(v) > 1e-3 else 0.0
        return h if math.isfinite(h) else 0.0

    def plan(self, p0, v0, p3, v3, duration: float | None = None) -> None:
        p0, v0, p3, v3 = (np.asarray(a, float).copy() for a in (p0, v0, p3, v3))
        h01, h23 = self._line_length(p0, v0), self._line_length(p3, -v3)
        dz0 = dz3 = 0.0
        if h01 == 0.0 and h23 == 0.0:
            p1, p2 = p0.copy(), p3.copy()
        elif h01 == 0.0:
            p1 = p0.copy()
            run = min(self.min_run / h23, 1.0)
            p2 = closest_on_segment(p3 - v3 * h23, p3, p0, 0.0, 1.0 - run)
            dz3 = np.linalg.norm(v3) / max(np.linalg.norm(p3 - p2), 1e-9) / 3
        elif h23 == 0.0:
            run = min(self.min_run / h01, 1.0)
            p1 = closest_on_segment(p0, p0 + v0 * h01, p3, run, 1.0)
            p2 = p3.copy()
            dz0 = np.linalg.norm(v0) / max(np.linalg.norm(p1 - p0), 1e-9) / 3
        else:
            run1, run2 = min(self.min_run / h01, 1.0), min(self.min_run / h23, 1.0)
            p1, p2 = closest_between_segments(p0, p0 + v0 * h01, p3 - v3 * h23, p3, (run1, 1.0), (0.0, 1.0 - run2))
            dz0 = np.linalg.norm(v0) / max(np.linalg.norm(p1 - p0), 1e-9) / 3
            dz3 = np.linalg.norm(v3) / max(np.linalg.norm(p3 - p2), 1e-9) / 3
        self.points = np.array([p0, p1, p2, p3])
        if duration is None:
            duration = 1.0 / (dz0 + dz3) if dz0 + dz3 > 1e-3 else float(np.linalg.norm(p3 - p0))
        self.t_final = self._round(duration)
        self._time_law(dz0, dz3)

    def _time_law(self, dz0: float, dz3: float) -> None:
        T = self.t_final
        if dz0 == 0.0 and dz3 == 0.0:
            self.time_points = np.array([[0.0, 0.0], [T / 3, 1 / 3], [2 * T / 3, 2 / 3], [T, 1.0]])
            return
        t_min = min(1.0 / (dz0 + dz3), T)
        if t_min == T:
            a = 0.5
        elif dz0 == 0.0:
            a = 0.1
        elif dz3 == 0.0:
            a = 0.9
        else:
            a = 0.5
        b = 1.0 - a
        self.time_points = np.array(
            [[0.0, 0.0], [a * t_min, dz0 * a * t_min], [T - b * t_min, 1.0 - dz3 * b * t_min], [T, 1.0]]
        )

    def _tau(self, t: float) -> float:
        """The time law's curve parameter at time t (its time coordinate is increasing)."""
        c = self.time_points[:, 0]
        a3 = -c[0] + 3 * c[1] - 3 * c[2] + c[3]
        a2 = 3 * c[0] - 6 * c[1] + 3 * c[2]
        a1 = -3 * c[0] + 3 * c[1]
        a0 = c[0] - t
        lo, hi = 0.0, 1.0
        tau = min(max(t / self.t_final, 0.0), 1.0) if self.t_final > 0 else 1.0
        for _ in range(60):  # Newton, kept inside a shrinking bracket
            f = ((a3 * tau + a2) * tau + a1) * tau + a0
            if abs(f) < 1e-12:
                break
            if f > 0:
                hi = tau
            else:
                lo = tau
            df = (3 * a3 * tau + 2 * a2) * tau + a1
            step = tau - f / df if df > 0 else -1.0
            tau = step if lo < step < hi else 0.5 * (lo + hi)
        return tau

    def time_law(self, t: float):
        """(z, dz/dt, d2z/dt2) at time t."""
        tau = self._tau(t)
        P = self.time_points
        u = 1.0 - tau
        z = u**3 * P[0] + 3 * u * u * tau * P[1] + 3 * u * tau * tau * P[2] + tau**3 * P[3]
        d = 3 * u * u * (P[1] - P[0]) + 6 * u * tau * (P[2] - P[1]) + 3 * tau * tau * (P[3] - P[2])
        dd = 6 * u * (P[2] - 2 * P[1] + P[0]) + 6 * tau * (P[3] - 2 * P[2] + P[1])
        dz_dt = d[1] / d[0]
        d2z = dd[1] / d[0] ** 2 - d[1] * dd[0] / d[0] ** 3
        return z[1], dz_dt, d2z

    def path(self, z: float):
        """(p, dp/dz, d2p/dz2) at parameter z."""
        p0, p1, p2, p3 = self.points
        u = 1.0 - z
        p = u**3 * p0 + 3 * u * u * z * p1 + 3 * u * z * z * p2 + z**3 * p3
        dp = 3 * u * u * (p1 - p0) + 6 * u * z * (p2 - p1) + 3 * z * z * (p3 - p2)
        ddp = 6 * u * (p2 - 2 * p1 + p0) + 6 * z * (p3 - 2 * p2 + p1)
        return p, dp, ddp

    def point(self, t: float):
        """(position, velocity, acceleration) of the plan at time t in [0, t_final]."""
        if self.t_final <= 0.0:
            return self.points[3].copy(), np.zeros(2), np.zeros(2)
        z, dz, ddz = self.time_law(t)
        p, dp, ddp = self.path(z)
        return p, dp * dz, ddp * dz * dz + dp * ddz

    def replan(self, t: float, p3, v3, duration: float) -> None:
        """Split the plan at time t, keep what lies ahead, and aim its end at p3 with velocity v3,
        ``duration`` from now."""
        p3, v3 = np.asarray(p3, float).copy(), np.asarray(v3, float).copy()
        z, dz, _ = self.time_law(t)
        _, dp, _ = self.path(z)
        h23 = self._line_length(p3, -v3)
        if h23 == 0.0:
            p2_new = p3.copy()
        else:
            run = min(self.replan_min_run / h23, 1.0)
            _, p2_new = closest_between_segments(
                self.points[0], self.points[1], p3 - v3 * h23, p3, (0.0, 1.0), (0.0, 1.0 - run)
            )
        _, p1, p2, p_end = self.points
        u = 1.0 - z
        q0 = self.path(z)[0]
        q1 = u * u * p1 + 2 * u * z * p2 + z * z * p_end
        self.points = np.array([q0, q1, u * p2_new + z * p3, p3])
        self.t_final = self._round(duration)
        lead = np.linalg.norm(self.points[1] - self.points[0])
        dz0 = np.linalg.norm(dp * dz) / lead / 3 if lead > 1e-9 else 0.0
        gap = np.linalg.norm(self.points[3] - self.points[2])
        dz3 = 0.0 if (h23 == 0.0 or gap < 1e-9) else np.linalg.norm(v3) / gap / 3
        self._time_law(dz0, dz3)

    def sample(self, max_steps: int | None = None) -> np.ndarray:
        """Rows [p (2), v (2), a (2)] at t = step, 2 step, ... up to t_final (or ``max_steps``)."""
        t_end = self.t_final if max_steps is None else min(self.t_final, max_steps * self.step)
        count = int(math.floor(t_end / self.step + 1e-6))
        rows = [np.concatenate(self.point((i + 1) * self.step)) for i in range(count)]
        return np.array(rows).reshape(count, 6)
