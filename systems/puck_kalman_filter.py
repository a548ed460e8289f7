"""PuckKalmanFilter: puck position and velocity from noisy 50 Hz observations, with rim bounces."""

import dataclasses
import math

import numpy as np
from pydrake.systems.framework import BasicVector, LeafSystem

from .puck_impacts import PUCK_MASS, PUCK_YAW_INERTIA, ImpactLaw
from .robot_frame import BASE_X
from .table_geometry import TableGeometry
from .tickets import declare_value_cache, untimed


@dataclasses.dataclass(frozen=True)
class KalmanConfig:
    """Filter parameters; the defaults suit SPEC section 9's noise and section 2's puck."""

    position_std: float = 0.005  # measurement noise of x and y [m]
    yaw_std: float = 0.008  # measurement noise of the yaw [rad]
    acceleration_std: float = 0.02  # process noise: white acceleration [m/s^2] (the damping is estimated, so small)
    # The spin changes at a bounce by the law (modelled) and at a hit (not): a yaw measurement that
    # surprises every hypothesis restarts the yaw rate with ``spin_restart_std``.
    yaw_acceleration_std: float = 1.0  # [rad/s^2]
    spin_restart_std: float = 10.0  # [rad/s]
    damping_rate: float = 0.5  # expected speed decay [1/s] (puck damping / mass), the prior of the estimate
    # The decay rate is estimated online (a fifth state): the evaluation's model mismatch changes
    # the puck's damping by up to +-50 % per episode, and a fixed rate biases the velocity.
    damping_rate_std: float = 0.15  # prior standard deviation of the rate [1/s]; 0 fixes it
    damping_rate_walk: float = 0.002  # random walk of the rate per step [1/s]
    damping_rate_bounds: tuple = (0.0, 2.0)  # the estimate is kept inside [1/s]
    # The bounce model is the world's impact law, given to the filter (PuckKalmanFilter's
    # ``impact_law``). Added velocity uncertainty at a bounce, per m/s of v_n: the evaluation's +-0.1 uniform mismatch
    # of the rim restitution has a standard deviation of 0.058.
    bounce_velocity_std: float = 0.06
    impact_tick: float = 0.001  # [s] the world's physics step: it tests for and resolves impacts at each tick's start
    # Near a rim whether the puck bounces in this step is uncertain, and getting it wrong flips v_n.
    # When the straight prediction ends within this many of its standard deviations of a rim line,
    # the prediction is split into "crossed" and "not crossed" and the measurement weighs the two.
    bounce_split_sigmas: float = 4.0
    min_component_weight: float = 1e-3  # lighter bounce hypotheses are dropped
    gate_chi2: float = 16.0  # measurements with a larger squared Mahalanobis distance are rejected
    rejects_before_reinit: int = 2  # consecutive rejections that restart the filter on the data
    initial_velocity_std: float = 1.0  # [m/s] at (re)initialisation


# Layout of the state vector. The first blocks hold the estimate (the moments of the mixture);
# the filter itself runs on up to two Gaussian components, each [weight, x, P, yaw, P_yaw].
_X, _P = slice(0, 5), slice(5, 30)  # [px, py, vx, vy, damping rate] and its covariance
_YAW, _PYAW = slice(30, 32), slice(32, 36)  # [yaw, yaw rate] and its covariance
_INIT, _REJECTS, _RAW = 36, 37, slice(38, 41)  # initialised, consecutive rejections, last raw z
_STATS = slice(41, 45)  # [updates, rejections, coasted steps, bounces predicted]
_COMPONENT_SIZE = 1 + 5 + 25 + 2 + 4
_COMPONENTS_START = 45
MAX_COMPONENTS = 2
STATE_SIZE = _COMPONENTS_START + MAX_COMPONENTS * _COMPONENT_SIZE
STATS_INDEX = {
    "updates": _STATS.start,
    "rejections": _STATS.start + 1,
    "coasted": _STATS.start + 2,
    "bounces": _STATS.start + 3,
}


def _clip(value: float, lo: float, hi: float) -> float:
    """np.clip of one float (min of max, as np.clip), without numpy's call overhead."""
    return min(max(value, lo), hi)


