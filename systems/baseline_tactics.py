"""BaselineTactics: our implementation of the challenge baseline's tactics (SPEC section 10)."""

import dataclasses
import enum
import math

import numpy as np
from pydrake.systems.framework import BasicVector, LeafSystem

from .policy_skill import predict_crossing_y
from .robot_frame import BASE_X
from .skill_controller import AgentStateView
from .table_geometry import TableGeometry
from .tickets import untimed


class Tactic(enum.IntEnum):
    INIT = 0
    READY = 1
    PREPARE = 2
    DEFEND = 3
    SMASH = 4


@dataclasses.dataclass(frozen=True)
class BaselineConfig:
    """Thresholds and speeds of SPEC section 10 (robot frame R, SI units)."""

    min_tactic_steps: int = 15  # a tactic is kept at least this long unless it has finished
    static_speed: float = 0.4  # the puck is static below this speed ...
    static_steps: int = 3  # ... for more than this many steps
    approach_steps: int = 3  # approaching (x_dot < 0 with x > defend_x) for more than this many steps
    smash_x: tuple = (0.8, 1.3)  # a static puck here (and |y| < hit_width) is smashed
    hit_width: float = 0.39105
    defend_x: float = 0.8  # the defence line
    defend_y: float = 0.45  # only crossings with |y| <= this are defended
    smash_target: tuple = (2.49, 0.0)
    smash_speed: float = 1.2  # [m/s] at the puck
    prepare_speed: float = 0.5
    ready_position: tuple = (0.65, 0.0)
    ready_speed: float = 0.6
    replan_steps: int = 5  # replan every 0.1 s
    lookahead: float = 0.08  # [s] the target runs this far ahead on the plan (the layer's lag)
    follow_through: float = 0.2  # [m] past the puck after a smash
    staging: float = 0.2  # [m] behind the puck: where a smash starts when the ee is not behind it
    # Tactics it may pick besides READY (names of Tactic); a task's evaluation restricts them.
    allowed: tuple = ("prepare", "defend", "smash")


def bezier(points: np.ndarray, s: float) -> np.ndarray:
    """Point of the cubic Bezier curve with control points ``points`` (4 x 2) at s in [0, 1]."""
    s = min(max(s, 0.0), 1.0)
    u = 1.0 - s
    return (u ** 3) * points[0] + 3 * u * u * s * points[1] + 3 * u * s * s * points[2] + s ** 3 * points[3]


def plan_bezier(p0, v0, p3, v3, average_speed: float, min_duration: float = 0.1):
    """A cubic from p0 (velocity v0) to p3 (velocity v3) and its duration (distance / speed)."""
    p0, v0, p3, v3 = (np.asarray(a, float) for a in (p0, v0, p3, v3))
    duration = max(np.linalg.norm(p3 - p0) / max(average_speed, 1e-3), min_duration)
    points = np.array([p0, p0 + v0 * duration / 3.0, p3 - v3 * duration / 3.0, p3])
    return points, duration


