"""BaselineTactics: the challenge baseline's tactics, plans and joint commands (SPEC section 10)."""

import dataclasses
import enum
import math

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.systems.framework import BasicVector, LeafSystem

from .anchored_qp import AnchoredQp, AnchoredQpConfig, spline_velocities
from .baseline_puck_tracker import PuckModel, TrackerModel
from .bezier_plan import BezierPlan, MalletBox
from .robot_frame import BASE_X
from .robot_kinematics import RobotKinematics
from .table_geometry import TableGeometry
from .tickets import declare_value_cache, untimed


class Tactic(enum.IntEnum):
    INIT = 0
    READY = 1
    PREPARE = 2
    DEFEND = 3
    SMASH = 4


@dataclasses.dataclass(frozen=True)
class BaselineConfig:
    """Thresholds, targets and speeds of SPEC section 10 (robot frame R, SI units)."""

    min_tactic_steps: int = 15  # a new tactic starts after more than this many steps in one ...
    handback_steps: int = 4  # ... and a tactic hands back to READY after its trigger failed more often
    static_speed: float = 0.4  # [m/s] the puck is static below this speed ...
    static_steps: int = 3  # ... for more than this many steps
    approach_steps: int = 3  # approaching (x_dot < 0 beyond the defence line) for more steps than this
    transversal_ratio: float = 0.15  # |v_x| / |v| below this: moving across, not approaching
    max_prediction_time: float = 1.0  # [s] the prediction horizon, and a new plan's duration
    plan_steps: int = 5  # steps of a plan executed before the next replan (0.1 s)
    plan_tries: int = 10
    hit_range: tuple = (0.8, 1.3)  # a static puck predicted here (and |y| < hit_width) is smashed
    hit_width: float = 0.39105
    defend_range: tuple = (0.8, 1.0)
    defend_width: float = 0.45
    prepare_range: tuple = (0.8, 1.3)
    smash_aim: tuple = (2.49, 0.0)  # the smash drives the puck toward this point
    smash_speed: dict = dataclasses.field(default_factory=lambda: {"iiwa": 1.2, "planar": 1.0})  # [m/s]
    smash_backoff: float = 0.9  # a failed smash plan retries this much slower ...
    smash_delay: float = 0.04  # [s] ... and this much later
    defend_speed: float = 0.05  # [m/s] end speed along the line, toward the puck's side
    prepare_speed: float = 0.2
    ready_position: tuple = (0.65, 0.0)
    ready_speed: float = 0.6  # [m/s] READY and PREPARE plan their time at this speed ...
    ready_min_time: float = 1.0  # [s] ... and take at least this long
    init_lift: float = 0.2  # [m] INIT moves the ee this far above its home
    init_time: float = 2.0  # [s] INIT's first plan duration (x 1.2 per failed try)
    stop_time: float = 0.1  # [s] INIT first stops a moving arm over this time
    start_tactic: str = "ready"  # after a reset ("init": lift off first)
    # The tactics READY may start (names of Tactic); a task's evaluation keeps only its own.
    allowed: tuple = ("smash", "defend", "prepare")
    # A step whose tactic loop gives no command after this many rounds holds the last command at
    # rest (the reference loops until one comes).
    max_rounds: int = 64

    def __post_init__(self):
        unknown = set(self.allowed) - {"smash", "defend", "prepare"}
        if unknown:
            raise ValueError(f"unknown tactics {sorted(unknown)}; expected among smash, defend, prepare")
        if self.start_tactic not in ("ready", "init"):
            raise ValueError(f"start_tactic must be 'ready' or 'init', got {self.start_tactic!r}")