class PuckKalmanFilter(LeafSystem):
    """Estimates the puck's [x, y, x_dot, y_dot, yaw, yaw_rate] in the robot frame at 50 Hz.

    Model: constant velocity with the puck's exponential damping, the rims and the goal posts. The
    damping rate is a fifth state, estimated online (an extended Kalman filter: the motion is
    nonlinear in it). A prediction that crosses a rim line (outside the goal mouths) is reflected
    with the world's impact law (``ImpactLaw.rim_bounce``: e_n at the predicted speed, the tangential
    impulse on the contact point's slip with the component's yaw rate), its covariance carried
    through the law's linear map and inflated by ``bounce_velocity_std * |v_n|`` along the normal; a path
    that meets a goal post (a circle of the puck's radius around it, for the centre) bounces off
    the circle's normal by the same law, its covariance carried by the map's Jacobian.

    Near a rim or a post, whether the bounce happens in this step is uncertain, and a wrong answer
    flips the normal velocity. The filter is then a Gaussian sum: the prediction is split at the
    line (or the circle's edge) into "crossed" and "not crossed" truncated Gaussians, and up to
    ``MAX_COMPONENTS`` components are carried between steps (pairs merged by the least loss,
    Runnalls' cost; light ones dropped), so the next measurement settles what this one could not.
    The yaw joins the weighing: the world's law spins the puck at a bounce, so a bounce shows in
    the yaw at once. The estimate is the
    mixture's mean and covariance.

    Measurements: the noisy puck position (and yaw) of the challenge observation. A measurement
    identical to the previous one is a held sample (a tracking dropout): the filter coasts on its
    prediction. An outlier (squared Mahalanobis distance above ``gate_chi2``) is rejected; after
    ``rejects_before_reinit`` consecutive rejections (e.g. after a mallet hit, which the model does
    not know) the filter restarts on the data.

    The output is the posterior at the current time (the whole state vector in a cache entry),
    computed from the stored posterior of the
    previous control step and the current measurement; the periodic update stores it. So the
    estimate an agent reads between two simulator steps is up to date, and (x, P) live in the
    Context.

    .. pydrake_system::

        name: PuckKalmanFilter
        input_ports:
        - observation
        output_ports:
        - estimate
        - covariance
    """

    def __init__(
        self,
        config: KalmanConfig = KalmanConfig(),
        *,
        num_joints: int,
        control_period: float,
        table: TableGeometry = TableGeometry(),
        impact_law: ImpactLaw = ImpactLaw(),
        name: str = "puck_kalman_filter",
    ):
        """``impact_law``: the bounce model; the world's scenario gives it (PuckPhysicsConfig
        .impact_law()), the default is the world's default law."""
        super().__init__()
        self.set_name(name)
        self._c = config
        self._law = impact_law.validate()
        self._T = T = control_period
        self._table = table
        lo, hi = config.damping_rate_bounds
        if not (0.0 <= lo <= config.damping_rate <= hi):
            raise ValueError(
                f"damping_rate {config.damping_rate} must lie in damping_rate_bounds {config.damping_rate_bounds}"
            )
        if config.damping_rate_std < 0 or config.damping_rate_walk < 0:
            raise ValueError("damping_rate_std and damping_rate_walk must be >= 0")
        # White acceleration noise integrated over one step, and the rate's random walk.
        q = config.acceleration_std**2
        block = q * np.array([[T**3 / 3, T**2 / 2], [T**2 / 2, T]])
        Q = np.zeros((5, 5))
        Q[np.ix_([0, 2], [0, 2])] = block
        Q[np.ix_([1, 3], [1, 3])] = block
        Q[4, 4] = config.damping_rate_walk**2
        self._Q = Q
        qy = config.yaw_acceleration_std**2
        self._F_yaw = np.array([[1.0, T], [0.0, 1.0]])
        self._Q_yaw = qy * np.array([[T**3 / 3, T**2 / 2], [T**2 / 2, T]])
        self._R = config.position_std**2 * np.eye(2)
        self._R_yaw = config.yaw_std**2
        # Rim lines of the puck centre in R (the home robot's frame and the away robot's coincide).
        r = table.puck_radius
        self._x_lo = BASE_X - table.half_length + r
        self._x_hi = BASE_X + table.half_length - r
        self._y_hi = table.half_width - r
        self._posts = [np.array([BASE_X + px, py]) for px, py in table.posts]
        # d omega' / d v_t of a bounce, while the rim's friction bound does not bind.
        self._spin_gain = (1.0 - impact_law.rim_tangential_ratio) * PUCK_MASS * table.puck_radius / PUCK_YAW_INERTIA
        self._n = num_joints
        self._obs_port = self.DeclareVectorInputPort("observation", 6 + 2 * num_joints)
        self._index = self.DeclareDiscreteState(STATE_SIZE)
        self.DeclarePeriodicDiscreteUpdateEvent(control_period, 0.0, self._Update)
        self.DeclareVectorOutputPort("estimate", 6, self._CalcEstimate, prerequisites_of_calc=untimed(self))
        self.DeclareVectorOutputPort("covariance", 4, self._CalcCovariance, prerequisites_of_calc=untimed(self))
        # The posterior, computed once per step (a cache entry on inputs, state and parameters); the
        # outputs and the update read it.
        self._posterior_cache = declare_value_cache(self, "posterior", np.zeros(STATE_SIZE), self._posterior_value)

    def Reset(self, context) -> None:
        """Forgets the puck: the next measurement initialises the filter."""
        context.SetDiscreteState(self._index, np.zeros(STATE_SIZE))

    def stats(self, context) -> dict:
        s = context.get_discrete_state(self._index).get_value()[_STATS]
        return dict(zip(("updates", "rejections", "coasted", "bounces"), (int(v) for v in s)))

    # ---------------------------------------------------------------- the filter

    def transition(self, x: np.ndarray):
        """The free motion over one step from x = [p, v, rate]: (next x, its Jacobian F)."""
        T = self._T
        rate = _clip(float(x[4]), *self._c.damping_rate_bounds)
        a = math.exp(-rate * T)
        if rate > 1e-6:
            g = (1 - a) / rate
            dg = (T * a * rate - (1 - a)) / rate**2  # d g / d rate
        else:
            g, dg = T, -0.5 * T**2
        v = x[2:4]
        x_next = np.array([x[0] + g * v[0], x[1] + g * v[1], a * v[0], a * v[1], rate])
        F = np.eye(5)
        F[0, 2] = F[1, 3] = g
        F[2, 2] = F[3, 3] = a
        F[0:2, 4] = dg * v
        F[2:4, 4] = -T * a * v
        return x_next, F

    def predict_components(self, x: np.ndarray, P: np.ndarray, spin: float = 0.0, spin_var: float = 0.0) -> list:
        """One step of the motion model with rim reflections, as a Gaussian mixture.

        Returns a list of (weight, x, P, bounce), where bounce is None or, for a component that
        bounced, (time since the bounce, its variance, the spin after it, its variance). Whether the puck crosses a rim line in this step
        depends on where its straight path ends, which is Gaussian under (x, P). Far from a line the
        answer is sure and there is one component (reflected by the law when it crosses). Near a
        line the straight prediction is split at the line into two truncated Gaussians, "crossed"
        and "not crossed", each replaced by its moments (the rest of the state follows through its
        correlation with the normal position); the crossed part is then reflected. The measurement
        weighs the two (``step``). ``spin`` (variance ``spin_var``) is the puck's yaw rate, which the
        bounce law reads.
        """
        x_from = x
        xs, F = self.transition(x)
        Ps = F @ P @ F.T + self._Q
        components = [(1.0, xs, Ps, None)]
        for axis, lo, hi in self._rims(x_from, xs):
            split = []
            for w, xc, Pc, bounce in components:
                v_n = xc[2 + axis]
                if v_n == 0.0:
                    split.append((w, xc, Pc, bounce))
                    continue
                line = hi if v_n > 0 else lo
                sign = 1.0 if v_n > 0 else -1.0
                direction = np.zeros(5)
                direction[axis] = sign
                # "Above": the straight path ends past the line, so the puck crossed it.
                for above, p, xt, Pt in self._split(xc, Pc, direction, sign * line):
                    if above:
                        split.append((w * p, *self._reflect(xt, Pt, axis, line, spin, spin_var)))
                    else:
                        split.append((w * p, xt, Pt, bounce))
            components = split
        # The goal posts (points; the puck's centre bounces off a circle of its radius around
        # each): split on the path's lateral offset from the post, hit (inside the circle) or not.
        split = []
        for w, xc, Pc, bounce in components:
            post = self._post_in_reach(xc, Pc) if bounce is None else None
            if post is None:
                split.append((w, xc, Pc, bounce))
                continue
            c, lateral, offset = post
            r = self._table.puck_radius
            # Split at the circle's edge on the mean's side: "above" it (farther out) misses.
            side = 1.0 if offset >= 0 else -1.0
            for above, p, xt, Pt in self._split(xc, Pc, side * lateral, side * float(lateral[:2] @ c) + r):
                if above:
                    split.append((w * p, xt, Pt, bounce))
                else:
                    split.append((w * p, *self._post_bounce(xt, Pt, c, spin, spin_var)))
        return split

    def _split(self, x, P, direction, threshold) -> list:
        """The Gaussian (x, P) split on d = direction . x at ``threshold``: a list of (above, p, x, P),
        each part replaced by the moments of the truncated Gaussian (the rest of the state follows d
        through its correlation); a single part when the other is beyond ``bounce_split_sigmas``."""
        var = float(direction @ P @ direction)
        sd = math.sqrt(max(var, 1e-18))
        alpha = (float(direction @ x) - threshold) / sd  # > 0: the mean is above
        if alpha > self._c.bounce_split_sigmas:
            return [(True, 1.0, x, P)]
        if alpha < -self._c.bounce_split_sigmas:
            return [(False, 1.0, x, P)]
        p_above = 0.5 * math.erfc(-alpha / math.sqrt(2.0))
        pdf = math.exp(-0.5 * alpha * alpha) / math.sqrt(2.0 * math.pi)
        gain = P @ direction / max(var, 1e-18)
        parts = []
        for above, p in ((True, p_above), (False, 1.0 - p_above)):
            if p < 1e-9:
                continue
            # d = mean + sd * u, u standard normal truncated to u > -alpha (above) or below it.
            mean_u = pdf / p if above else -pdf / p
            var_u = max(1.0 - alpha * mean_u - mean_u * mean_u, 1e-6)
            xt = x + gain * (sd * mean_u)
            Pt = P - np.outer(gain, gain) * var * (1.0 - var_u)
            parts.append((above, p, xt, 0.5 * (Pt + Pt.T)))
        return parts

    def _post_in_reach(self, x, P):
        """(post, lateral direction, offset) of a goal post the step's straight path may touch, or
        None. The path is the step ending at x; lateral is the unit normal to the velocity (as a
        5-vector on the position) and offset the post-to-path distance along it."""
        v = x[2:4]
        speed = math.hypot(v[0], v[1])
        r = self._table.puck_radius
        reach = r + speed * self._T + 0.05
        if speed < 1e-3 or min(abs(x[0] - c[0]) for c in self._posts[::2]) > reach:
            return None
        p_end = x[:2]
        p_start = p_end - v * self._T
        u = v / speed
        lateral = np.array([-u[1], u[0], 0.0, 0.0, 0.0])
        for c in self._posts:
            if math.hypot(p_end[0] - c[0], p_end[1] - c[1]) > reach:
                continue
            offset = float(lateral[:2] @ (p_end - c))
            sd = math.sqrt(max(float(lateral @ P @ lateral), 1e-18))
            if abs(offset) > r + self._c.bounce_split_sigmas * sd:
                continue
            along = float(u @ (c - p_start))  # the closest approach, along the path from its start
            reach = math.sqrt(max(r * r - offset * offset, 0.0))
            # Touches within the step: the circle entered before the step's end, and not left behind.
            if along - reach <= speed * self._T and along > -reach:
                return c, lateral, offset
        return None

    def _post_map(self, x, c, spin=0.0):
        """The step ending at x (straight) redone with a bounce off the post c, the puck spinning at
        ``spin``: (x after, time since the bounce, v_t before it, speed of approach, normal, spin
        after), or None when the path does not touch it."""
        T, r = self._T, self._table.puck_radius
        rate = _clip(float(x[4]), *self._c.damping_rate_bounds)

        def travel(t):  # distance factor of the damped slide over t: (1 - exp(-rate t)) / rate
            return (1.0 - np.exp(-rate * t)) / rate if rate > 1e-6 else t

        # Back to the step's start (x is the end of the straight, damped step).
        v0 = x[2:4] * math.exp(rate * T)
        p0 = x[:2] - travel(T) * v0
        # The world's test, at the start of each physics tick of the step: the puck moves toward
        # the post along the normal of that moment and the gap closes within the tick. (On a graze
        # this fires a tick or two before the exact contact, with a normal turned by some degrees.)
        tick = self._c.impact_tick
        times = np.arange(max(int(round(T / tick)), 1)) * tick
        d = p0 + np.outer(travel(times), v0) - c
        velocities = np.outer(np.exp(-rate * times), v0)
        dist = np.hypot(d[:, 0], d[:, 1])
        n_all = d / np.maximum(dist, 1e-9)[:, None]
        v_n_all = np.sum(n_all * velocities, axis=1)
        touching = (v_n_all < 0.0) & (dist - r + tick * v_n_all < 0.0)
        if not touching.any():
            return None
        j = int(np.argmax(touching))
        t_hit, n, v_n, v = times[j], n_all[j], float(v_n_all[j]), velocities[j]
        p_hit = c + d[j]
        t = np.array([-n[1], n[0]])
        v_t = float(v @ t)
        v_n_after, v_t_after, spin_after = self._law.rim_bounce(v_n, v_t, spin, r)
        v_after = v_n_after * n + v_t_after * t
        x_after = x.copy()
        x_after[:2] = p_hit + v_after * travel(T - t_hit)
        x_after[2:4] = v_after * math.exp(-rate * (T - t_hit))
        return x_after, T - t_hit, v_t, -v_n, n, spin_after

    def _post_bounce(self, x, P, c, spin=0.0, spin_var=0.0):
        """(x, P, bounce) of a straight prediction whose path hits the post c: the law applied at
        the contact (as on a rim, with the circle's normal), P carried by the map's Jacobian."""
        mapped = self._post_map(x, c, spin)
        if mapped is None:
            return x, P, None
        x_after, t_after, v_t, v_approach, n, spin_after = mapped
        J = np.eye(5)
        h = 1e-6
        for i in range(4):
            dx = np.zeros(5)
            dx[i] = h
            plus, minus = self._post_map(x + dx, c, spin), self._post_map(x - dx, c, spin)
            if plus is None or minus is None:
                continue
            J[:, i] = (plus[0] - minus[0]) / (2 * h)
        P_after = J @ P @ J.T
        P_after[2:4, 2:4] += (self._c.bounce_velocity_std * v_approach) ** 2 * np.outer(n, n)
        speed = max(math.hypot(x[2], x[3]), 1e-3)
        u = x[2:4] / speed
        var_t_after = float(u @ P[:2, :2] @ u) / speed**2
        k = self._spin_gain
        tangent = np.array([-n[1], n[0]])
        var_v_t = float(tangent @ P[2:4, 2:4] @ tangent)
        var_spin = k * k * var_v_t + (1.0 - k * self._table.puck_radius) ** 2 * spin_var
        return x_after, 0.5 * (P_after + P_after.T), (t_after, var_t_after, spin_after, var_spin)

    def _reflect(self, x, P, axis, line, spin=0.0, spin_var=0.0):
        """(x, P) of a straight prediction that crossed a rim line, reflected about it with the bounce
        law (the puck spinning at ``spin``, variance ``spin_var``) and the bounce's added
        uncertainty, and the bounce's (time since, its variance, spin after, its variance).

        The law acts along n, the rim's inward normal, and t = z x n; the spin after it tells a
        bounce apart in the yaw.
        """
        c, r = self._c, self._table.puck_radius
        v_n = x[2 + axis]
        sign = 1.0 if v_n > 0 else -1.0  # +1: the rim at the high line (inward normal -axis)
        overshoot = (x[axis] - line) * sign
        speed_n = max(abs(v_n), 1e-3)
        t_after = min(max(overshoot / speed_n, 0.0), self._T)
        var_t_after = P[axis, axis] / speed_n**2
        # t = z x n: n = (0, -sign) on a side rim gives t = (sign, 0); n = (-sign, 0) on an end rim
        # gives t = (0, -sign).
        t_sign = sign if axis == 1 else -sign
        v_t, var_v_t = t_sign * x[3 - axis], P[3 - axis, 3 - axis]
        along_n, along_t, spin_after = self._law.rim_bounce(-abs(v_n), v_t, spin, r)
        k = self._spin_gain
        bounce = (t_after, var_t_after, spin_after, k * k * var_v_t + (1.0 - k * r) ** 2 * spin_var)
        e = along_n / abs(v_n) if v_n != 0.0 else self._law.rim_e(0.0)
        # The tangential map's slope: the law's ratio, or 1 where the friction bound holds it.
        ratio = self._law.rim_tangential_ratio
        sticking = v_t - (1.0 - ratio) * (v_t - spin * r)
        slope = ratio if abs(along_t - sticking) <= 1e-12 * max(1.0, abs(v_t)) else 1.0
        M = np.eye(5)
        M[axis, axis] = -e
        M[2 + axis, 2 + axis] = -e
        M[3 - axis, 3 - axis] = slope
        offset = np.zeros(5)
        offset[axis] = (1 + e) * line
        offset[3 - axis] = t_sign * along_t - slope * x[3 - axis]
        x = M @ x + offset
        P = M @ P @ M.T
        P[2 + axis, 2 + axis] += (c.bounce_velocity_std * v_n) ** 2
        return x, P, bounce

    @classmethod
    def _merge_cost(cls, a, b) -> float:
        """Runnalls' merge cost of two (weight, x, P, ...) components over [p, v]."""
        _, P = cls.merge([(a[0], a[1][:4], a[2][:4, :4]), (b[0], b[1][:4], b[2][:4, :4])])

        def log_det(M):
            return np.linalg.slogdet(M)[1]

        return 0.5 * ((a[0] + b[0]) * log_det(P) - a[0] * log_det(a[2][:4, :4]) - b[0] * log_det(b[2][:4, :4]))

    @staticmethod
    def merge(components) -> tuple:
        """The mean and covariance of a weighted list of (weight, x, P, ...) components."""
        if len(components) == 1:
            return components[0][1].copy(), components[0][2].copy()
        total = sum(c[0] for c in components)
        mean = sum(c[0] * c[1] for c in components) / total
        cov = sum(c[0] * (c[2] + np.outer(c[1] - mean, c[1] - mean)) for c in components) / total
        return mean, 0.5 * (cov + cov.T)

    def predict(self, x: np.ndarray, P: np.ndarray, spin: float = 0.0):
        """One step of the motion model with rim reflections, merged into one Gaussian;
        returns (x, P, bounced), bounced when the bounce is the likelier outcome."""
        components = self.predict_components(x, P, spin)
        p_bounce = sum(c[0] for c in components if c[3] is not None)
        x, P = self.merge(components)
        return x, P, p_bounce > 0.5

    def _rims(self, x_from: np.ndarray, x_to: np.ndarray):
        """(axis, low line, high line) of the rims that apply to the step from ``x_from`` to ``x_to``.

        The side rims always do. An end rim does unless the path crosses its line through the goal
        mouth: the lateral position is taken where the path crosses the line, not at the step's end
        (a puck entering the goal near a post ends the step beside the post, inside the goal).
        """
        # The rim proper ends at the goal posts; a puck crossing nearer the middle passes the line
        # or meets a post (``predict_components``).
        mouth = self._table.goal_half_width
        rims = [(1, -self._y_hi, self._y_hi)]
        if not self._x_lo <= x_from[0] <= self._x_hi:
            return rims  # already past an end line: inside a goal, no end rim to bounce off
        y = x_to[1]
        for line in (self._x_lo, self._x_hi):
            if (x_from[0] - line) * (x_to[0] - line) < 0.0:
                y = x_from[1] + (line - x_from[0]) / (x_to[0] - x_from[0]) * (x_to[1] - x_from[1])
        if abs(y) >= mouth:
            rims.append((0, self._x_lo, self._x_hi))
        return rims

    def _update(self, x, P, z):
        """Kalman update of (x, P) with position z; returns (x, P, log-likelihood, squared distance)."""
        innovation = z[:2] - x[:2]
        S = P[:2, :2] + self._R
        det = S[0, 0] * S[1, 1] - S[0, 1] * S[1, 0]
        S_inv = np.array([[S[1, 1], -S[0, 1]], [-S[1, 0], S[0, 0]]]) / det
        d2 = float(innovation @ S_inv @ innovation)
        K = P[:, :2] @ S_inv
        x = x + K @ innovation
        x[4] = min(max(x[4], self._c.damping_rate_bounds[0]), self._c.damping_rate_bounds[1])
        P = P - K @ P[:2, :]
        P = 0.5 * (P + P.T)
        return x, P, -0.5 * d2 - 0.5 * math.log(det), d2

    def step(self, state: np.ndarray, z: np.ndarray) -> np.ndarray:
        """The posterior state vector after measurement ``z`` = [x, y, yaw] (pure function)."""
        s = state.copy()
        c = self._c
        if s[_INIT] < 0.5:
            return self._initialise(s, z, velocity=np.zeros(2))
        predicted = []  # (weight, x, P, yaw, P_yaw)
        p_bounce = 0.0
        for w, x, P, yaw, P_yaw in self.components(s):
            for wc, xc, Pc, bounce in self.predict_components(x, P, float(yaw[1]), float(P_yaw[1, 1])):
                predicted.append((w * wc, xc, Pc, *self._yaw_prediction(yaw, P_yaw, bounce)))
                p_bounce += w * wc if bounce is not None else 0.0
        s[_STATS.start + 3] += p_bounce > 0.5
        if np.array_equal(z, s[_RAW]):
            s[_STATS.start + 2] += 1  # a held sample: coast
            return self._store(s, predicted)
        # Each component updated by the measurement and weighed by its prior and likelihood. The
        # yaw joins the weighing (a bounce sets the spin) unless it surprises every component (an
        # unmodelled spin change, e.g. a hit): then the yaw rate restarts.
        updated, log_ls, log_ls_yaw, d2, d2_yaw = [], [], [], np.inf, np.inf
        for w, xc, Pc, yc, Pyc in predicted:
            xu, Pu, log_l, d2c = self._update(xc, Pc, z)
            yu, Pyu, log_l_yaw, d2y = self._update_yaw(yc, Pyc, z[2])
            updated.append([w, xu, Pu, yu, Pyu])
            log_ls.append(log_l)
            log_ls_yaw.append(log_l_yaw)
            d2, d2_yaw = min(d2, d2c), min(d2_yaw, d2y)
        if d2 > c.gate_chi2:
            s[_REJECTS] += 1
            s[_STATS.start + 1] += 1
            if s[_REJECTS] >= c.rejects_before_reinit:
                return self._initialise(s, z, velocity=(z[:2] - s[_RAW][:2]) / self._T)
            s[_RAW] = z
            return self._store(s, predicted)
        s[_REJECTS] = 0
        s[_STATS.start] += 1
        s[_RAW] = z
        spin_known = d2_yaw <= c.gate_chi2
        if spin_known:
            log_ls = [a + b for a, b in zip(log_ls, log_ls_yaw)]
        best = max(log_ls)
        for u, log_l in zip(updated, log_ls):
            u[0] *= math.exp(log_l - best)
            if not spin_known:
                u[3] = np.array([z[2], u[3][1]])
                u[4] = np.diag([c.yaw_std**2, c.spin_restart_std**2])
        return self._store(s, updated)

    def components(self, s: np.ndarray) -> list:
        """The stored Gaussian components (weight, x, P, yaw, P_yaw) of a state vector."""
        out = []
        for i in range(MAX_COMPONENTS):
            block = s[_COMPONENTS_START + i * _COMPONENT_SIZE : _COMPONENTS_START + (i + 1) * _COMPONENT_SIZE]
            if block[0] > 0.0:
                out.append((block[0], block[1:6], block[6:31].reshape(5, 5), block[31:33], block[33:37].reshape(2, 2)))
        return out

    def _store(self, s: np.ndarray, components) -> np.ndarray:
        """Writes ``components`` into s, reduced to at most MAX_COMPONENTS (weights under
        ``min_component_weight`` dropped, then the closest pairs merged), and their moments as the
        estimate."""
        total = sum(comp[0] for comp in components)
        components = sorted(((comp[0] / total, *comp[1:]) for comp in components), key=lambda comp: -comp[0])
        if len(components) > 1:
            components = [comp for comp in components if comp[0] > self._c.min_component_weight]
        while len(components) > MAX_COMPONENTS:
            # Merge the pair whose merge loses the least (Runnalls' bound on the KL divergence, on
            # the position and velocity): two "bounced" hypotheses rather than a bounced and a
            # not-bounced one.
            best = None
            for i in range(len(components)):
                for j in range(i + 1, len(components)):
                    cost = self._merge_cost(components[i], components[j])
                    if best is None or cost < best[0]:
                        best = (cost, i, j)
            _, i, j = best
            merged = self._merge_components([components[i], components[j]])
            components = [comp for k, comp in enumerate(components) if k not in (i, j)]
            components.append(merged)
        total = sum(comp[0] for comp in components)
        s[_COMPONENTS_START:] = 0.0
        for i, (w, x, P, yaw, P_yaw) in enumerate(components):
            yaw = np.array([math.remainder(yaw[0], 2 * math.pi), yaw[1]])
            start = _COMPONENTS_START + i * _COMPONENT_SIZE
            s[start : start + _COMPONENT_SIZE] = np.concatenate([[w / total], x, np.ravel(P), yaw, np.ravel(P_yaw)])
        _, x, P, yaw, P_yaw = self._merge_components(components)
        yaw[0] = math.remainder(yaw[0], 2 * math.pi)
        s[_X], s[_P], s[_YAW], s[_PYAW] = x, P.ravel(), yaw, P_yaw.ravel()
        return s

    def _merge_components(self, components) -> tuple:
        """One (weight, x, P, yaw, P_yaw) with the moments of weighted full components."""
        x, P = self.merge([(comp[0], comp[1], comp[2]) for comp in components])
        yaw, P_yaw = self._merge_yaw([(comp[0], comp[3], comp[4]) for comp in components])
        return sum(comp[0] for comp in components), x, P, yaw, P_yaw

    def _yaw_prediction(self, yaw, P_yaw, bounce):
        """[yaw, yaw rate] and covariance one step on; a bounce ``t_after`` before the step's end sets
        the spin (its time and spin uncertain as given)."""
        if bounce is None:
            return self._F_yaw @ yaw, self._F_yaw @ P_yaw @ self._F_yaw.T + self._Q_yaw
        t_after, var_t_after, spin, var_spin = bounce
        J = np.array([[1.0, self._T - t_after], [0.0, 0.0]])
        mean = np.array([yaw[0] + yaw[1] * (self._T - t_after) + spin * t_after, spin])
        cov = J @ P_yaw @ J.T + self._Q_yaw
        cov[0, 0] += (spin - yaw[1]) ** 2 * var_t_after + t_after**2 * var_spin
        cov[0, 1] += t_after * var_spin
        cov[1, 0] += t_after * var_spin
        cov[1, 1] += var_spin
        return mean, cov

    def _update_yaw(self, yaw, P_yaw, z_yaw):
        """Kalman update of [yaw, yaw rate] with a yaw measurement (the innovation wrapped, the yaw
        an angle); returns (yaw, P, log-likelihood, squared distance)."""
        nu = math.remainder(z_yaw - yaw[0], 2 * math.pi)
        S = P_yaw[0, 0] + self._R_yaw
        K = P_yaw[:, 0] / S
        P = P_yaw - np.outer(K, P_yaw[0, :])
        return yaw + K * nu, 0.5 * (P + P.T), -0.5 * nu * nu / S - 0.5 * math.log(S), nu * nu / S

    @staticmethod
    def _merge_yaw(components):
        """The moments of weighted (weight, yaw, P_yaw) components, angles relative to the first."""
        ref = components[0][1][0]
        shifted = []
        for w, y, Py in components:
            y = y.copy()
            y[0] = ref + math.remainder(y[0] - ref, 2 * math.pi)
            shifted.append((w, y, Py))
        return PuckKalmanFilter.merge(shifted)

    def _initialise(self, s, z, velocity):
        c = self._c
        # A restart (e.g. after a hit) keeps the damping rate learnt so far.
        rate = s[_X][4] if s[_INIT] > 0.5 else c.damping_rate
        rate_var = s[_P].reshape(5, 5)[4, 4] if s[_INIT] > 0.5 else c.damping_rate_std**2
        x = np.concatenate([z[:2], velocity, [rate]])
        P = np.diag([c.position_std**2] * 2 + [c.initial_velocity_std**2] * 2 + [rate_var])
        yaw = np.array([z[2], 0.0])
        P_yaw = np.diag([c.yaw_std**2, c.spin_restart_std**2])
        s[_INIT] = 1.0
        s[_REJECTS] = 0.0
        s[_RAW] = z
        return self._store(s, [(1.0, x, P, yaw, P_yaw)])

    def _posterior_value(self, context) -> np.ndarray:
        obs = self._obs_port.Eval(context)
        state = context.get_discrete_state(self._index).get_value()
        return np.array(self.step(state, obs[0:3]), dtype=float)

    def _posterior(self, context) -> np.ndarray:
        return self._posterior_cache.Eval(context)

    def _Update(self, context, discrete_state):
        discrete_state.set_value(self._index, self._posterior(context))

    def _CalcEstimate(self, context, output: BasicVector):
        s = self._posterior(context)
        output.SetFromVector(np.concatenate([s[_X][:4], s[_YAW]]))

    def _CalcCovariance(self, context, output: BasicVector):
        """Variances of [x, y, x_dot, y_dot]."""
        s = self._posterior(context)
        output.SetFromVector(np.diag(s[_P].reshape(5, 5))[:4])
