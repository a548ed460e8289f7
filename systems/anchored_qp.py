"""AnchoredQp: the baseline's joint trajectories for an ee plan, a QP in the Jacobian's null space (SPEC section 10)."""

import dataclasses
import math

import numpy as np
from pydrake.solvers import MathematicalProgram, OsqpSolver, SolverOptions

from .hitting_posture import PostureSearch, directional_manipulability, hitting_posture
from .robot_kinematics import RobotKinematics


@dataclasses.dataclass(frozen=True)
class AnchoredQpConfig:
    """Weights and limits of the anchored QP and of the hitting-posture search."""

    # Weights of the joint velocities' distance to the anchor velocity (SPEC section 10); the
    # planar arm weighs its joints alike.
    weights: dict = dataclasses.field(
        default_factory=lambda: {"iiwa": (10.0, 1.0, 10.0, 1.0, 10.0, 10.0, 1.0), "planar": (1.0, 1.0, 1.0)}
    )
    velocity_fraction: float = 0.9  # |dq| <= this part of the velocity limits
    position_fraction: float = 0.92  # q + dq dt within this part of the position limits
    # The baseline's QP halves the quadratic term of the weighted least-squares objective (P =
    # N^T W N / 2 against the linear term (b - anchor)^T W N), which doubles its null-space step
    # toward the anchor; 1.0 gives the least-squares step.
    quadratic_scale: float = 0.5
    rank_tolerance: float = 1e-6  # singular values of J below this (relative) span the null space
    # Hitting posture: damped least-squares IK on the hit point, with a null-space gradient step
    # on the directional manipulability |d^T J(q)|^2. The reference stops after 5 ms; a fixed
    # iteration budget keeps runs deterministic: 23 updates, the median those 5 ms allow the
    # reference on a quiet 2-core machine (docs/baseline.md); under load it gets fewer.
    posture_iterations: int = 23
    posture_damping: float = 1e-3
    posture_tolerance: float = 1e-4  # [m] the IK has converged within this
    posture_max_update: float = 0.1  # [rad] norm of one step (and of the gradient step)
    posture_limit_fraction: float = 0.95
    posture_min_progress: float = 1.0 / 20.0  # an update this much smaller than the error: stuck

    def __post_init__(self):
        for name in ("velocity_fraction", "position_fraction", "posture_limit_fraction"):
            value = getattr(self, name)
            if not (math.isfinite(value) and 0.0 < value <= 1.0):
                raise ValueError(f"{name} must lie in (0, 1], got {value!r}")
        if not (math.isfinite(self.quadratic_scale) and self.quadratic_scale > 0):
            raise ValueError(f"quadratic_scale must be > 0, got {self.quadratic_scale!r}")
        if not (isinstance(self.posture_iterations, int) and self.posture_iterations >= 0):
            raise ValueError(f"posture_iterations must be an integer >= 0, got {self.posture_iterations!r}")


_OSQP_OPTIONS = []
# OSQP's own defaults, as the reference runs it (Drake's wrapper sets tighter ones).
OSQP_TOLERANCES = {"eps_abs": 1e-3, "eps_rel": 1e-3, "eps_prim_inf": 1e-4, "eps_dual_inf": 1e-4, "max_iter": 4000}


def osqp_options() -> SolverOptions:
    """OSQP quiet and without solution polishing, as the reference runs it. OSQP 1.0 renamed the
    option ``polish`` to ``polishing``; the name this build knows is found once by a trial solve."""
    if not _OSQP_OPTIONS:
        for name in ("polishing", "polish"):
            options = SolverOptions()
            options.SetOption(OsqpSolver.id(), name, 0)
            options.SetOption(OsqpSolver.id(), "verbose", 0)
            for key, value in OSQP_TOLERANCES.items():
                options.SetOption(OsqpSolver.id(), key, value)
            prog = MathematicalProgram()
            z = prog.NewContinuousVariables(1)
            prog.AddQuadraticCost([[1.0]], [0.0], z, is_convex=True)
            try:
                OsqpSolver().Solve(prog, None, options)
            except RuntimeError:
                continue
            _OSQP_OPTIONS.append(options)
            break
        else:
            raise RuntimeError("this build's OSQP accepts neither 'polishing' nor 'polish' as an option")
    return _OSQP_OPTIONS[0]


def spline_velocities(q0, dq0, knots, dt: float) -> np.ndarray:
    """Slopes at ``knots`` (k, n) of the cubic spline through q0, knots[0], ... at spacing dt,
    with slope dq0 at q0 and zero curvature at the last knot (the baseline's command spline)."""
    knots = np.asarray(knots, float)
    k = len(knots)
    y = np.vstack([q0, knots])
    # C2 continuity at the interior knots: s[i-1] + 4 s[i] + s[i+1] = 3 (y[i+1] - y[i-1]) / dt;
    # natural end: s[k-1] + 2 s[k] = 3 (y[k] - y[k-1]) / dt. Unknowns s[1..k], s[0] = dq0.
    A = np.zeros((k, k))
    rhs = np.zeros((k, y.shape[1]))
    for i in range(1, k + 1):
        row = i - 1
        if i < k:
            A[row, row] = 4.0
            if row > 0:
                A[row, row - 1] = 1.0
            A[row, row + 1] = 1.0
            rhs[row] = 3.0 * (y[i + 1] - y[i - 1]) / dt
            if i == 1:
                rhs[row] -= dq0
        else:
            A[row, row] = 2.0
            if row > 0:
                A[row, row - 1] = 1.0
            rhs[row] = 3.0 * (y[i] - y[i - 1]) / dt
            if i == 1:
                rhs[row] -= dq0
    return np.linalg.solve(A, rhs)


