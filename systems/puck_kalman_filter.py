"""PuckKalmanFilter: puck position and velocity from noisy 50 Hz observations, with rim bounces."""

import dataclasses
import math

import numpy as np
from pydrake.systems.framework import BasicVector, LeafSystem

from .robot_frame import BASE_X
from .table_geometry import TableGeometry
from .tickets import untimed


@dataclasses.dataclass(frozen=True)
class KalmanConfig:
    """Filter parameters; the defaults suit SPEC section 9's noise and section 2's puck."""

    position_std: float = 0.005  # measurement noise of x and y [m]
    yaw_std: float = 0.008  # measurement noise of the yaw [rad]
    acceleration_std: float = 0.02  # process noise: white acceleration [m/s^2] (the damping is estimated, so small)
    yaw_acceleration_std: float = 20.0  # [rad/s^2]
    damping_rate: float = 0.5  # expected speed decay [1/s] (puck damping / mass), the prior of the estimate
    # The decay rate is estimated online (a fifth state): the evaluation's model mismatch changes
    # the puck's damping by up to +-50 % per episode, and a fixed rate biases the velocity.
    damping_rate_std: float = 0.15  # prior standard deviation of the rate [1/s]; 0 fixes it
    damping_rate_walk: float = 0.002  # random walk of the rate per step [1/s]
    damping_rate_bounds: tuple = (0.0, 2.0)  # the estimate is kept inside [1/s]
    rim_restitution: float = 0.77  # bounce model: v_n' = -e v_n
    rim_tangential_ratio: float = 0.85  # v_t' = ratio v_t
    bounce_velocity_std: float = 0.12  # added velocity uncertainty at a bounce, per m/s of v_n
    # Near a rim the step of the bounce is uncertain, and a one-step error flips v_n. When the
    # straight prediction ends within this many position standard deviations (plus half a step of
    # travel) of a rim line, the filter also weighs the other hypothesis (bounced / not yet) and
    # keeps the one the measurement makes more likely.
    bounce_timing_sigmas: float = 3.0
    gate_chi2: float = 16.0  # measurements with a larger squared Mahalanobis distance are rejected
    rejects_before_reinit: int = 2  # consecutive rejections that restart the filter on the data
    initial_velocity_std: float = 1.0  # [m/s] at (re)initialisation


# Layout of the state vector.
_X, _P = slice(0, 5), slice(5, 30)  # [px, py, vx, vy, damping rate] and its covariance
_YAW, _PYAW = slice(30, 32), slice(32, 36)  # [yaw, yaw rate] and its covariance
_INIT, _REJECTS, _RAW = 36, 37, slice(38, 41)  # initialised, consecutive rejections, last raw z
_STATS = slice(41, 45)  # [updates, rejections, coasted steps, bounces predicted]
STATE_SIZE = 45
STATS_INDEX = {"updates": _STATS.start, "rejections": _STATS.start + 1, "coasted": _STATS.start + 2,
               "bounces": _STATS.start + 3}