class BaselineTactics(LeafSystem):
    """Tactics FSM with Cartesian plans, producing an ``ee_target`` for the DiffIkConstraintLayer.

    Input ``agent_state`` (the ObservationBuilder's unscaled state). Each control step it counts
    how long the puck has been static and approaching, keeps the current tactic for at least
    ``min_tactic_steps`` unless it has finished, and otherwise picks (SPEC section 10):

    - SMASH: static puck at x in ``smash_x``, |y| < hit_width: a cubic Bezier to the point behind
      the puck on the line to ``smash_target``, arriving at ``smash_speed``, then through the puck;
    - DEFEND: approaching puck predicted to cross x = ``defend_x`` with |y| <= ``defend_y``: a
      lateral move to the crossing;
    - PREPARE: static puck at x < smash_x[0], or x < smash_x[1] with |y| >= hit_width: a push
      along the wall, out of the corner;
    - READY: back to ``ready_position`` at ``ready_speed``.

    Plans are replanned every ``replan_steps``; the output is the plan's point ``lookahead`` ahead.
    Output ``tactic`` ([Tactic]) tells which one is active.
    """

    def __init__(self, num_joints: int, mallet_radius: float, control_period: float,
                 config: BaselineConfig = BaselineConfig(), table: TableGeometry = TableGeometry(),
                 name: str = "baseline_tactics"):
        super().__init__()
        self.set_name(name)
        self.config = config
        self.view = AgentStateView(num_joints)
        self._T = control_period
        self._table = table
        self._contact = table.puck_radius + mallet_radius
        # state: [tactic, steps in tactic, static count, approach count, plan age, plan start time,
        #         duration, control points (8), follow-through direction (2), phase]
        self._size = 18
        self._state_port = self.DeclareVectorInputPort("agent_state", self.view.size)
        self._index = self.DeclareDiscreteState(self.initial_state())
        self.DeclarePeriodicDiscreteUpdateEvent(control_period, 0.0, self._Update)
        self._next_port = self.DeclareVectorOutputPort("next_state", self._size + 2, self._CalcNext,
                                                       prerequisites_of_calc=untimed(self))
        self.DeclareVectorOutputPort("ee_target", 2, self._CalcTarget, prerequisites_of_calc=untimed(self))
        self.DeclareVectorOutputPort("tactic", 1, self._CalcTactic, prerequisites_of_calc=untimed(self))

    def initial_state(self) -> np.ndarray:
        x = np.zeros(self._size)
        x[0] = Tactic.INIT
        return x

    def Reset(self, context) -> None:
        context.SetDiscreteState(self._index, self.initial_state())

    # ---------------------------------------------------------------- decisions

    def choose(self, s, static_count: int, approach_count: int) -> Tactic:
        tactic = self._choose(s, static_count, approach_count)
        return tactic if tactic.name.lower() in self.config.allowed else Tactic.READY

    def _choose(self, s, static_count: int, approach_count: int) -> Tactic:
        c = self.config
        p, v = self.view.puck(s), self.view.puck_velocity(s)
        static = static_count > c.static_steps
        if p[0] >= BASE_X:  # the opponent's half: wait
            return Tactic.READY
        if approach_count > c.approach_steps:
            crossing = predict_crossing_y(p, v, c.defend_x, self._table)
            if crossing is not None and abs(crossing[0]) <= c.defend_y:
                return Tactic.DEFEND
        if static and c.smash_x[0] <= p[0] <= c.smash_x[1] and abs(p[1]) < c.hit_width:
            return Tactic.SMASH
        if static and (p[0] < c.smash_x[0] or (p[0] < c.smash_x[1] and abs(p[1]) >= c.hit_width)):
            return Tactic.PREPARE
        return Tactic.READY

    def finished(self, tactic: Tactic, s, x) -> bool:
        v = self.view.puck_velocity(s)
        if tactic == Tactic.INIT:
            return True
        if tactic == Tactic.READY:
            return bool(np.linalg.norm(self.view.ee(s) - np.asarray(self.config.ready_position)) < 0.03)
        if tactic == Tactic.DEFEND:
            return bool(v[0] >= 0.0)
        # SMASH / PREPARE: done once the puck has been struck (it moves away from the mallet).
        return bool(x[17] >= 1 and math.hypot(v[0], v[1]) > self.config.static_speed)

    # ---------------------------------------------------------------- plans

    def plan(self, tactic: Tactic, s, x) -> tuple[np.ndarray, float, np.ndarray, float]:
        """(control points, duration, follow-through direction, phase) for ``tactic`` from now."""
        c = self.config
        ee, v_ee = self.view.ee(s), self.view.ee_velocity(s)
        p, v = self.view.puck(s), self.view.puck_velocity(s)
        zero = np.zeros(2)
        if tactic in (Tactic.SMASH, Tactic.PREPARE):
            if tactic == Tactic.SMASH:
                aim = np.asarray(c.smash_target) - p
                speed = c.smash_speed
            else:
                # Along the wall toward the centre line, a little into the wall: the puck comes
                # off the wall forward (for a back-band puck, toward the middle of our half).
                if p[0] < c.smash_x[0] and abs(p[1]) < c.hit_width:
                    aim = np.array([c.smash_x[1], 0.0]) - p
                else:
                    aim = np.array([1.0, 0.3 * math.copysign(1.0, p[1])])
                speed = c.prepare_speed
            u = aim / max(np.linalg.norm(aim), 1e-9)
            hit_point = p - self._contact * u
            behind = np.dot(ee - p, u) < -self._contact - 0.03 and abs(u[0] * (ee - p)[1] - u[1] * (ee - p)[0]) < 0.15
            if not behind and x[17] < 1:
                staging = p - (self._contact + c.staging) * u
                points, duration = plan_bezier(ee, v_ee, staging, zero, c.ready_speed * 1.5)
                return points, duration, u, 0.0
            points, duration = plan_bezier(ee, v_ee, hit_point, speed * u, speed * 0.75)
            return points, duration, u, 1.0
        if tactic == Tactic.DEFEND:
            crossing = predict_crossing_y(p, v, c.defend_x, self._table)
            y = crossing[0] if crossing is not None else p[1]
            t = crossing[1] if crossing is not None else 0.3
            goal = np.array([c.defend_x - self._contact, np.clip(y, -c.defend_y, c.defend_y)])
            dist = np.linalg.norm(goal - ee)
            points, duration = plan_bezier(ee, v_ee, goal, zero, max(dist / max(t, 0.1), 0.3))
            return points, duration, zero, 0.0
        points, duration = plan_bezier(ee, v_ee, np.asarray(c.ready_position), zero, c.ready_speed)
        return points, duration, zero, 0.0

    # ---------------------------------------------------------------- step

    def _next(self, context) -> np.ndarray:
        c, T = self.config, self._T
        x = context.get_discrete_state(self._index).get_value().copy()
        s = self._state_port.Eval(context)
        p, v = self.view.puck(s), self.view.puck_velocity(s)
        x[2] = x[2] + 1 if math.hypot(v[0], v[1]) < c.static_speed else 0
        x[3] = x[3] + 1 if (v[0] < 0.0 and p[0] > c.defend_x) else 0
        tactic = Tactic(int(x[0]))
        new = tactic
        if self.finished(tactic, s, x) or x[1] >= c.min_tactic_steps:
            new = self.choose(s, int(x[2]), int(x[3]))
        replan = new != tactic or x[4] >= c.replan_steps
        if new != tactic:
            x[0], x[1], x[17] = new, 0, 0
        if new in (Tactic.SMASH, Tactic.PREPARE) and x[17] >= 1 and x[5] + x[6] <= x[4] * T:
            # Past the hit point: follow through along the aim, no more replanning.
            target = self.view.ee(s) + x[15:17] * c.follow_through
            x[1] += 1
            x[4] += 1
            return np.concatenate([x, target])
        if replan:
            points, duration, direction, phase = self.plan(new, s, x)
            x[4], x[5], x[6] = 0, 0.0, duration
            x[7:15] = points.reshape(-1)
            x[15:17] = direction
            x[17] = max(x[17], phase)
        elapsed = x[4] * T
        target = bezier(x[7:15].reshape(4, 2), (elapsed + c.lookahead) / max(x[6], 1e-6))
        if x[17] >= 1 and elapsed + c.lookahead >= x[6]:
            target = x[13:15] + x[15:17] * c.follow_through  # the hit point, then through the puck
        x[1] += 1
        x[4] += 1
        return np.concatenate([x, target])

    def _Update(self, context, discrete_state):
        discrete_state.set_value(self._index, self._next_port.Eval(context)[:self._size])

    def _CalcNext(self, context, output: BasicVector):
        output.SetFromVector(self._next(context))

    def _CalcTarget(self, context, output: BasicVector):
        output.SetFromVector(self._next_port.Eval(context)[self._size:])

    def _CalcTactic(self, context, output: BasicVector):
        output.SetFromVector([self._next_port.Eval(context)[0]])

    def tactic(self, context) -> Tactic:
        return Tactic(int(context.get_discrete_state(self._index).get_value()[0]))
