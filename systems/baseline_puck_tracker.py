"""BaselinePuckTracker: the challenge baseline's Kalman puck tracker with its rim-bounce map (SPEC section 11)."""

import dataclasses
import math

import numpy as np
from pydrake.systems.framework import BasicVector, LeafSystem

from .robot_frame import BASE_X
from .table_geometry import TableGeometry
from .tickets import declare_value_cache, untimed

# Velocity uncertainty added at a bounce, in the rim's local frame [x, y, v_t, v_n, yaw, yaw rate]:
# the baseline's fitted collision covariance.
_BOUNCE_COVARIANCE = np.array(
    [
        [0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
        [0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
        [0.0, 0.0, 2.09562546e-01, 3.46276805e-02, 0.0, -1.03489604e00],
        [0.0, 0.0, 3.46276805e-02, 9.41218351e-02, 0.0, -1.67029496e00],
        [0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
        [0.0, 0.0, -1.03489604e00, -1.67029496e00, 0.0, 1.78037877e02],
    ]
)


@dataclasses.dataclass(frozen=True)
class TrackerModel:
    """The tracker's motion and measurement model (SPEC section 11; robot frame R, SI units).

    State ``[x, y, x_dot, y_dot, yaw, yaw_rate]``, one step of ``dt``. Between bounces the puck
    slides straight with ``x_dot <- (1 - damping[0] dt) x_dot`` (and ``damping[1]`` for y); the
    yaw rate is constant. A step whose straight path crosses a rim line (the puck centre's) is
    split at the crossing, and the velocity is mapped in the rim's frame (t along the rim, n
    into the table): ``v_n' = -rim_normal v_n``, ``v_t' = rim_tangential v_t + spin_to_tangential
    omega``, ``omega' = spin[0] v_t + spin[1] s v_n + spin[2] omega`` with s the sign of the
    contact point's slip ``v_t + omega r``. A puck in a goal mouth that reaches an end line has
    scored and stops there, as does one outside the table.
    """

    dt: float = 0.02
    damping: tuple = (0.2125, 0.2562)  # [1/s] x and y
    process_variance: tuple = (8.91e-7, 5.50e-7, 2.54e-4, 3.80e-4, 7.19e-2, 1.58)
    measurement_variance: tuple = (5.07e-7, 8.40e-7, 1.66e-3)  # x, y, yaw
    rim_normal: float = 0.79
    rim_tangential: float = 0.8407
    spin_to_tangential: float = 7.71e-4  # [m] v_t gained per rad/s of spin
    spin: tuple = (-6.481, 6.325, 0.8387)  # omega' from (v_t [1/m], s v_n [1/m], omega)
    initial_variance: float = 1.0  # P at (re)initialisation: the identity

    def __post_init__(self):
        if not (math.isfinite(self.dt) and self.dt > 0):
            raise ValueError(f"dt must be a positive number of seconds, got {self.dt!r}")
        for name in ("process_variance", "measurement_variance"):
            values = getattr(self, name)
            if not all(math.isfinite(v) and v >= 0 for v in values):
                raise ValueError(f"{name} must hold finite variances >= 0, got {values!r}")


class PuckModel:
    """The TrackerModel on one table: a step with its Jacobian, and predictions to a horizon."""

    def __init__(self, model: TrackerModel = TrackerModel(), table: TableGeometry = TableGeometry()):
        self.model = m = model
        self.table = table
        r = table.puck_radius
        self.radius = r
        self.x_lo, self.x_hi = BASE_X - table.half_length + r, BASE_X + table.half_length - r
        self.y_hi = table.half_width - r
        self.goal_half_width = table.goal_half_width
        dt = m.dt
        F = np.eye(6)
        F[0, 2] = F[1, 3] = F[4, 5] = dt
        F[2, 2] = 1.0 - dt * m.damping[0]
        F[3, 3] = 1.0 - dt * m.damping[1]
        self.F_slide = F
        self.Q = np.diag(m.process_variance)
        self.R = np.diag(m.measurement_variance)
        local = np.eye(6)
        local[2, 2] = m.rim_tangential
        local[2, 5] = m.spin_to_tangential
        local[3, 3] = -m.rim_normal
        local[5, 2], local[5, 3], local[5, 5] = m.spin
        self._local_map = local
        # Rims: (axis, line, inward normal sign). Local frame: n inward, t = (n_y, -n_x).
        self._rims = ((1, -self.y_hi, 1.0), (0, self.x_hi, -1.0), (1, self.y_hi, -1.0), (0, self.x_lo, 1.0))

    def _rotation(self, axis: int, sign: float) -> np.ndarray:
        """The map from R to a rim's local [x_t, x_n, v_t, v_n, yaw, yaw rate]."""
        n = np.array([0.0, sign]) if axis == 1 else np.array([sign, 0.0])
        t = np.array([n[1], -n[0]])
        Rot = np.zeros((6, 6))
        Rot[0, :2] = Rot[2, 2:4] = t
        Rot[1, :2] = Rot[3, 2:4] = n
        Rot[4, 4] = Rot[5, 5] = 1.0
        return Rot

    def status(self, x) -> str:
        """'score' (in a goal mouth and reaching an end line this step), 'outside' or 'table'."""
        dx = x[2] * self.model.dt
        if abs(x[1]) < self.goal_half_width:
            if x[0] + dx < self.x_lo or x[0] + dx > self.x_hi:
                return "score"
            return "table"
        if x[0] < self.x_lo or x[0] > self.x_hi or abs(x[1]) > self.y_hi:
            return "outside"
        return "table"

    def crossing(self, x):
        """(fraction of the step before the first rim crossing, rim) of the straight step, or None."""
        dt = self.model.dt
        best = None
        for rim in self._rims:
            axis, line, sign = rim
            d = x[2 + axis] * dt
            if d * sign >= 0.0:  # moving away from this rim
                continue
            s = (line - x[axis]) / d
            if 1e-6 < s < 1.0 - 1e-6:
                other = x[1 - axis] + s * x[3 - axis] * dt
                limit = self.y_hi if axis == 0 else self.x_hi
                low = -self.y_hi if axis == 0 else self.x_lo
                if low <= other <= limit and (best is None or s < best[0]):
                    best = (s, rim)
        return best

    def step(self, x):
        """(x', F, Q): the next state, the step's Jacobian and its process noise."""
        where = self.status(x)
        if where != "table":  # scored or off the table: the puck stops being tracked in motion
            return x.copy(), np.eye(6), np.zeros((6, 6))
        hit = self.crossing(x)
        if hit is None:
            x_next = self.F_slide @ x
            Q = self.Q
            F = self.F_slide
        else:
            s, (axis, _, sign) = hit
            dt = self.model.dt
            pre, post = np.eye(6), np.eye(6)
            pre[0, 2] = pre[1, 3] = pre[4, 5] = s * dt
            post[0, 2] = post[1, 3] = post[4, 5] = (1.0 - s) * dt
            Rot = self._rotation(axis, sign)
            local = Rot @ (pre @ x)
            slip = 1.0 if local[2] + local[5] * self.radius >= 0.0 else -1.0
            M = self._local_map.copy()
            M[5, 3] *= slip
            F = post @ Rot.T @ M @ Rot @ pre
            x_next = F @ x
            Q = Rot.T @ _BOUNCE_COVARIANCE @ Rot
        x_next[4] = (x_next[4] + math.pi) % (2 * math.pi) - math.pi
        return x_next, F, Q

    def advance(self, x) -> np.ndarray:
        """The next state alone (``step`` without its matrices; the straight slide in scalars)."""
        if self.status(x) == "table" and self.crossing(x) is None:
            dt, (cx, cy) = self.model.dt, self.model.damping
            yaw = (x[4] + dt * x[5] + math.pi) % (2 * math.pi) - math.pi
            return np.array(
                [x[0] + dt * x[2], x[1] + dt * x[3], x[2] * (1.0 - dt * cx), x[3] * (1.0 - dt * cy), yaw, x[5]]
            )
        return self.step(x)[0]

    def predict(self, x, horizon: float, stop_line: float = 0.0):
        """(state, time): the puck ``horizon`` seconds ahead, or the last state before its centre
        crosses x = ``stop_line`` (R) toward our end, with the time it takes to get there; a puck
        that is at rest (below 1 cm/s now and next) keeps the whole horizon."""
        # The state as a list of floats: ``advance``'s arithmetic on Python floats (the same IEEE
        # operations) without a numpy scalar per entry; a bounce goes through ``step``.
        x = np.asarray(x, float).tolist()
        dt, (cx, cy) = self.model.dt, self.model.damping
        elapsed = 0.0
        for _ in range(int(round(horizon / dt))):
            if self.status(x) == "table" and self.crossing(x) is None:
                yaw = (x[4] + dt * x[5] + math.pi) % (2 * math.pi) - math.pi
                x_next = [x[0] + dt * x[2], x[1] + dt * x[3], x[2] * (1.0 - dt * cx), x[3] * (1.0 - dt * cy), yaw, x[5]]
            else:
                x_next = self.step(np.array(x))[0].tolist()
            if x_next[0] < stop_line:
                break
            if math.hypot(x[2], x[3]) < 1e-2 and math.hypot(x_next[2], x_next[3]) < 1e-2:
                return np.array(x), horizon
            elapsed += dt
            x = x_next
        return np.array(x), elapsed


class BaselinePuckTracker(LeafSystem):
    """The baseline's Kalman filter of the puck: the TrackerModel predicts, the measured x, y and
    yaw correct, in the robot frame R at 50 Hz.

    The first measurement after ``Reset`` starts the filter there at rest with P = I (then the
    usual predict and correct on it). Unlike our PuckKalmanFilter it has no gating and no model
    of tracking dropouts: a held sample is used as a measurement, as the baseline does.

    The outputs are the posterior at the current time, computed from the stored posterior of the
    previous step and the current observation; the periodic update stores it.

    .. pydrake_system::

        name: BaselinePuckTracker
        input_ports:
        - observation
        output_ports:
        - estimate
        - covariance
    """

    def __init__(
        self,
        num_joints: int,
        model: TrackerModel = TrackerModel(),
        table: TableGeometry = TableGeometry(),
        name: str = "baseline_puck_tracker",
    ):
        super().__init__()
        self.set_name(name)
        self.puck = PuckModel(model, table)
        self._H = np.zeros((3, 6))
        self._H[0, 0] = self._H[1, 1] = self._H[2, 4] = 1.0
        self._obs_port = self.DeclareVectorInputPort("observation", 6 + 2 * num_joints)
        # State: [initialised, x (6), P (36)].
        self._index = self.DeclareDiscreteState(np.zeros(43))
        self.DeclarePeriodicDiscreteUpdateEvent(model.dt, 0.0, self._Update)
        self._posterior = declare_value_cache(self, "posterior", np.zeros(43), self._posterior_value)
        self.DeclareVectorOutputPort("estimate", 6, self._CalcEstimate, prerequisites_of_calc=untimed(self))
        self.DeclareVectorOutputPort("covariance", 36, self._CalcCovariance, prerequisites_of_calc=untimed(self))

    def Reset(self, context) -> None:
        context.SetDiscreteState(self._index, np.zeros(43))

    def step(self, state: np.ndarray, z: np.ndarray) -> np.ndarray:
        """The next stored state for measurement z = (x, y, yaw) (a pure function)."""
        if state[0] < 0.5:
            x = np.array([z[0], z[1], 0.0, 0.0, z[2], 0.0])
            P = self.puck.model.initial_variance * np.eye(6)
        else:
            x, P = state[1:7], state[7:].reshape(6, 6)
        x_pred, F, Q = self.puck.step(x)
        P_pred = F @ P @ F.T + Q
        H = self._H
        innovation = np.array(
            [z[0] - x_pred[0], z[1] - x_pred[1], (z[2] - x_pred[4] + math.pi) % (2 * math.pi) - math.pi]
        )
        S = H @ P_pred @ H.T + self.puck.R
        K = P_pred @ H.T @ np.linalg.inv(S)
        x_new = x_pred + K @ innovation
        P_new = (np.eye(6) - K @ H) @ P_pred
        return np.concatenate([[1.0], x_new, P_new.reshape(-1)])

    def _posterior_value(self, context) -> np.ndarray:
        observation = self._obs_port.Eval(context)
        return self.step(context.get_discrete_state(self._index).get_value(), observation[[0, 1, 2]])

    def _Update(self, context, discrete_state):
        discrete_state.set_value(self._index, self._posterior.Eval(context))

    def _CalcEstimate(self, context, output: BasicVector):
        output.SetFromVector(self._posterior.Eval(context)[1:7])

    def _CalcCovariance(self, context, output: BasicVector):
        output.SetFromVector(self._posterior.Eval(context)[7:])
