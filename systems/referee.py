"""Referee: goals, faults, stalls, serves and the score (SPEC section 8)."""

import dataclasses
import enum

import numpy as np
from pydrake.systems.framework import BasicVector, EventStatus, LeafSystem

from .seeding import check_seed
from .table_geometry import TableGeometry


class RefereeEvent(enum.IntEnum):
    """What the referee called at its last decision (the ``last_event`` field of its status)."""

    NONE = 0
    GOAL_HOME = 1  # the home robot scored (the puck entered the away goal, x > +L)
    GOAL_AWAY = 2  # the away robot scored (x < -L)
    FAULT_HOME = 3  # the puck stayed too long on the home half
    FAULT_AWAY = 4
    STALL = 5
    OUT_OF_TABLE = 6
    SERVE = 7  # the first serve of an episode


# Layout of the referee's state and of its ``status`` output.
STATUS_FIELDS = (
    "score_home",
    "score_away",
    "faults_home",
    "faults_away",
    "goals_home",
    "goals_away",
    "stalls",
    "out_of_table",
    "serves",
    "fault_timer",
    "timer_side",
    "reset_pending",
    "serve_x",
    "serve_y",
    "serve_vx",
    "serve_vy",
    "last_event",
    "last_event_time",
)
S = {name: i for i, name in enumerate(STATUS_FIELDS)}


@dataclasses.dataclass(frozen=True)
class RefereeRules:
    """Numbers of the rules; defaults from SPEC sections 2 and 8."""

    table: TableGeometry = TableGeometry()
    fault_time: float = 15.0
    neutral_zone: float = 0.15
    stall_speed: float = 0.025
    faults_per_point: int = 3
    serve_x: tuple = (0.2, 0.7)
    serve_y: float = 0.39105
    serve_speed: tuple = (0.0, 0.0)
    first_serve: str = "random"
    end_episode_on_goal: bool = False