class AnchoredQp:
    """Joint velocities that follow an ee plan while staying close to an anchor posture.

    For each 20 ms point x_des of a plan, ``dq = b + N z``: b = J^+ (x_des - x(q)) / dt moves the
    ee there in one step (J the ee position Jacobian, 3 x n), N spans J's null space, and z
    minimises the weighted distance of dq to the anchor velocity (q_anchor - q) [per second],
    subject to |dq| <= ``velocity_fraction`` v_max and q + dq dt inside ``position_fraction`` of
    the position limits. The QP is Drake's MathematicalProgram solved by OSQP; its cost and
    constraint are updated in place each solve. q integrates the trapezoid of consecutive dq,
    and the commands are a cubic spline through those q (start slope the current command's dq,
    zero curvature at the end).
    """

    def __init__(
        self,
        kind: str,
        dt: float,
        config: AnchoredQpConfig = AnchoredQpConfig(),
        kinematics: RobotKinematics | None = None,
    ):
        self.kin = kinematics or RobotKinematics(kind)
        self.kind, self.dt, self.config = kind, dt, config
        self.n = n = self.kin.n
        self.W = np.diag(np.asarray(config.weights[kind], float))
        if self.W.shape != (n, n):
            raise ValueError(f"weights for {kind} must have {n} entries, got {config.weights[kind]!r}")
        self.v_lim = config.velocity_fraction * self.kin.v_max
        self.q_lo, self.q_hi = config.position_fraction * self.kin.q_min, config.position_fraction * self.kin.q_max
        self._solver = OsqpSolver()
        self._options = osqp_options()
        self._programs = {}
        self._posture_search = PostureSearch(
            iterations=config.posture_iterations,
            damping=config.posture_damping,
            tolerance=config.posture_tolerance,
            max_update=config.posture_max_update,
            limit_fraction=config.posture_limit_fraction,
            min_progress=config.posture_min_progress,
        )
        self.solves = 0
        self.failures = 0

    def _program(self, m: int):
        """The QP in m null-space coordinates, built once (its cost and constraint are updated)."""
        if m not in self._programs:
            prog = MathematicalProgram()
            z = prog.NewContinuousVariables(m, "z")
            cost = prog.AddQuadraticCost(np.eye(m), np.zeros(m), z, is_convex=True)
            constraint = prog.AddLinearConstraint(np.zeros((self.n, m)), -np.ones(self.n), np.ones(self.n), z)
            self._programs[m] = (prog, z, cost, constraint)
        return self._programs[m]

    def solve(self, q, x_des, dq_anchor):
        """(success, dq) for one plan point."""
        q = np.asarray(q, float)
        J = self.kin.ee_jacobian(q)
        x = self.kin.ee_position(q)
        U, S, Vt = np.linalg.svd(J)
        rank = int(np.sum(S > self.config.rank_tolerance * max(S[0], 1e-12)))
        e = (np.asarray(x_des, float) - x) / self.dt
        b = Vt[:rank].T @ ((U[:, :rank].T @ e) / S[:rank])
        upper = np.minimum(self.v_lim, (self.q_hi - q) / self.dt) - b
        lower = np.maximum(-self.v_lim, (self.q_lo - q) / self.dt) - b
        N = Vt[rank:].T
        m = N.shape[1]
        self.solves += 1
        if m == 0:
            ok = bool(np.all(lower <= 1e-9) and np.all(upper >= -1e-9))
            self.failures += not ok
            return ok, b
        prog, z, cost, constraint = self._program(m)
        H = N.T @ self.W @ N
        cost.evaluator().UpdateCoefficients(
            self.config.quadratic_scale * H, N.T @ self.W @ (b - np.asarray(dq_anchor, float))
        )
        constraint.evaluator().UpdateCoefficients(N, lower, upper)
        result = self._solver.Solve(prog, None, self._options)
        if not result.is_success():
            self.failures += 1
            return False, b
        return True, b + N @ result.GetSolution(z)

    def trajectory(self, positions, q0, dq0, anchor):
        """(success, commands (k, 2, n)) for ee ``positions`` (k, 3) from the command (q0, dq0);
        ``anchor`` None pulls nowhere. A failed point fails the whole plan (no commands)."""
        q = np.asarray(q0, float).copy()
        dq = np.asarray(dq0, float).copy()
        knots = []
        for x_des in positions:
            ok, dq_next = self.solve(q, x_des, np.zeros(self.n) if anchor is None else np.asarray(anchor) - q)
            if not ok:
                return False, np.zeros((0, 2, self.n))
            q = q + 0.5 * (dq + dq_next) * self.dt
            dq = dq_next
            knots.append(q.copy())
        if not knots:
            return False, np.zeros((0, 2, self.n))
        knots = np.array(knots)
        slopes = spline_velocities(np.asarray(q0, float), np.asarray(dq0, float), knots, self.dt)
        return True, np.stack([knots, slopes], axis=1)

    def manipulability(self, q, direction) -> float:
        """|d^T J(q)|^2: how much ee speed along ``direction`` a unit joint speed can give."""
        return directional_manipulability(self.kin, q, direction)

    def hitting_posture(self, x_hit, direction, q_start):
        """(success, q): a posture with the ee at ``x_hit`` (3) that raises the directional
        manipulability along ``direction`` (3), by damped least squares from ``q_start`` with a
        gradient step in the null space; joints within ``posture_limit_fraction`` of the limits."""
        return hitting_posture(
            self.kin,
            self._posture_search,
            x_hit,
            lambda q: directional_manipulability(self.kin, q, direction),
            q_start,
        )