@dataclasses.dataclass
class TacticMemory:
    """Everything BaselineTactics remembers between steps (its abstract state)."""

    restart: bool = True
    q_cmd: np.ndarray = None
    dq_cmd: np.ndarray = None
    x_cmd: np.ndarray = None
    v_cmd: np.ndarray = None
    tactic: Tactic = Tactic.READY
    new_tactic: bool = True
    finished: bool = True
    steps_in_tactic: int = 15
    static_count: int = 0
    approach_count: int = 0
    transversal_count: int = 0
    estimate: np.ndarray = None
    predicted: np.ndarray = None
    predicted_time: float = 0.0
    buffer: np.ndarray = None  # (k, 2, n) commands still to send
    plan: BezierPlan = None
    plan_new: bool = True
    replan_time: float = 0.0
    fail_count: int = 0  # steps the active tactic's trigger has failed
    hit_speed: float = 0.0
    anchor: np.ndarray = None
    t_stop: float = 0.0
    stop_planned: bool = False
    fallbacks: int = 0  # steps that found no command and held the last one

    def copy(self) -> "TacticMemory":
        # A shallow copy of the fields (dataclasses.replace without its per-field work), then the arrays.
        other = object.__new__(type(self))
        other.__dict__.update(self.__dict__)
        for name in ("q_cmd", "dq_cmd", "x_cmd", "v_cmd", "estimate", "predicted", "buffer", "anchor"):
            value = getattr(self, name)
            if value is not None:
                setattr(other, name, value.copy())
        if self.plan is not None:
            other.plan = self.plan.copy()
        return other

    def __deepcopy__(self, memo) -> "TacticMemory":
        # Drake clones abstract state with deepcopy at every update: the arrays are all there is.
        return self.copy()


# ------------------------------------------------------------------------------- triggers


def can_smash(memory: TacticMemory, c: BaselineConfig) -> bool:
    """A static puck predicted inside the hit range."""
    p = memory.predicted
    return bool(
        memory.static_count > c.static_steps and c.hit_range[0] < p[0] < c.hit_range[1] and abs(p[1]) < c.hit_width
    )


def puck_stuck(memory: TacticMemory, c: BaselineConfig) -> bool:
    """A static puck by our end (short of the hit range) or by a long rim: it needs preparing."""
    p = memory.predicted
    if memory.static_count <= c.static_steps:
        return False
    return bool(p[0] < c.hit_range[0] or (p[0] < c.hit_range[1] and abs(p[1]) > c.hit_width))


def should_defend(memory: TacticMemory, c: BaselineConfig, dt: float) -> bool:
    """An approaching puck predicted to cross the defence band with time to get there. A puck
    predicted short of the band (beyond x = defend_range[1]) extends the horizon (side effect on
    ``memory.predicted_time``) by the time it needs to reach the band."""
    if memory.approach_count <= c.approach_steps:
        return False
    p = memory.predicted
    if (
        c.defend_range[0] <= p[0] <= c.defend_range[1]
        and abs(p[1]) <= c.defend_width
        and memory.predicted_time >= c.plan_steps * dt
    ):
        return True
    if memory.predicted_time < c.max_prediction_time and p[0] > c.defend_range[1] and p[2] != 0.0:
        memory.predicted_time = float(
            np.clip(memory.predicted_time + (c.defend_range[1] - p[0]) / p[2], 0.0, c.max_prediction_time)
        )
    return False


def count_puck(memory: TacticMemory, estimate, c: BaselineConfig) -> None:
    """The static, transversal and approaching counters after a new estimate (x, y, vx, vy, ...)."""
    v = estimate[2:4]
    speed = math.hypot(v[0], v[1])
    if speed < c.static_speed:
        memory.static_count += 1
        memory.approach_count = 0
        memory.transversal_count = 0
        return
    memory.static_count = 0
    if abs(v[0]) / speed < c.transversal_ratio:
        memory.transversal_count += 1
        memory.approach_count = 0
    elif v[0] < 0.0 and estimate[0] > c.defend_range[0]:
        memory.approach_count += 1


# ------------------------------------------------------------------------------- targets


def smash_target(puck_xy, mallet_radius: float, speed: float, c: BaselineConfig):
    """(position, velocity): one mallet radius behind the puck centre on the line to the aim
    point, so the mallet's centre would end inside the puck and is still accelerating at contact."""
    d = np.asarray(c.smash_aim, float) - puck_xy
    d = d / np.linalg.norm(d)
    return puck_xy - d * mallet_radius, d * speed


def defend_target(puck_xy, mallet_radius: float, c: BaselineConfig):
    """(position, velocity): beside the puck's predicted crossing, on the side it lies to, moving
    slowly toward it."""
    d = np.array([0.0, math.copysign(1.0, puck_xy[1] + 1e-6)])
    return puck_xy - d * mallet_radius, d * c.defend_speed


def prepare_target(puck_xy, mallet_radius: float, puck_radius: float, c: BaselineConfig):
    """(position, velocity): touching the puck, pushing it along [-1, 0.2 s] by our end (into the
    end rim and back out), along [-0.5, s] deep in the hit range, else along [0, s] (into the long
    rim); s the sign of its y."""
    s = math.copysign(1.0, puck_xy[1] + 1e-6)
    if puck_xy[0] < c.prepare_range[0]:
        d = np.array([-1.0, 0.2 * s])
    elif abs(puck_xy[0]) > 0.5 * (c.prepare_range[0] + c.prepare_range[1]):
        d = np.array([-0.5, s])
    else:
        d = np.array([0.0, s])
    d = d / np.linalg.norm(d)
    return puck_xy - d * (mallet_radius + puck_radius), d * c.prepare_speed


