"""AtacomLayer: actions in [-1, 1]^n to joint commands on the constraint manifold (ATACOM)."""

import dataclasses
import math

import numpy as np

from .joint_command_layer import JointCommandLayer
from .robot_frame import EE_BOX_X_MIN, EE_BOX_Y_MAX
from .robot_kinematics import RobotKinematics

MODES = ("double_integrator", "single_integrator")


@dataclasses.dataclass(frozen=True)
class AtacomConfig:
    """Constraint margins, slack and gains (SPEC section 11 where it gives them)."""

    position_limit_fraction: float = 0.9  # joint position constraint, of the limits (evaluator: 0.95)
    velocity_limit_fraction: float = 0.85  # joint velocity constraint (evaluator: 0.95)
    acceleration_fraction: float = 0.9  # action 1 = this part of the acceleration limit
    joint_margin: float = 0.01  # [rad] inside the position constraint
    ee_margin: float = 0.02  # [m] inside the evaluator's ee box and height band
    ee_height_band: float = 0.02  # evaluator's +- band around the desired height
    link_z_min: float = 0.25  # evaluator's link height bound ...
    link_margin: float = 0.05  # ... plus this margin
    slack_beta: float = 4.0  # soft-corner slack: s = log(1 + exp(beta mu)) / beta (single integrator)
    # The double integrator's: with its normalised free gain its actions are about five times
    # stronger, and a softer corner makes the constraints take hold earlier (a sharper one let a
    # full push overshoot the velocity constraint).
    double_integrator_slack_beta: float = 1.0
    slack_tolerance: float = 1e-6  # smallest slack (a violated constraint)
    # The double integrator's smallest slack. With the slack at a vanishing floor a constraint on
    # its boundary has ds/dmu ~ 0: the orthonormal tangent basis then damps motion along its normal
    # both ways, inward too, and the error correction only brings it back to the boundary, so the
    # arm stays pinned there. At 0.05 (ds/dmu >= 0.049; the rest boundary psi = rate * c = -0.05,
    # c <= -6 mm) the arm leaves it.
    double_integrator_slack_floor: float = 0.05
    # s = scale log(1 + exp(beta mu)) / beta: far from a constraint ds/dmu -> scale. With scale 1
    # every inactive constraint still takes its share of the action's norm in the orthonormal
    # tangent basis: a full action gives a fraction of the acceleration limit (about a fifth on
    # the iiwa). Larger scales free the action but let the ee box leak; kept at 1.
    slack_scale: float = 1.0
    approach_rate: float = 8.0  # [1/s] double integrator: psi = dc/dt + rate * c <= 0
    error_gain: float = 0.5  # fraction of a constraint error corrected per control step

    def __post_init__(self):
        for name in ("slack_tolerance", "double_integrator_slack_floor"):
            value = getattr(self, name)
            if not (math.isfinite(value) and 0.0 <= value < 1.0):
                raise ValueError(f"AtacomConfig.{name} must be in [0, 1), got {value!r}")
        if self.slack_tolerance <= 0.0:
            raise ValueError(f"AtacomConfig.slack_tolerance must be positive, got {self.slack_tolerance!r}")


