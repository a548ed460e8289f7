"""CommandInterpolator: turns one robot's 50 Hz ``[q_des; dq_des]`` command into 1 kHz set-points."""

import numpy as np
from pydrake.systems.framework import BasicVector, LeafSystem


def hermite_basis(steps: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Cubic Hermite basis sampled at s = j / steps, j = 0..steps.

    Returns (B, dB, ddB), each (steps + 1, 4), such that for a window of duration T and
    c = [q0, T v0, q1, T v1]: ``q = B @ c``, ``dq = dB @ c / T`` and ``ddq = ddB @ c / T**2``.
    """
    s = np.arange(steps + 1, dtype=float) / steps
    s2, s3 = s * s, s * s * s
    one = np.ones_like(s)
    B = np.stack([2 * s3 - 3 * s2 + 1, s3 - 2 * s2 + s, -2 * s3 + 3 * s2, s3 - s2], axis=1)
    dB = np.stack([6 * s2 - 6 * s, 3 * s2 - 4 * s + 1, -6 * s2 + 6 * s, 3 * s2 - 2 * s], axis=1)
    ddB = np.stack([12 * s - 6 * one, 6 * s - 4 * one, -12 * s + 6 * one, 6 * s - 2 * one], axis=1)
    return B, dB, ddB


def apply_safety_limiter(q_table, v_table, q_prev, q_min, q_max, v_max, k, dt):
    """Clips set-points sample by sample so that no joint can run into its limits (SPEC section 4).

    At a position set-point q the admissible velocities are [v_lo, v_hi] with
    ``v_lo = clip(-k (q - q_min), -v_max, v_max)`` and ``v_hi = clip(-k (q - q_max), -v_max, v_max)``.
    Each sample's velocity set-point is clipped to the range at its own position set-point, and each
    position step is bounded by dt times the range at the previous (limited) position. The position
    set-point therefore approaches a limit geometrically (factor 1 - k dt per step) and never
    crosses it. Sample 0, the window's start, is ``q_prev``. Returns new (q_table, v_table).
    """

    def bounds(q):
        return np.clip(-k * (q - q_min), -v_max, v_max), np.clip(-k * (q - q_max), -v_max, v_max)

    q_out = np.empty_like(q_table)
    v_out = np.empty_like(v_table)
    q = np.asarray(q_prev, float)
    lo, hi = bounds(q)
    for j in range(q_table.shape[0]):
        if j > 0:
            q = np.clip(q_table[j], q + dt * lo, q + dt * hi)
            lo, hi = bounds(q)
        q_out[j] = q
        v_out[j] = np.clip(v_table[j], lo, hi)
    return q_out, v_out


class CommandInterpolator(LeafSystem):
    """Cubic interpolation from the previous command to the new one, then the joint safety limiter.

    Every control period it reads ``command = [q_des; dq_des]`` (the position and velocity the agent
    wants at the end of the period) and computes the whole table of set-points for the coming period
    at once: a cubic Hermite segment from the *previous command* (not the measured state), sampled at
    every physics step, passed through the safety limiter. Nothing here runs at 1 kHz: the
    JointTracking system plays the table back.

    The output ``setpoints`` is ``[t_start, q_0..q_N, v_0..v_N, tau_0..tau_N]`` (flattened,
    sample-major), where sample j is the set-point at ``t_start + j * dt``. Sample N of one window
    equals sample 0 of the next, so a physics step at a window boundary sees the same set-point
    whichever table it reads. ``tau_j`` is the inverse-dynamics feed-forward
    ``M(q) a_j + C(q, v) v`` of the set-point acceleration a_j (the cubic's, or central differences
    of the velocity set-points where the limiter acted), with M and C evaluated once per window, at
    its middle sample, on a
    robot-only plant (``dynamics``); without one it is zero.

    A command with NaN or inf entries raises ValueError naming the robot.

    .. pydrake_system::

        name: CommandInterpolator
        input_ports:
        - command
        output_ports:
        - setpoints
        - tracking_feed
    """

    def __init__(
        self,
        *,
        name: str,
        q_min,
        q_max,
        v_max,
        q_initial,
        control_period: float,
        time_step: float,
        limiter_gain: float = 20.0,
        dynamics=None,
        kp=None,
        kd=None,
    ):
        """``dynamics``: a robot-only (MultibodyPlant, Context) pair for the feed-forward, or None.
        ``kp``, ``kd``: the tracking gains, for the ``tracking_feed`` output."""
        super().__init__()
        self.set_name(name)
        self._n = n = len(q_initial)
        self._steps = int(round(control_period / time_step))
        self._T = control_period
        self._dt = time_step
        self._q_min = np.asarray(q_min, float)
        self._q_max = np.asarray(q_max, float)
        self._v_max = np.asarray(v_max, float)
        self._k = limiter_gain
        B, dB, ddB = hermite_basis(self._steps)
        # One product gives the q, v and a tables: [B; dB / T; ddB / T^2] @ [q0, T v0, q1, T v1].
        self._basis = np.vstack([B, dB / control_period, ddB / control_period**2])
        self._coeff_scale = np.array([1.0, control_period, 1.0, control_period])[:, None]
        self._max_step = time_step * self._v_max
        # A window whose samples all stay this far inside the limits is never touched by the limiter.
        self._safe_margin = self._v_max / self._k
        rows = self._steps + 1
        self._table_size = 1 + 3 * rows * n
        self._dynamics = dynamics

        self._command_port = self.DeclareVectorInputPort("command", 2 * n)
        # State: [previous command (2n); last limited position set-point (n); set-point table].
        self._prev_slice = slice(0, 2 * n)
        self._last_slice = slice(2 * n, 3 * n)
        self._table_slice = slice(3 * n, 3 * n + self._table_size)
        initial = self.initial_state(np.asarray(q_initial, float), 0.0)
        self._state_size = len(initial)
        self._state_index = self.DeclareDiscreteState(initial)
        self.DeclarePeriodicDiscreteUpdateEvent(control_period, 0.0, self._Update)
        self.DeclareVectorOutputPort(
            "setpoints", self._table_size, self._CalcSetpoints, prerequisites_of_calc={self.xd_ticket()}
        )
        self._kp = np.zeros(n) if kp is None else np.asarray(kp, float)
        self._kd = np.zeros(n) if kd is None else np.asarray(kd, float)
        self.DeclareVectorOutputPort(
            "tracking_feed", 1 + rows * n, self._CalcTrackingFeed, prerequisites_of_calc={self.xd_ticket()}
        )

    @property
    def num_joints(self) -> int:
        return self._n

    @property
    def steps(self) -> int:
        return self._steps

    def initial_state(self, q: np.ndarray, t: float) -> np.ndarray:
        """State vector for a robot holding still at ``q`` from time ``t``."""
        n, rows = self._n, self._steps + 1
        table = np.concatenate([[t], np.tile(q, rows), np.zeros(2 * rows * n)])
        return np.concatenate([q, np.zeros(n), q, table])

    def SetHoldingState(self, context, q, t: float) -> None:
        """Makes the robot hold ``q`` from time ``t`` (used at resets)."""
        context.SetDiscreteState(self._state_index, self.initial_state(np.asarray(q, float), t))

    def unpack_table(self, setpoints: np.ndarray):
        """Splits a ``setpoints`` vector into (t_start, q_table, v_table, tau_table)."""
        rows, n = self._steps + 1, self._n
        q = setpoints[1 : 1 + rows * n].reshape(rows, n)
        v = setpoints[1 + rows * n : 1 + 2 * rows * n].reshape(rows, n)
        tau = setpoints[1 + 2 * rows * n :].reshape(rows, n)
        return setpoints[0], q, v, tau

    def feed_forward(self, q_table: np.ndarray, v_table: np.ndarray, a_table: np.ndarray) -> np.ndarray:
        """Inverse-dynamics torques M(q) a + C(q, v) v for the set-point table (zeros without a model)."""
        if self._dynamics is None:
            return np.zeros_like(q_table)
        plant, context = self._dynamics
        a = a_table
        mid = q_table.shape[0] // 2
        plant.SetPositions(context, q_table[mid])
        plant.SetVelocities(context, v_table[mid])
        M = plant.CalcMassMatrix(context)
        bias = plant.CalcBiasTerm(context)
        return a @ M.T + bias

    def _Update(self, context, discrete_state):
        command = self._command_port.Eval(context)
        if not np.isfinite(command).all():
            raise ValueError(f"{self.get_name()}: command has non-finite entries: {command}")
        n, rows = self._n, self._steps + 1
        x = context.get_discrete_state(self._state_index).get_value()
        # coeffs = [q0, T v0, q1, T v1] with (q0, v0) the previous command.
        coeffs = np.concatenate([x[: 2 * n], command]).reshape(4, n) * self._coeff_scale
        table = self._basis @ coeffs  # rows of q samples, then of v, then of a
        q_table, v_table, a_table = table[:rows], table[rows : 2 * rows], table[2 * rows :]
        table = table[: 2 * rows]
        q_last = x[self._last_slice]
        q_table[0] = q_last
        lo, hi = self._q_min + self._safe_margin, self._q_max - self._safe_margin
        if not (
            (np.abs(v_table) <= self._v_max).all()
            and (q_table >= lo).all()
            and (q_table <= hi).all()
            and (np.abs(q_table[1:] - q_table[:-1]) <= self._max_step).all()
        ):
            q_table, v_table = apply_safety_limiter(
                q_table, v_table, q_last, self._q_min, self._q_max, self._v_max, self._k, self._dt
            )
            table = np.concatenate([q_table, v_table])
            a_table = np.gradient(v_table, self._dt, axis=0)  # the limited samples are no cubic
        table = np.concatenate([table, self.feed_forward(q_table, v_table, a_table)])
        new = np.empty(self._state_size)
        new[: 2 * n] = command
        new[self._last_slice] = q_table[-1]
        new[3 * n] = context.get_time()
        new[3 * n + 1 :] = table.ravel()
        discrete_state.set_value(self._state_index, new)

    def _CalcTrackingFeed(self, context, output: BasicVector):
        """``[t_start, f_0..f_N]`` with ``f_j = Kp q_j + Kd v_j + tau_j``: all of the PD that does not
        depend on the measured state, so that the 1 kHz tracking only subtracts ``Kp q``."""
        t, q, v, tau = self.unpack_table(context.get_discrete_state(self._state_index).get_value()[self._table_slice])
        output.SetFromVector(np.concatenate([[t], (self._kp * q + self._kd * v + tau).ravel()]))

    def _CalcSetpoints(self, context, output: BasicVector):
        output.SetFromVector(context.get_discrete_state(self._state_index).get_value()[self._table_slice])