def ready_time(x_cmd, c: BaselineConfig, home) -> float:
    """READY's plan duration: home at the default speed, at least ``ready_min_time``."""
    return max(float(np.linalg.norm(np.asarray(home) - x_cmd)) / c.ready_speed, c.ready_min_time)


def cubic_segment(p0, v0, p1, v1, duration: float, dt: float) -> np.ndarray:
    """Samples (k, dim) at dt, 2 dt, ... duration of the cubic with the given end values."""
    k = max(int(round(duration / dt)), 1)
    T = k * dt
    p0, v0, p1, v1 = (np.asarray(a, float) for a in (p0, v0, p1, v1))
    a2 = (3 * (p1 - p0) - (2 * v0 + v1) * T) / T**2
    a3 = (-2 * (p1 - p0) + (v0 + v1) * T) / T**3
    t = (np.arange(k) + 1.0)[:, None] * dt
    return p0 + v0 * t + a2 * t**2 + a3 * t**3


# ------------------------------------------------------------------------------- the machine


class TacticMachine:
    """One step of the baseline: counters, tactic choice, plans and the command buffer.

    The tactic loop follows SPEC section 10: each step updates the puck prediction, lets the
    active tactic decide whether to hand over (only after ``min_tactic_steps`` unless it has
    finished), and, when the tactic is new or its buffer has run out, plans the next 0.1 s from
    the commanded state: a Bezier segment, the anchored QP on its points, and commands from the
    spline through the joints. A failed plan retries (slower and later for SMASH). The step sends
    the first command of the buffer.
    """

    def __init__(
        self,
        kind: str,
        control_period: float,
        config: BaselineConfig = BaselineConfig(),
        qp: AnchoredQpConfig = AnchoredQpConfig(),
        tracker: TrackerModel | None = None,
        table: TableGeometry = TableGeometry(),
    ):
        self.kind, self.dt, self.c = kind, control_period, config
        self.kin = RobotKinematics(kind)
        self.spec = self.kin.spec
        self.n = self.kin.n
        self.qp = AnchoredQp(kind, control_period, qp, self.kin)
        self.puck = PuckModel(tracker or TrackerModel(dt=control_period), table)
        self.table = table
        r_m = self.spec.mallet_radius
        self.mallet_radius = r_m
        # The plan's box: from our end rim to 0.1 m short of the centre line, inside the long rims.
        self.box = MalletBox(BASE_X - table.half_length + r_m, BASE_X - 0.1, table.half_width - r_m)
        self.home = np.array([c for c in config.ready_position] + [self.spec.ee_height])
        self.q_anchor_home = self.spec.q_home.copy()
        self.smash_speed = config.smash_speed[kind]

    def initial_memory(self) -> TacticMemory:
        n = self.n
        start = Tactic.INIT if self.c.start_tactic == "init" else Tactic.READY
        return TacticMemory(
            q_cmd=np.zeros(n),
            dq_cmd=np.zeros(n),
            x_cmd=np.zeros(3),
            v_cmd=np.zeros(3),
            tactic=start,
            steps_in_tactic=self.c.min_tactic_steps,
            estimate=np.zeros(6),
            predicted=np.zeros(6),
            buffer=np.zeros((0, 2, n)),
            plan=BezierPlan(self.box, self.dt),
            anchor=self.q_anchor_home.copy(),
        )

    def allowed(self, name: str) -> bool:
        return name in self.c.allowed

    # ------------------------------------------------------------------ prediction and choice

    def update_prediction(self, m: TacticMemory, stop_line: float | None = None) -> None:
        if stop_line is None:
            stop_line = self.c.defend_range[0] if m.estimate[0] >= self.c.defend_range[0] else 0.0
        m.predicted, m.predicted_time = self.puck.predict(m.estimate, m.predicted_time, stop_line)

    def set_tactic(self, m: TacticMemory, tactic: Tactic) -> None:
        if tactic != m.tactic:
            m.new_tactic = True
            m.steps_in_tactic = 0
            m.tactic = tactic
            m.stop_planned = False

    def decide(self, m: TacticMemory) -> None:
        """The active tactic's hand-over rule."""
        c, empty = self.c, len(m.buffer) == 0
        if m.tactic == Tactic.READY:
            if self.allowed("smash") and can_smash(m, c):
                self.set_tactic(m, Tactic.SMASH)
            elif self.allowed("defend") and should_defend(m, c, self.dt):
                self.set_tactic(m, Tactic.DEFEND)
            elif self.allowed("prepare") and puck_stuck(m, c):
                self.set_tactic(m, Tactic.PREPARE)
        elif m.tactic == Tactic.PREPARE:
            m.fail_count = 0 if puck_stuck(m, c) else m.fail_count + 1
            if (m.fail_count > c.handback_steps or m.finished) and empty:
                self.set_tactic(m, Tactic.READY)
        elif m.tactic == Tactic.DEFEND:
            self.update_prediction(m, c.defend_range[0])
            m.fail_count = 0 if should_defend(m, c, self.dt) else m.fail_count + 1
            if (m.fail_count > c.handback_steps or m.finished) and empty:
                self.set_tactic(m, Tactic.READY)
        elif m.tactic == Tactic.SMASH:
            m.fail_count = m.fail_count + 1 if (not can_smash(m, c) or m.finished) else 0
            if m.fail_count > c.handback_steps and empty:
                self.set_tactic(m, Tactic.READY)

    def update_tactic(self, m: TacticMemory) -> None:
        self.update_prediction(m)
        if m.steps_in_tactic > self.c.min_tactic_steps or m.finished:
            self.decide(m)
        else:
            m.steps_in_tactic += 1

    def ready(self, m: TacticMemory) -> bool:
        """Whether the active tactic plans now (a new tactic sets itself up here)."""
        c, empty = self.c, len(m.buffer) == 0
        if m.tactic == Tactic.INIT:
            return m.new_tactic
        if m.new_tactic:
            m.finished = False
            m.plan_new = True
            m.replan_time = 0.0
            m.fail_count = 0
            m.predicted_time = c.max_prediction_time
            m.anchor = self.q_anchor_home.copy()
            m.hit_speed = self.smash_speed
            if m.tactic == Tactic.READY:
                m.t_stop = ready_time(m.x_cmd, c, self.home)
            return True
        if m.tactic == Tactic.READY and empty:
            m.t_stop = ready_time(m.x_cmd, c, self.home)
            return True
        if m.tactic == Tactic.SMASH:
            return empty and can_smash(m, c)
        return empty

    # ------------------------------------------------------------------ plans

    def _positions(self, samples: np.ndarray) -> np.ndarray:
        return np.column_stack([samples[:, :2], np.full(len(samples), self.spec.ee_height)])

    def _segment(self, m: TacticMemory, target, velocity, duration: float, finish_at: float):
        """Starts or updates the Bezier plan and samples its next segment: (samples, last) or
        (None, True) when nothing is left. ``finish_at``: below 2 * plan_steps * dt the rest of
        the plan is taken whole when it lasts at least this long."""
        plan = m.plan
        if m.plan_new:
            plan.plan(m.x_cmd[:2], m.v_cmd[:2], target, velocity, duration)
        elif plan.t_final > m.replan_time:
            plan.replan(m.replan_time, target, velocity, duration)
        if plan.t_final >= 2 * self.c.plan_steps * self.dt - 1e-9:
            return plan.sample(self.c.plan_steps), False
        if plan.t_final >= finish_at - 1e-9 and plan.t_final > 0:
            return plan.sample(), True
        return None, True

    def _execute(self, m: TacticMemory, samples, anchor) -> bool:
        ok, commands = self.qp.trajectory(self._positions(samples), m.q_cmd, m.dq_cmd, anchor)
        m.buffer = commands
        return ok and len(commands) > 0

    def apply(self, m: TacticMemory) -> None:
        c, dt = self.c, self.dt
        tactic = m.tactic
        if tactic == Tactic.INIT:
            self._apply_init(m)
            return
        m.new_tactic = False
        if tactic == Tactic.READY:
            target, velocity = self.home[:2], np.zeros(2)
        elif tactic == Tactic.PREPARE:
            target, velocity = prepare_target(m.predicted[:2], self.mallet_radius, self.table.puck_radius, c)
        elif tactic == Tactic.DEFEND:
            target, velocity = defend_target(m.predicted[:2], self.mallet_radius, c)
        else:
            hit_point, direction = smash_target(m.predicted[:2], self.mallet_radius, 1.0, c)
            ok, posture = self.qp.hitting_posture(
                np.append(hit_point, self.spec.ee_height), np.append(direction, 0.0), m.anchor
            )
            if ok:
                m.anchor = posture
            target, velocity = smash_target(m.predicted[:2], self.mallet_radius, m.hit_speed, c)
        anchor = m.anchor if tactic in (Tactic.SMASH, Tactic.PREPARE, Tactic.DEFEND) else self.q_anchor_home
        whole_from = m.replan_time if tactic in (Tactic.READY, Tactic.SMASH) else 2 * dt
        for _ in range(c.plan_tries):
            if tactic == Tactic.READY:
                duration = m.t_stop
            else:
                if tactic == Tactic.PREPARE and m.plan_new:
                    m.predicted_time = max(
                        float(np.linalg.norm(m.x_cmd[:2] - m.predicted[:2])) / c.ready_speed, c.ready_min_time
                    )
                duration = m.predicted_time
            samples, last = self._segment(m, target, velocity, duration, whole_from)
            if samples is None:
                break
            if last:
                m.finished = True
            if self._execute(m, samples, anchor):
                m.replan_time = c.plan_steps * dt
                m.plan_new = False
                left = m.plan.t_final - len(m.buffer) * dt
                if tactic == Tactic.READY:
                    m.t_stop = left
                    m.predicted_time = max(0.0, m.predicted_time)
                elif tactic == Tactic.DEFEND:
                    m.predicted_time = float(np.clip(left, 0.0, c.max_prediction_time))
                elif tactic == Tactic.SMASH:
                    m.predicted_time = max(0.0, left)
                else:
                    m.predicted_time = left
                return
            if tactic == Tactic.READY:
                m.t_stop *= 1.5
            elif tactic == Tactic.SMASH:
                m.predicted_time += c.smash_delay
                m.hit_speed *= c.smash_backoff
                target, velocity = smash_target(m.predicted[:2], self.mallet_radius, m.hit_speed, c)
            else:
                m.predicted_time += c.plan_steps * dt
            m.replan_time = 0.0
            m.finished = False
        m.finished = True

    def _apply_init(self, m: TacticMemory) -> None:
        """INIT: stop a moving arm over ``stop_time``, then a cubic to ``init_lift`` above home."""
        c, dt = self.c, self.dt
        if not m.new_tactic:
            return
        if np.linalg.norm(m.dq_cmd) > 0.01:
            if not m.stop_planned:
                q_end = m.q_cmd + m.dq_cmd * 0.04
                knots = cubic_segment(m.q_cmd, m.dq_cmd, q_end, np.zeros(self.n), c.stop_time, dt)
                m.buffer = np.stack([knots, spline_velocities(m.q_cmd, m.dq_cmd, knots, dt)], axis=1)
                m.stop_planned = True
        else:
            m.buffer = np.zeros((0, 2, self.n))
        if len(m.buffer) == 0:
            duration = c.init_time
            goal = self.home + np.array([0.0, 0.0, c.init_lift])
            for _ in range(c.plan_tries):
                positions = cubic_segment(m.x_cmd, m.v_cmd, goal, np.zeros(3), duration, dt)
                ok, commands = self.qp.trajectory(positions, m.q_cmd, m.dq_cmd, self.q_anchor_home)
                m.buffer = commands
                if ok:
                    m.new_tactic = False
                    break
                duration *= 1.2

    # ------------------------------------------------------------------ the step

    def _set_command(self, m: TacticMemory, q, dq) -> None:
        m.q_cmd, m.dq_cmd = np.array(q, float), np.array(dq, float)
        m.x_cmd = self.kin.ee_position(m.q_cmd)
        m.v_cmd = self.kin.ee_jacobian(m.q_cmd) @ m.dq_cmd

    def step(self, memory: TacticMemory, estimate, q_obs, dq_obs):
        """(next memory, command [q; dq]) for this step's puck estimate and measured joints."""
        m = memory.copy()
        if m.restart:
            self._set_command(m, q_obs, dq_obs)
            m.restart = False
        m.estimate = np.asarray(estimate, float).copy()
        count_puck(m, m.estimate, self.c)
        for _ in range(self.c.max_rounds):
            self.update_tactic(m)
            if self.ready(m):
                self.apply(m)
            if len(m.buffer) > 0:
                break
        else:
            m.fallbacks += 1
            m.buffer = np.stack([m.q_cmd, np.zeros(self.n)])[None]
        q, dq = m.buffer[0]
        m.buffer = m.buffer[1:]
        self._set_command(m, q, dq)
        return m, np.concatenate([m.q_cmd, m.dq_cmd])