class Referee(LeafSystem):
    """Watches the puck every control period and calls goals, faults, stalls and out-of-table pucks.

    Rules (T frame; the home robot defends x < 0):

    - goal: |y| <= goal_half_width and |x| > half_length; the conceding side serves next;
    - fault: the puck stays on one side for more than ``fault_time`` while |x| >= ``neutral_zone``
      (time in the neutral band does not count; crossing to the other side restarts the clock). It is
      re-served on the other side, and every ``faults_per_point``-th fault of a robot gives its
      opponent a point;
    - stall: |x| < neutral_zone and |x_dot| < stall_speed: re-served on a random side, no fault;
    - out of table: the puck's centre beyond a rim line outside the goal mouths: re-served on the
      side where it left.

    A serve places the puck at x = U[serve_x] on the serving side (sign), y = U[-serve_y, serve_y],
    at rest unless ``serve_speed`` says otherwise (uniform speed, uniform heading). Serve k of an
    episode draws from ``numpy.random.default_rng([seed, k])``, with the seed held in the Context, so
    a seed replays the same serves whatever the order of calls.

    After a call the referee sets ``reset_pending`` with the serve it wants and makes no further
    call until the world has applied it (:meth:`AcknowledgeReset`): the world places the puck and
    returns the robots to home (SPEC section 8). With ``end_episode_on_goal`` a goal also ends the
    simulation (``EventStatus.ReachedTermination``).

    .. pydrake_system::

        name: Referee
        input_ports:
        - puck_state
        output_ports:
        - status
        - score
    """

    def __init__(self, rules: RefereeRules, control_period: float):
        super().__init__()
        self.set_name("referee")
        self._rules = rules
        self._T = control_period
        self._puck_port = self.DeclareVectorInputPort("puck_state", 6)
        self._status_index = self.DeclareDiscreteState(len(STATUS_FIELDS))
        self._seed_index = self.DeclareDiscreteState(1)
        self.DeclarePeriodicDiscreteUpdateEvent(control_period, 0.0, self._Update)
        ticket = {self.discrete_state_ticket(self._status_index)}
        self.DeclareVectorOutputPort("status", len(STATUS_FIELDS), self._CalcStatus, prerequisites_of_calc=ticket)
        self.DeclareVectorOutputPort("score", 2, self._CalcScore, prerequisites_of_calc=ticket)

    @property
    def rules(self) -> RefereeRules:
        return self._rules

    # ---------------------------------------------------------------- episode control

    def Reset(self, context, seed: int) -> None:
        """Clears the score and counters and requests the episode's first serve, drawn from ``seed``."""
        seed = check_seed(seed)
        context.SetDiscreteState(self._seed_index, np.array([float(seed)]))
        status = np.zeros(len(STATUS_FIELDS))
        rng = self._serve_rng(seed, 0)
        first = self._rules.first_serve
        side = (-1.0 if rng.random() < 0.5 else 1.0) if first == "random" else (-1.0 if first == "home" else 1.0)
        self._request_serve(status, side, rng)
        status[S["last_event"]] = RefereeEvent.SERVE
        status[S["last_event_time"]] = context.get_time()
        context.SetDiscreteState(self._status_index, status)

    def AcknowledgeReset(self, context) -> None:
        """Marks the pending serve as applied by the world; the referee resumes its calls."""
        status = context.get_discrete_state(self._status_index).get_value().copy()
        status[S["reset_pending"]] = 0.0
        status[S["fault_timer"]] = 0.0
        status[S["timer_side"]] = 0.0
        context.SetDiscreteState(self._status_index, status)

    def pending_serve(self, context) -> np.ndarray | None:
        """The puck state [x, y, yaw, vx, vy, yaw_rate] the referee wants, or None."""
        status = context.get_discrete_state(self._status_index).get_value()
        if status[S["reset_pending"]] < 0.5:
            return None
        return np.array(
            [status[S["serve_x"]], status[S["serve_y"]], 0.0, status[S["serve_vx"]], status[S["serve_vy"]], 0.0]
        )

    def status(self, context) -> dict:
        values = context.get_discrete_state(self._status_index).get_value()
        return {name: float(values[i]) for i, name in enumerate(STATUS_FIELDS)}

    # ---------------------------------------------------------------- rules

    @staticmethod
    def _serve_rng(seed, index):
        return np.random.default_rng([int(seed), int(index)])

    def _request_serve(self, status, side: float, rng) -> None:
        """Draws a serve on ``side`` (-1 home half, +1 away half) into ``status``."""
        r = self._rules
        status[S["serve_x"]] = side * rng.uniform(*r.serve_x)
        status[S["serve_y"]] = rng.uniform(-r.serve_y, r.serve_y)
        speed = rng.uniform(*r.serve_speed)
        heading = rng.uniform(-np.pi, np.pi)
        status[S["serve_vx"]] = speed * np.cos(heading)
        status[S["serve_vy"]] = speed * np.sin(heading)
        status[S["reset_pending"]] = 1.0
        status[S["serves"]] += 1

    def decide(self, status: np.ndarray, puck: np.ndarray, seed: int) -> RefereeEvent:
        """Applies the rules to one control tick: updates ``status`` in place, returns the call."""
        r = self._rules
        x, y, vx = puck[0], puck[1], puck[3]
        L, W, G = r.table.half_length, r.table.half_width, r.table.goal_half_width
        event = RefereeEvent.NONE
        serve_side = 0.0
        if abs(x) > L and abs(y) <= G:
            if x > 0:
                event, serve_side = RefereeEvent.GOAL_HOME, 1.0
                status[S["score_home"]] += 1
                status[S["goals_home"]] += 1
            else:
                event, serve_side = RefereeEvent.GOAL_AWAY, -1.0
                status[S["score_away"]] += 1
                status[S["goals_away"]] += 1
        elif abs(x) > L or abs(y) > W:
            event, serve_side = RefereeEvent.OUT_OF_TABLE, float(np.sign(x) or 1.0)
            status[S["out_of_table"]] += 1
        else:
            side = float(np.sign(x)) if abs(x) >= r.neutral_zone else 0.0
            if side != 0.0:
                if side == status[S["timer_side"]]:
                    status[S["fault_timer"]] += self._T
                else:
                    status[S["timer_side"]] = side
                    status[S["fault_timer"]] = self._T
            if status[S["fault_timer"]] > r.fault_time + 1e-9:
                if status[S["timer_side"]] < 0:
                    event, serve_side, who, other = RefereeEvent.FAULT_HOME, 1.0, "home", "away"
                else:
                    event, serve_side, who, other = RefereeEvent.FAULT_AWAY, -1.0, "away", "home"
                status[S[f"faults_{who}"]] += 1
                if status[S[f"faults_{who}"]] % r.faults_per_point == 0:
                    status[S[f"score_{other}"]] += 1
            elif abs(x) < r.neutral_zone and abs(vx) < r.stall_speed:
                event = RefereeEvent.STALL
                serve_side = 0.0  # drawn below
                status[S["stalls"]] += 1
        if event != RefereeEvent.NONE:
            rng = self._serve_rng(seed, status[S["serves"]])
            if serve_side == 0.0:
                serve_side = -1.0 if rng.random() < 0.5 else 1.0
            status[S["fault_timer"]] = 0.0
            status[S["timer_side"]] = 0.0
            self._request_serve(status, serve_side, rng)
        return event

    def _Update(self, context, discrete_state):
        status = context.get_discrete_state(self._status_index).get_value().copy()
        if status[S["reset_pending"]] > 0.5:
            return EventStatus.DidNothing()
        seed = int(context.get_discrete_state(self._seed_index).get_value()[0])
        event = self.decide(status, self._puck_port.Eval(context), seed)
        if event != RefereeEvent.NONE:
            status[S["last_event"]] = event
            status[S["last_event_time"]] = context.get_time()
        discrete_state.set_value(self._status_index, status)
        if self._rules.end_episode_on_goal and event in (RefereeEvent.GOAL_HOME, RefereeEvent.GOAL_AWAY):
            return EventStatus.ReachedTermination(self, f"goal: {event.name}")
        return EventStatus.Succeeded()

    def _CalcStatus(self, context, output: BasicVector):
        output.SetFromVector(context.get_discrete_state(self._status_index).get_value())

    def _CalcScore(self, context, output: BasicVector):
        values = context.get_discrete_state(self._status_index).get_value()
        output.SetFromVector(values[[S["score_home"], S["score_away"]]])
