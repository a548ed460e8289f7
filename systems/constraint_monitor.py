"""ConstraintMonitor: the challenge evaluator's constraints and penalty points (SPEC section 6)."""

import dataclasses

import numpy as np
from pydrake.systems.framework import BasicVector, LeafSystem

from .robot_frame import EE_BOX_X_MIN, EE_BOX_Y_MAX
from .robot_kinematics import RobotKinematics

VIOLATION_TYPES = ("joint_pos", "joint_vel", "ee", "link")
PENALTY = {"joint_pos": 2.0, "joint_vel": 1.0, "ee": 3.0, "link": 3.0}


@dataclasses.dataclass(frozen=True)
class ConstraintBounds:
    """The evaluator's bounds, in the robot frame R (SPEC section 6)."""

    limit_fraction: float = 0.95  # joint_pos and joint_vel: within 95 % of the limits
    ee_x_min: float = EE_BOX_X_MIN
    ee_y_abs_max: float = EE_BOX_Y_MAX
    ee_z_tolerance: float = 0.02  # around the desired ee height
    link_z_min: float = 0.25  # iiwa elbow and wrist


@dataclasses.dataclass
class EpisodeConstraintReport:
    """One episode's result: steps with each violation, the penalty points and the step times."""

    steps: int
    violation_steps: dict
    violated: dict
    computation_max_s: float
    computation_mean_s: float
    computation_penalty: float
    penalty_points: float

    def to_dict(self) -> dict:
        return dataclasses.asdict(self)


def computation_penalty(max_s: float, mean_s: float) -> float:
    """Points for the agent's step time: max > 0.2 s or mean > 0.02 s: 2; max > 0.1 s: 1; max > 0.02 s: 0.5."""
    if max_s > 0.2 or mean_s > 0.02:
        return 2.0
    if max_s > 0.1:
        return 1.0
    if max_s > 0.02:
        return 0.5
    return 0.0


class ConstraintMonitor(LeafSystem):
    """Checks joint_pos, joint_vel, ee and link every control step and scores the episode.

    Input ``observation`` is the robot's observation in the challenge layout (the world's
    ``<side>_observation``: q and the filtered dq after the six puck entries); the ee and link
    positions come from forward kinematics of q. Input ``agent_step_time`` is the agent's last step
    time in seconds, measured by the caller (leave it at 0 to score physics only).

    Each violation type costs its points at most once per episode (joint_pos 2, ee 3, link 3,
    joint_vel 1), plus the computation-time points. The state (counts, step-time sums) lives in the
    Context; :meth:`Reset` starts an episode and :meth:`Report` reads it.

    Output ``violations``: ``[steps with joint_pos, joint_vel, ee, link; penalty points]``.

    .. pydrake_system::

        name: ConstraintMonitor
        input_ports:
        - observation
        - agent_step_time
        output_ports:
        - violations
    """

    def __init__(self, kind: str, control_period: float, bounds: ConstraintBounds = ConstraintBounds()):
        super().__init__()
        self.set_name(f"constraint_monitor_{kind}")
        self._kin = RobotKinematics(kind)
        self._bounds = bounds
        n = self._kin.n
        self._n = n
        # The scaled limits, as violations() computes them.
        self._q_lo, self._q_hi = bounds.limit_fraction * self._kin.q_min, bounds.limit_fraction * self._kin.q_max
        self._v_hi = bounds.limit_fraction * self._kin.v_max
        self._obs_port = self.DeclareVectorInputPort("observation", 6 + 2 * n)
        self._time_port = self.DeclareVectorInputPort("agent_step_time", 1)
        # State: [steps; violation steps per type (4); step-time sum; step-time max; timed steps].
        self._index = self.DeclareDiscreteState(8)
        self.DeclarePeriodicDiscreteUpdateEvent(control_period, 0.0, self._Update)
        self.DeclareVectorOutputPort("violations", 5, self._CalcViolations, prerequisites_of_calc={self.xd_ticket()})

    def violations(self, q, dq) -> dict:
        """Which constraints the state (q, dq) violates, as {type: bool}."""
        flags = self._flags(np.asarray(q, float), np.asarray(dq, float))
        return {name: bool(flag) for name, flag in zip(VIOLATION_TYPES, flags)}

    def Reset(self, context) -> None:
        context.SetDiscreteState(self._index, np.zeros(8))

    def _flags(self, q, dq) -> tuple:
        """:meth:`violations` as a tuple in the order of VIOLATION_TYPES (the 50 Hz update's form)."""
        b, k = self._bounds, self._kin
        ee = k.ee_position(q)
        ee_bad = ee[0] < b.ee_x_min or abs(ee[1]) > b.ee_y_abs_max or abs(ee[2] - k.spec.ee_height) > b.ee_z_tolerance
        links = k.link_heights(q)
        return (
            (q < self._q_lo).any() or (q > self._q_hi).any(),
            (np.abs(dq) > self._v_hi).any(),
            ee_bad,
            bool(links.size) and (links <= b.link_z_min).any(),
        )

    def _Update(self, context, discrete_state):
        obs = self._obs_port.Eval(context)
        n = self._n
        flags = self._flags(obs[6 : 6 + n], obs[6 + n : 6 + 2 * n])
        x = context.get_discrete_state(self._index).get_value().copy()
        x[0] += 1
        x[1:5] += flags
        step_time = float(self._time_port.Eval(context)[0]) if self._time_port.HasValue(context) else 0.0
        if not np.isfinite(step_time) or step_time < 0:
            raise ValueError(f"agent_step_time must be a finite time >= 0 s, got {step_time}")
        x[5] += step_time
        x[6] = max(x[6], step_time)
        x[7] += 1
        discrete_state.set_value(self._index, x)

    def report_from_state(self, x) -> EpisodeConstraintReport:
        steps = int(x[0])
        counts = {name: int(x[1 + i]) for i, name in enumerate(VIOLATION_TYPES)}
        violated = {name: c > 0 for name, c in counts.items()}
        mean = x[5] / x[7] if x[7] > 0 else 0.0
        comp = computation_penalty(x[6], mean)
        points = sum(PENALTY[name] for name, bad in violated.items() if bad) + comp
        return EpisodeConstraintReport(
            steps=steps,
            violation_steps=counts,
            violated=violated,
            computation_max_s=float(x[6]),
            computation_mean_s=float(mean),
            computation_penalty=comp,
            penalty_points=points,
        )

    def Report(self, context) -> EpisodeConstraintReport:
        return self.report_from_state(context.get_discrete_state(self._index).get_value())

    def _CalcViolations(self, context, output: BasicVector):
        x = context.get_discrete_state(self._index).get_value()
        report = self.report_from_state(x)
        output.SetFromVector(np.append(x[1:5], report.penalty_points))