class AtacomLayer(JointCommandLayer):
    """Maps ``action`` in [-1, 1]^n to ``[q_des; dq_des]`` that move on the constraint manifold.

    Constraints ``c(q) <= 0``: joint position limits, the ee table box (x >= EE_BOX_X_MIN, |y| <= EE_BOX_Y_MAX)
    and height band of SPEC section 6 tightened by margins, and for the iiwa the elbow and wrist
    heights. Each gets a slack through the soft corner ``s = log(1 + exp(beta mu)) / beta`` so that
    ``c + s = 0`` defines a manifold, whose tangent space is the null space of the augmented
    Jacobian ``[dc/d(control), diag(ds/dmu)]``. The action is a point of that tangent space (in an
    orthonormal basis), plus a correction that pulls any constraint error back to zero:
    ``[u; mu_dot] = N alpha - [J, diag(s')]^+ (b + K (c + s))``.

    - ``single_integrator``: the control is the joint velocity; ``alpha = action * v_max``. The
      constraints are ``c(q)``, and joint velocity limits are a clip.
    - ``double_integrator``: the control is the joint acceleration; ``alpha = action * a_max``.
      Every position constraint becomes ``psi = J q_dot + rate * c(q) <= 0`` (relative degree one
      in the acceleration; keeps ``c <= 0``), with ``b = J_dot q_dot + rate * J q_dot``, and the
      joint velocity limits join as ``|q_dot| - v_max <= 0``. Its slack never falls below
      ``double_integrator_slack_floor``: a constraint pushed to its boundary keeps a tangent
      direction back inside (with a vanishing slack it stayed pinned there).

    The joint state integrated is the layer's own previous command. Actions outside [-1, 1] are
    clipped; a non-finite action is replaced by the one that brakes (toward q_dot = 0) and counted.
    ``status``: ``[active constraints, non-finite actions]``, where a constraint is active when its
    slack derivative is below half its far value (slack under scale log(2) / beta, where the manifold
    starts to bend).

    .. pydrake_system::

        name: AtacomLayer
        input_ports:
        - action
        - previous_command (optional)
        - enabled (optional)
        output_ports:
        - command
        - status
    """

    def __init__(
        self,
        kind: str,
        control_period: float,
        mode: str = "double_integrator",
        config: AtacomConfig = AtacomConfig(),
        name: str = "atacom",
    ):
        if mode not in MODES:
            raise ValueError(f"unknown ATACOM mode {mode!r}; expected one of {list(MODES)}")
        k = RobotKinematics(kind)
        super().__init__(
            name=name,
            input_name="action",
            input_size=k.n,
            q_initial=k.spec.q_home,
            num_status=2,
            control_period=control_period,
        )
        self._kin = k
        self._c = config
        self._mode = mode
        self._T = control_period
        self._n = n = k.n
        spec = k.spec
        self._q_hi = config.position_limit_fraction * k.q_max - config.joint_margin
        self._q_lo = config.position_limit_fraction * k.q_min + config.joint_margin
        self._v_max = config.velocity_limit_fraction * k.v_max
        self._a_max = config.acceleration_fraction * spec.acceleration_limits
        # Double integrator: the action is multiplied by A_0 = I + J^T J, the tangent metric with
        # every slack far from its constraint (ds = 1): away from the constraints a full action is
        # then the full acceleration (without it, about a fifth on the iiwa), and an active
        # constraint (ds -> 0) still closes. The single integrator keeps the plain basis: with the
        # gain its random actions broke the bounds.
        self._normalised = mode == "double_integrator"
        self._u_limit = spec.acceleration_limits if mode == "double_integrator" else k.v_max
        self._x_min = EE_BOX_X_MIN + config.ee_margin
        self._y_max = EE_BOX_Y_MAX - config.ee_margin
        self._z_lo = spec.ee_height - (config.ee_height_band - config.ee_margin / 2)
        self._z_hi = spec.ee_height + (config.ee_height_band - config.ee_margin / 2)
        self._spatial = n == 7
        self._link_min = config.link_z_min + config.link_margin
        # The constraint Jacobian's constant rows (the joint limits', and below the constraints
        # the velocity limits' of the double integrator), filled in once: a step writes only the
        # ee and link rows. Row order as in ``constraints``.
        self._m = m = 2 * n + 3 + (2 + k.num_links if self._spatial else 0)
        self._eye = I = np.eye(n)  # noqa: E741
        self._J_template = np.zeros((m + 2 * n, n))
        self._J_template[:n], self._J_template[n : 2 * n] = I, -I
        self._J_template[m : m + n], self._J_template[m + n :] = I, -I

    @property
    def kinematics(self) -> RobotKinematics:
        return self._kin

    @property
    def mode(self) -> str:
        return self._mode

    def Reset(self, context, q=None) -> None:
        super().Reset(context, self._kin.spec.q_home if q is None else np.asarray(q, float))

    def constraints(self, q, v):
        """(c, J, b): constraint values c(q) <= 0, their Jacobian and J_dot v, stacked."""
        c, J, b = self._constraints(q, v)
        return c, J[: self._m].copy(), b

    def _constraints(self, q, v):
        """``constraints``, with J as the first rows of the double integrator's augmented Jacobian
        (the velocity limits' identity rows below them)."""
        n, m, k = self._n, self._m, self._kin
        p, J_ee, b_ee, z, J_z, b_z = k.task_kinematics(q, v)
        c, J, b = np.empty(m), self._J_template.copy(), np.zeros(m)
        c[:n], c[n : 2 * n] = q - self._q_hi, self._q_lo - q
        c[2 * n], c[2 * n + 1], c[2 * n + 2] = self._x_min - p[0], p[1] - self._y_max, -self._y_max - p[1]
        J[2 * n], J[2 * n + 1], J[2 * n + 2] = -J_ee[0], J_ee[1], -J_ee[1]
        b[2 * n], b[2 * n + 1], b[2 * n + 2] = -b_ee[0], b_ee[1], -b_ee[1]
        if self._spatial:
            c[2 * n + 3], c[2 * n + 4] = p[2] - self._z_hi, self._z_lo - p[2]
            J[2 * n + 3], J[2 * n + 4] = J_ee[2], -J_ee[2]
            b[2 * n + 3], b[2 * n + 4] = b_ee[2], -b_ee[2]
            c[2 * n + 5 :] = self._link_min - z
            J[2 * n + 5 : m] = -J_z
            b[2 * n + 5 :] = -b_z
        return c, J, b

    def _slack(self, psi):
        """Slack s >= its floor with c + s = 0 where possible, and its derivative ds/dmu."""
        k = self._c.slack_scale
        if self._mode == "double_integrator":
            beta, floor = (
                self._c.double_integrator_slack_beta,
                max(self._c.double_integrator_slack_floor, self._c.slack_tolerance),
            )
        else:
            beta, floor = self._c.slack_beta, self._c.slack_tolerance
        s = np.maximum(-psi, floor)
        # s = k log(1 + exp(beta mu)) / beta  =>  ds/dmu = k (1 - exp(-beta s / k)).
        return s, -k * np.expm1(-beta * s / k)

    def _manifold(self, q, v):
        """(J, ds, rhs, scale, active): the augmented Jacobian, slack derivatives, correction, action scale."""
        c_q, J_all, b_q = self._constraints(q, v)
        n, J_q = self._n, J_all[: self._m]
        if self._mode == "single_integrator":
            psi, J, b = c_q, J_q.copy(), np.zeros_like(c_q)
            scale = self._v_max
        else:
            rate = self._c.approach_rate
            psi = np.concatenate([J_q @ v + rate * c_q, v - self._v_max, -self._v_max - v])
            J = J_all  # [J_q; I; -I]
            b = np.concatenate([b_q + rate * (J_q @ v), np.zeros(2 * n)])
            scale = self._a_max
        s, ds = self._slack(psi)
        rhs = b + self._c.error_gain / self._T * (psi + s)
        return J, ds, rhs, scale, int(np.sum(ds < 0.5 * self._c.slack_scale))

    def control(self, q, v, action):
        """The joint velocity (single) or acceleration (double) for ``action`` at state (q, v)."""
        J, ds, rhs, scale, active = self._manifold(q, v)
        alpha = np.clip(action, -1.0, 1.0) * scale
        if self._normalised:
            alpha = alpha + J.T @ (J @ alpha)  # A_0 alpha, A_0 = I + J^T J (every slack at ds = 1)
        return self.project(J, ds, alpha, rhs), active

    def action_for(self, q, v, u_desired) -> np.ndarray:
        """The action (clipped to [-1, 1]) whose control at (q, v) is closest to ``u_desired``.

        The inverse of :meth:`control` for rule-based skills that think in joint accelerations
        (double integrator) or velocities (single): u = A^-1 alpha - J^T w, so alpha = A (u + J^T w).
        Away from the constraints the result is exact; near them the clip and the manifold bend it.
        """
        J, ds, rhs, scale, _ = self._manifold(q, v)
        d2 = 1.0 / (ds * ds)
        JtD = J.T * d2
        A = self._eye + JtD @ J
        w = d2 * rhs - d2 * (J @ np.linalg.solve(A, JtD @ rhs))
        alpha = A @ (np.asarray(u_desired, float) + J.T @ w)
        if self._normalised:
            alpha = np.linalg.solve(self._eye + J.T @ J, alpha)
        if not np.all(np.isfinite(alpha)):  # a constraint at its slack floor: ask for braking
            return self.brake_action(v)
        return np.clip(alpha / scale, -1.0, 1.0)

    @staticmethod
    def project(J: np.ndarray, ds: np.ndarray, alpha: np.ndarray, rhs: np.ndarray) -> np.ndarray:
        """The control part of ``N N_u^T alpha - [J, D]^+ rhs`` for D = diag(ds), in closed form.

        The tangent space of ``[J, D] [u; mu_dot] = 0`` is spanned by B = [I; -D^-1 J]; with
        A = B^T B = I + J^T D^-2 J, the orthonormal basis is N = B A^-1/2 and the control part of
        N N_u^T alpha is A^-1 alpha. The pseudo-inverse uses Woodbury:
        (D^2 + J J^T)^-1 = D^-2 - D^-2 J A^-1 J^T D^-2. Only n x n systems are solved.
        """
        d2 = 1.0 / (ds * ds)
        JtD = J.T * d2  # J^T D^-2
        A = np.eye(J.shape[1]) + JtD @ J
        w = d2 * rhs - d2 * (J @ np.linalg.solve(A, JtD @ rhs))
        return np.linalg.solve(A, alpha) - J.T @ w

    def brake_action(self, v) -> np.ndarray:
        """The action that drives the joint velocities toward zero."""
        if self._mode == "single_integrator":
            return np.zeros(self._n)
        return np.clip(-v / (self._T * self._a_max), -1.0, 1.0)

    def step(self, state: np.ndarray, action: np.ndarray) -> np.ndarray:
        """The next [q_cmd; dq_cmd; status] for ``action`` (pure function)."""
        n, T = self._n, self._T
        q, v = state[:n], state[n : 2 * n]
        out = state.copy()
        action = np.asarray(action, float)
        if not np.all(np.isfinite(action)):
            action = self.brake_action(v)
            out[2 * n + 1] += 1
        u, active = self.control(q, v, action)
        # Outside the constraint set (a reset into a violation) the correction can ask for more
        # than the joints can do; the command never exceeds the acceleration limits.
        if not np.all(np.isfinite(u)):
            u = self.brake_action(v) * self._a_max if self._mode != "single_integrator" else np.zeros(n)
            out[2 * n + 1] += 1
        u = np.clip(u, -self._u_limit, self._u_limit)
        if self._mode == "single_integrator":
            v_next = np.clip(u, -self._v_max, self._v_max)
            out[:n] = q + T * v_next
        else:
            v_next = v + T * u
            out[:n] = q + T * v + 0.5 * T * T * u
        out[n : 2 * n] = v_next
        out[2 * n] = active
        return out