class PuckKalmanFilter(LeafSystem):
    """Estimates the puck's [x, y, x_dot, y_dot, yaw, yaw_rate] in the robot frame at 50 Hz.

    Model: constant velocity with the puck's exponential damping, and the rims. The damping rate
    is a fifth state, estimated online (an extended Kalman filter: the motion is nonlinear in it). When a prediction
    crosses a rim line (outside the goal mouths) the state is reflected with the configured law
    (``v_n' = -e v_n``, ``v_t' = ratio v_t``), the covariance is carried through the same linear map
    and inflated by ``bounce_velocity_std * |v_n|`` along the normal.

    Measurements: the noisy puck position (and yaw) of the challenge observation. A measurement
    identical to the previous one is a held sample (a tracking dropout): the filter coasts on its
    prediction. An outlier (squared Mahalanobis distance above ``gate_chi2``) is rejected; after
    ``rejects_before_reinit`` consecutive rejections (e.g. after a mallet hit, which the model does
    not know) the filter restarts on the data.

    The output is the posterior at the current time, computed from the stored posterior of the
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

    def __init__(self, config: KalmanConfig = KalmanConfig(), *, num_joints: int, control_period: float,
                 table: TableGeometry = TableGeometry(), name: str = "puck_kalman_filter"):
        super().__init__()
        self.set_name(name)
        self._c = config
        self._T = T = control_period
        self._table = table
        lo, hi = config.damping_rate_bounds
        if not (0.0 <= lo <= config.damping_rate <= hi):
            raise ValueError(f"damping_rate {config.damping_rate} must lie in damping_rate_bounds {config.damping_rate_bounds}")
        if config.damping_rate_std < 0 or config.damping_rate_walk < 0:
            raise ValueError("damping_rate_std and damping_rate_walk must be >= 0")
        # White acceleration noise integrated over one step, and the rate's random walk.
        q = config.acceleration_std ** 2
        block = q * np.array([[T ** 3 / 3, T ** 2 / 2], [T ** 2 / 2, T]])
        Q = np.zeros((5, 5))
        Q[np.ix_([0, 2], [0, 2])] = block
        Q[np.ix_([1, 3], [1, 3])] = block
        Q[4, 4] = config.damping_rate_walk ** 2
        self._Q = Q
        qy = config.yaw_acceleration_std ** 2
        self._F_yaw = np.array([[1.0, T], [0.0, 1.0]])
        self._Q_yaw = qy * np.array([[T ** 3 / 3, T ** 2 / 2], [T ** 2 / 2, T]])
        self._R = config.position_std ** 2 * np.eye(2)
        self._R_yaw = config.yaw_std ** 2
        # Rim lines of the puck centre in R (the home robot's frame and the away robot's coincide).
        r = table.puck_radius
        self._x_lo = BASE_X - table.half_length + r
        self._x_hi = BASE_X + table.half_length - r
        self._y_hi = table.half_width - r
        self._n = num_joints
        self._obs_port = self.DeclareVectorInputPort("observation", 6 + 2 * num_joints)
        self._index = self.DeclareDiscreteState(STATE_SIZE)
        self.DeclarePeriodicDiscreteUpdateEvent(control_period, 0.0, self._Update)
        self.DeclareVectorOutputPort("estimate", 6, self._CalcEstimate, prerequisites_of_calc=untimed(self))
        self.DeclareVectorOutputPort("covariance", 4, self._CalcCovariance, prerequisites_of_calc=untimed(self))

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
        rate = float(np.clip(x[4], *self._c.damping_rate_bounds))
        a = math.exp(-rate * T)
        if rate > 1e-6:
            g = (1 - a) / rate
            dg = (T * a * rate - (1 - a)) / rate ** 2  # d g / d rate
        else:
            g, dg = T, -0.5 * T ** 2
        v = x[2:4]
        x_next = np.array([x[0] + g * v[0], x[1] + g * v[1], a * v[0], a * v[1], rate])
        F = np.eye(5)
        F[0, 2] = F[1, 3] = g
        F[2, 2] = F[3, 3] = a
        F[0:2, 4] = dg * v
        F[2:4, 4] = -T * a * v
        return x_next, F

    def predict(self, x: np.ndarray, P: np.ndarray):
        """One step of the motion model with rim reflections; returns (x, P, bounced)."""
        x_from = x
        x, F = self.transition(x)
        P = F @ P @ F.T + self._Q
        bounced = False
        c = self._c
        for axis, lo, hi in self._rims(x_from, x):
            line = hi if x[axis] > hi else (lo if x[axis] < lo else None)
            if line is None:
                continue
            bounced = True
            e, ratio = c.rim_restitution, c.rim_tangential_ratio
            other = 1 - axis
            # Reflect the overshoot about the rim line and apply the law to the velocity.
            M = np.eye(5)
            M[axis, axis] = -e
            M[2 + axis, 2 + axis] = -e
            M[2 + other, 2 + other] = ratio
            offset = np.zeros(5)
            offset[axis] = (1 + e) * line
            v_n = x[2 + axis]
            x = M @ x + offset
            P = M @ P @ M.T
            P[2 + axis, 2 + axis] += (c.bounce_velocity_std * v_n) ** 2
        return x, P, bounced

    def _rims(self, x_from: np.ndarray, x_to: np.ndarray):
        """(axis, low line, high line) of the rims that apply to the step from ``x_from`` to ``x_to``.

        The side rims always do. An end rim does unless the path crosses its line through the goal
        mouth: the lateral position is taken where the path crosses the line, not at the step's end
        (a puck entering the goal near a post ends the step beside the post, inside the goal).
        """
        # A puck whose centre is within a radius of a goal post hits the post: treated as the rim.
        mouth = self._table.goal_half_width - self._table.puck_radius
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

    def alternative(self, x: np.ndarray, P: np.ndarray):
        """The other bounce hypothesis for a prior (x, P) whose step ends close to a rim, or None.

        Returns (x, P, probability of the alternative before the measurement).

        If the straight prediction crosses the rim line by a little, the alternative is "not yet":
        the puck still approaches, touching the line. If it stops short by a little, the
        alternative is "bounced late in the step": at the line, reflected by the law, with the
        velocity uncertainty of a bounce.
        """
        c = self._c
        xs, F = self.transition(x)
        Ps = F @ P @ F.T + self._Q
        for axis, lo, hi in self._rims(x, xs):
            v_n = xs[2 + axis]
            line = hi if v_n > 0 else lo
            overshoot = (xs[axis] - line) * np.sign(v_n)  # > 0: the straight path crossed
            band = c.bounce_timing_sigmas * math.sqrt(Ps[axis, axis]) + 0.5 * abs(v_n) * self._T
            if v_n == 0 or abs(overshoot) > band:
                continue
            alt = xs.copy()
            alt[axis] = line
            P_alt = Ps.copy()
            if overshoot <= 0:  # predicted short of the rim: the alternative is a late bounce
                e, ratio = c.rim_restitution, c.rim_tangential_ratio
                M = np.eye(5)
                M[2 + axis, 2 + axis] = -e
                M[3 - axis, 3 - axis] = ratio
                alt = M @ alt
                P_alt = M @ P_alt @ M.T
                P_alt[2 + axis, 2 + axis] += (c.bounce_velocity_std * v_n) ** 2
            # Probability that the path really crossed the line, from the normal position's spread.
            crossed = 0.5 * (1 + math.erf(overshoot / math.sqrt(2 * Ps[axis, axis])))
            return alt, P_alt, (1 - crossed) if overshoot > 0 else crossed
        return None

    def _update(self, x, P, z):
        """Kalman update of (x, P) with position z; returns (x, P, log-likelihood, squared distance)."""
        innovation = z[:2] - x[:2]
        S = P[:2, :2] + self._R
        S_inv = np.linalg.inv(S)
        d2 = float(innovation @ S_inv @ innovation)
        K = P[:, :2] @ S_inv
        x = x + K @ innovation
        x[4] = min(max(x[4], self._c.damping_rate_bounds[0]), self._c.damping_rate_bounds[1])
        P = P - K @ P[:2, :]
        P = 0.5 * (P + P.T)
        return x, P, -0.5 * d2 - 0.5 * math.log(np.linalg.det(S)), d2

    def step(self, state: np.ndarray, z: np.ndarray) -> np.ndarray:
        """The posterior state vector after measurement ``z`` = [x, y, yaw] (pure function)."""
        s = state.copy()
        c = self._c
        if s[_INIT] < 0.5:
            return self._initialise(s, z, velocity=np.zeros(2))
        x_prior = s[_X]
        P_prior = s[_P].reshape(5, 5)
        x, P, bounced = self.predict(x_prior, P_prior)
        s[_STATS.start + 3] += bounced
        yaw = self._F_yaw @ s[_YAW]
        P_yaw = self._F_yaw @ s[_PYAW].reshape(2, 2) @ self._F_yaw.T + self._Q_yaw
        held = np.array_equal(z, s[_RAW])
        if held:
            s[_STATS.start + 2] += 1
        else:
            x_new, P_new, log_l, d2 = self._update(x, P, z)
            other = self.alternative(x_prior, P_prior)
            if other is not None:
                # Two bounce hypotheses: weigh them by prior and likelihood, keep the moments.
                x_b, P_b, log_l_b, d2_b = self._update(other[0], other[1], z)
                p_b = other[2]
                w_b = p_b * math.exp(log_l_b) / (p_b * math.exp(log_l_b) + (1 - p_b) * math.exp(log_l) + 1e-300)
                mean = (1 - w_b) * x_new + w_b * x_b
                da, db = x_new - mean, x_b - mean
                P_new = (1 - w_b) * (P_new + np.outer(da, da)) + w_b * (P_b + np.outer(db, db))
                x_new = mean
                d2 = min(d2, d2_b)
            if d2 > c.gate_chi2:
                s[_REJECTS] += 1
                s[_STATS.start + 1] += 1
                if s[_REJECTS] >= c.rejects_before_reinit:
                    velocity = (z[:2] - s[_RAW][:2]) / self._T
                    return self._initialise(s, z, velocity=velocity)
            else:
                s[_REJECTS] = 0
                s[_STATS.start] += 1
                x, P = x_new, P_new
                # Yaw: an angle, so the innovation is wrapped.
                nu = math.remainder(z[2] - yaw[0], 2 * math.pi)
                S_yaw = P_yaw[0, 0] + self._R_yaw
                K_yaw = P_yaw[:, 0] / S_yaw
                yaw = yaw + K_yaw * nu
                P_yaw = P_yaw - np.outer(K_yaw, P_yaw[0, :])
            s[_RAW] = z
        yaw[0] = math.remainder(yaw[0], 2 * math.pi)
        s[_X] = x
        s[_P] = P.ravel()
        s[_YAW] = yaw
        s[_PYAW] = P_yaw.ravel()
        return s

    def _initialise(self, s, z, velocity):
        c = self._c
        # A restart (e.g. after a hit) keeps the damping rate learnt so far.
        rate = s[_X][4] if s[_INIT] > 0.5 else c.damping_rate
        rate_var = s[_P].reshape(5, 5)[4, 4] if s[_INIT] > 0.5 else c.damping_rate_std ** 2
        s[_X] = np.concatenate([z[:2], velocity, [rate]])
        s[_P] = np.diag([c.position_std ** 2] * 2 + [c.initial_velocity_std ** 2] * 2 + [rate_var]).ravel()
        s[_YAW] = [z[2], 0.0]
        s[_PYAW] = np.diag([c.yaw_std ** 2, 10.0 ** 2]).ravel()
        s[_INIT] = 1.0
        s[_REJECTS] = 0.0
        s[_RAW] = z
        return s

    def _posterior(self, context) -> np.ndarray:
        obs = self._obs_port.Eval(context)
        state = context.get_discrete_state(self._index).get_value()
        return self.step(state, obs[0:3])

    def _Update(self, context, discrete_state):
        discrete_state.set_value(self._index, self._posterior(context))

    def _CalcEstimate(self, context, output: BasicVector):
        s = self._posterior(context)
        output.SetFromVector(np.concatenate([s[_X][:4], s[_YAW]]))

    def _CalcCovariance(self, context, output: BasicVector):
        """Variances of [x, y, x_dot, y_dot]."""
        s = self._posterior(context)
        output.SetFromVector(np.diag(s[_P].reshape(5, 5))[:4])
