"""FigureEightOpponent: the scripted iiwa of the 7-DoF hit task (SPEC section 7).

In its own robot frame R the opponent's ee traces ``(0.65 + 0.1 sin t cos t, 0.16 cos t)`` at the
desired ee height, with t = pi/2 at the episode start and advancing 0.06 per control step (3 rad/s
at 50 Hz). Its joints come from position IK started at the previous solution, and its joint
velocity from the finite difference of consecutive solutions over the control period.
"""

import math

import numpy as np
from pydrake.systems.framework import BasicVector, LeafSystem

from .robot_kinematics import RobotKinematics

FIGURE_EIGHT_START = math.pi / 2  # t at the episode start
FIGURE_EIGHT_STEP = 0.06  # t advance per control step


def figure_eight_point(t: float, ee_height: float) -> np.ndarray:
    """The opponent's ee target (x, y, z) in its own robot frame at curve parameter ``t``."""
    return np.array([0.65 + 0.1 * math.sin(t) * math.cos(t), 0.16 * math.cos(t), ee_height])


def solve_position_ik(
    kinematics: RobotKinematics,
    target,
    q_start,
    q_rest,
    *,
    tolerance: float = 1e-6,
    max_iterations: int = 20,
    damping: float = 1e-6,
    rest_gain: float = 0.05,
) -> np.ndarray:
    """Joints that put the ee at ``target`` (R), by damped least squares from ``q_start``.

    Position-only IK leaves the 7-DoF arm four redundant directions; a small pull toward ``q_rest``
    in the Jacobian's null space keeps them from drifting lap after lap (min-norm steps along a
    closed path need not return to the same posture). The result is clipped into the joint limits.
    Raises ValueError if the target is not reached within ``max_iterations``.
    """
    target = np.asarray(target, float)
    q = np.array(q_start, float)
    q_rest = np.asarray(q_rest, float)
    eye = np.eye(len(q))
    for i in range(max_iterations):
        error = target - kinematics.ee_position(q)
        if np.linalg.norm(error) < tolerance:
            return q
        J = kinematics.ee_jacobian(q)
        J_pinv = J.T @ np.linalg.inv(J @ J.T + damping * np.eye(3))
        step = J_pinv @ error
        if i == 0:  # the pull once per solve; later steps converge on the position alone
            step = step + rest_gain * (eye - J_pinv @ J) @ (q_rest - q)
        q = np.clip(q + step, kinematics.q_min, kinematics.q_max)
    error = np.linalg.norm(target - kinematics.ee_position(q))
    if error < tolerance:
        return q
    raise ValueError(f"IK did not reach the ee target {target} (left {error:.2e} m from it)")


class FigureEightPath:
    """The opponent's joint path: ``q(k)`` is the IK solution for t = pi/2 + 0.06 k, started at
    ``q(k - 1)`` (``q(0)`` from q_home). The path has no randomness, so solutions are kept and reused
    by every episode; a solution depends only on k."""

    def __init__(self, kind: str = "iiwa", start: float = FIGURE_EIGHT_START, step: float = FIGURE_EIGHT_STEP):
        if kind != "iiwa":
            raise ValueError(f"the figure-8 opponent is an iiwa (SPEC section 7), not {kind!r}")
        self.kinematics = RobotKinematics(kind)
        self.spec = self.kinematics.spec
        self.start, self.step = float(start), float(step)
        self._q = []

    def t(self, k: int) -> float:
        return self.start + self.step * k

    def ee_target(self, k: int) -> np.ndarray:
        return figure_eight_point(self.t(k), self.spec.ee_height)

    def q(self, k: int) -> np.ndarray:
        if k < 0:
            raise ValueError(f"step index must be >= 0, got {k}")
        while len(self._q) <= k:
            j = len(self._q)
            previous = self._q[-1] if self._q else self.spec.q_home
            self._q.append(solve_position_ik(self.kinematics, self.ee_target(j), previous, self.spec.q_home))
        return self._q[k].copy()

    def command(self, k: int, control_period: float) -> np.ndarray:
        """``[q_des; dq_des]`` sent at control step k: the solution for step k + 1 and the finite
        difference that leads to it."""
        q_next = self.q(k + 1)
        return np.concatenate([q_next, (q_next - self.q(k)) / control_period])


class FigureEightOpponent(LeafSystem):
    """Sends the figure-8 path's command each control step; its state is the step index.

    The world's CommandInterpolator reads ``command`` at the same 50 Hz ticks at which this system
    advances, and Drake evaluates both updates on the state before the tick, so the command read at
    tick k is the one of step k. :meth:`Reset` goes back to step 0; the robot must then stand at
    :attr:`initial_q` (the IK solution of t = pi/2), at rest.

    .. pydrake_system::

        name: FigureEightOpponent
        output_ports:
        - command
    """

    def __init__(self, control_period: float, path: FigureEightPath | None = None, name: str = "figure_eight_opponent"):
        super().__init__()
        if not (math.isfinite(control_period) and control_period > 0):
            raise ValueError(f"control_period must be > 0 [s], got {control_period!r}")
        self.set_name(name)
        self.path = path or FigureEightPath()
        self._T = float(control_period)
        n = self.path.spec.num_joints
        self._index = self.DeclareDiscreteState(1)
        self.DeclarePeriodicDiscreteUpdateEvent(control_period, 0.0, self._Update)
        self.DeclareVectorOutputPort("command", 2 * n, self._CalcCommand, prerequisites_of_calc={self.xd_ticket()})

    @property
    def initial_q(self) -> np.ndarray:
        return self.path.q(0)

    def Reset(self, context) -> None:
        context.SetDiscreteState(self._index, [0.0])

    def step_index(self, context) -> int:
        return int(context.get_discrete_state(self._index).GetAtIndex(0))

    def _Update(self, context, discrete_state):
        discrete_state.set_value(self._index, [self.step_index(context) + 1.0])

    def _CalcCommand(self, context, output: BasicVector):
        output.SetFromVector(self.path.command(self.step_index(context), self._T))