class BaselineTactics(LeafSystem):
    """The challenge baseline's decision and motion layer as one system: TacticMachine on the
    puck estimate and the measured joints, its memory (TacticMemory) in abstract state.

    The tactic, its plan and the anchored QP share one step because a failed plan feeds back
    into the tactic within the step (a slower smash, a longer plan); each part is a pure unit
    (the trigger functions, the targets, BezierPlan, AnchoredQp) tested on its own.

    Outputs are computed from the stored memory and the current inputs (so an agent reading
    them between two simulator steps gets this step's command); the periodic update stores the
    next memory.

    Where SPEC section 10 is silent, this follows what the design implies:

    - after a reset the agent starts in READY (``start_tactic``): INIT's lift of 0.2 m would
      break the ee height constraint in every task episode, and the evaluated baseline shows no
      such penalty; INIT stays available;
    - the hitting-posture search has a fixed iteration budget instead of a 5 ms clock, so runs
      are deterministic;
    - a step whose tactic loop yields no command within ``max_rounds`` rounds (every plan
      infeasible) holds the last command at rest, counted in ``TacticMemory.fallbacks``;
    - a plan that ends within one step is still turned into a command (a spline through one
      point), and a replan asked for at or after a plan's end replays that plan's last segment,
      as the design's replan rule implies.


    .. pydrake_system::

        name: BaselineTactics
        input_ports:
        - puck_estimate
        - observation
        output_ports:
        - command
        - tactic
        - prediction
    """

    def __init__(
        self,
        kind: str,
        control_period: float,
        config: BaselineConfig = BaselineConfig(),
        qp: AnchoredQpConfig = AnchoredQpConfig(),
        tracker: TrackerModel | None = None,
        table: TableGeometry = TableGeometry(),
        name: str = "baseline_tactics",
    ):
        super().__init__()
        self.set_name(name)
        self.machine = TacticMachine(kind, control_period, config, qp, tracker, table)
        n = self.machine.n
        self._n = n
        self._estimate_port = self.DeclareVectorInputPort("puck_estimate", 6)
        self._obs_port = self.DeclareVectorInputPort("observation", 6 + 2 * n)
        self._index = self.DeclareAbstractState(AbstractValue.Make(self.machine.initial_memory()))
        self.DeclarePeriodicUnrestrictedUpdateEvent(control_period, 0.0, self._Update)
        self._next = declare_value_cache(
            self, "next", (self.machine.initial_memory(), np.zeros(2 * n)), self._next_value
        )
        self.DeclareVectorOutputPort("command", 2 * n, self._CalcCommand, prerequisites_of_calc=untimed(self))
        self.DeclareVectorOutputPort("tactic", 1, self._CalcTactic, prerequisites_of_calc=untimed(self))
        # [x, y, time]: the predicted puck the tactic plans on, and how far ahead it is.
        self.DeclareVectorOutputPort("prediction", 3, self._CalcPrediction, prerequisites_of_calc=untimed(self))

    @property
    def config(self) -> BaselineConfig:
        return self.machine.c

    def Reset(self, context) -> None:
        context.get_mutable_abstract_state(self._index).set_value(self.machine.initial_memory())

    def memory(self, context) -> TacticMemory:
        return context.get_abstract_state(self._index).get_value()

    def tactic(self, context) -> Tactic:
        return self.memory(context).tactic

    def _next_value(self, context):
        observation = self._obs_port.Eval(context)
        n = self._n
        return self.machine.step(
            self.memory(context),
            self._estimate_port.Eval(context),
            observation[6 : 6 + n],
            observation[6 + n : 6 + 2 * n],
        )

    def _Update(self, context, state):
        state.get_mutable_abstract_state(self._index).set_value(self._next.Eval(context)[0])

    def _CalcCommand(self, context, output: BasicVector):
        output.SetFromVector(self._next.Eval(context)[1])

    def _CalcTactic(self, context, output: BasicVector):
        output.SetFromVector([float(self._next.Eval(context)[0].tactic)])

    def _CalcPrediction(self, context, output: BasicVector):
        m = self._next.Eval(context)[0]
        output.SetFromVector([m.predicted[0], m.predicted[1], m.predicted_time])
