"""HitSkill: RL3 Polimi's polar ee controller that drives the mallet through the puck at the goal."""

import dataclasses
import math

import numpy as np
from pydrake.systems.framework import BasicVector

from .policy_skill import slide_for
from .puck_impacts import PUCK_MASS, ImpactLaw
from .robot_frame import BASE_X
from .shot_selection import DIRECT, ShotConfig, choose_shot
from .skill import Skill
from .skill_controller import SkillController
from .table_geometry import TableGeometry
from .tickets import untimed

# Submitted theta of the reference team (SPEC section 11).
DEFAULT_HIT_THETA = (9.82e-3, 3.01e-2, 2.96e-4, 8.82e-5)
ADJUST, ACCELERATE, FINAL, WAIT, STRIKE = 0, 1, 2, 3, 4


@dataclasses.dataclass(frozen=True)
class HitConfig:
    """The hit law's parameters. PGPE tunes ``theta`` and any float fields its run names
    (``PgpeConfig.parameters``); the rest are fixed rules.

    Units: the law is written for the reference's 1 kHz simulation tick: ``t`` counts the ticks
    of the current phase and ``dt`` is the tick (``tick`` s), so ``t * dt`` is the phase time in
    seconds, and dbeta and ds are per tick. The skill integrates the law over the ticks of each
    control step. Angles are degrees, distances metres. The runs behind the fixed rules are in
    docs/experiments.md ("systems/hit_skill.py").
    """

    theta: tuple = DEFAULT_HIT_THETA
    tick: float = 0.001  # [s]
    goal: tuple = (BASE_X + 0.974, 0.0)  # aim point in R: the middle of the opponent's goal line
    aligned_deg: float = 2.5  # adjustment ends at a correction this small
    # [m] while adjusting, the ee circles at least this far off the puck; the strike then has this
    # run to the contact point. The run straightens the strike: the ee leaves the circle moving
    # sideways, and the DiffIK's acceleration cap (shared by turning and speeding up) needs the
    # run to turn it onto the line before the contact; a longer run costs reach.
    circle_clearance: float = 0.06
    # [m] With a number, the circle (and so the strike's run) is as far off the puck as the ee box
    # leaves room behind it along the aim, up to this, and never less than circle_clearance: the
    # DiffIK's acceleration cap sets the ee speed a run reaches (v = sqrt(2 a d)), and the 6 cm
    # clearance left a strike short of its speed. None: the fixed clearance. ``run_box_margin`` [m] keeps the circle off the box faces.
    max_run: float | None = 0.15
    run_box_margin: float = 0.01
    follow_through: float = 0.25  # [m] the aim point runs at most this far past the puck centre
    final_steps: int = 5  # follow-through steps after contact, then done
    # After the follow-through the ee is held where it is until it is slower than ``brake_speed``
    # [m/s] (at most ``brake_max_steps`` control steps; None: done at once). A strike near the
    # reach leaves the arm stretched and moving out, and the home skill, taking over from there,
    # swung the ee sideways and up through the ee height limit.
    brake_speed: float | None = 0.2
    brake_max_steps: int = 15
    # A moving puck is aimed at where it will be when the mallet arrives: the distance to it over
    # ``lead_speed`` [m/s], at most ``max_lead`` [s], along its damped straight path.
    lead_speed: float = 1.0
    max_lead: float = 0.5
    puck_damping_rate: float = 0.5  # [1/s] the free slide's decay (SPEC section 2)
    # The strike's friction: with a sticking contact (the iiwa's mallet, mu = 1) the puck leaves
    # the mallet turned from the contact normal toward the mallet's motion (a solid disc takes a
    # third of the tangential relative velocity). The aim solves for the normal that sends the
    # puck at the goal (``HitSkill.strike_normal``), with the mallet's restitution.
    mallet_restitution: float = 0.45
    # A moving puck (faster than ``meet_min_speed``) is met, not chased: the mallet waits
    # ``strike_run`` behind the contact point at the puck's predicted place at a meeting time
    # (damped slide, side rims by the skill's ``impact_law``) and strikes ``strike_lead`` before
    # it. The meeting time is one of ``meet_times`` at which the puck is still on our half, no nearer our end than
    # ``meet_line_x``, and the wait point lies within reach in time (at ``reposition_speed``,
    # with ``meet_slack`` to spare): of those, the one with the puck nearest
    # ``meet_preferred_x``; it is then counted down. The contact normal is solved for the puck's
    # own velocity at the meeting, so that the puck leaves for the goal (the mallet at
    # ``strike_speed``, the hit by the skill's ``impact_law`` and mallet friction).
    meet: bool = True
    meet_min_speed: float = 0.1  # [m/s]
    meet_times: tuple = tuple(round(0.3 + 0.1 * i, 1) for i in range(18))  # [s] 0.3 ... 2.0
    meet_line_x: float = 0.68  # [m, R] the puck centre's least x at the meeting
    meet_max_x: float = BASE_X - 0.10  # [m, R] and its greatest (our half)
    strike_run: float = 0.10  # [m]
    strike_lead: float = 0.2  # [s]
    # A puck coming at the mallet along the strike (its velocity against the normal at the
    # meeting faster than ``meet_min_speed``) brings its own speed to the contact: the mallet
    # waits ``head_on_strike_run`` behind the contact point and strikes ``head_on_strike_lead``
    # before the meeting (None: as any other). Such pucks are then met as deep as ``meet_line_x``
    # instead of running into the circling mallet at our end, where their shots stopped short.
    # The short run, with the line and ``meet_reach_x`` near the ee box's end, leaves a wait point
    # for a puck that starts near our end and slides at us; with a longer one the mallet found
    # none and circled the puck into our end.
    head_on_strike_run: float | None = 0.04  # [m]
    head_on_strike_lead: float = 0.12  # [s]
    # (run [m], lead [s]) of a head-on strike whose wait point, ``head_on_strike_run`` behind
    # the contact, lies nearer our end than ``meet_reach_x`` (None: no meeting then). A long
    # head-on run finds no wait point for a puck sliding at our end; a short one still does.
    head_on_fallback: tuple | None = None
    # [m/s] the mallet's assumed speed at contact, for the aim: with the skills' DiffIK speed
    # headroom (SKILLS_DIFF_IK) the mallet arrives faster than 1 m/s
    strike_speed: float = 1.3
    meet_reach_x: float = 0.59  # [m, R] the wait point lies no nearer our end than this
    reposition_speed: float = 0.8  # [m/s]
    meet_slack: float = 0.1  # [s]
    meet_max_lateral: float = 0.15  # [m/s] the puck's speed across the line to the goal, at most
    # [m, R] of the feasible meetings, the one whose puck x lies nearest this is taken (None: the
    # first). A puck sliding toward our end is then met near the middle of our half, where the
    # arm strikes best, rather than far out.
    meet_preferred_x: float | None = 0.95
    # The strike runs from where the ee is through the contact point, re-aimed each step, and the
    # contact normal is solved for a mallet coming along that line (``meet_plan(..., ee=)``);
    # False: along the planned normal from the wait point. The ee is rarely exactly at the wait
    # point, and re-aiming from where it is keeps the contact where the aim needs it.
    strike_through_contact: bool = True
    # A contact while the mallet still circles or waits (the puck ran into it) starts the
    # follow-through only with this on; off, the skill plans on from the puck's new motion, which
    # did a little better.
    unplanned_follow_through: bool = False
    # A puck slower than ``min_adjust_speed`` [m/s] is struck no earlier than ``min_adjust_steps``
    # control steps into the adjustment: the filter's estimate of its place has more samples. A
    # longer wait is worse: the mallet, circling close for longer, starts its strike with a
    # shorter run.
    min_adjust_speed: float = 0.2
    min_adjust_steps: int = 40
    # A puck nearer a long rim than ``wall_wait_y`` [m, its centre's |y|] is not struck while it
    # drifts off the rim faster than ``wall_wait_speed`` [m/s] (the polar law keeps adjusting, up
    # to ``adjust_timeout_steps``), and no meeting is planned there: the contact point behind
    # such a puck on the line to the goal lies past the ee box, and the strike, clipped, lands
    # off-centre and seldom scores. The default, past the rim line (0.4874), never waits (the
    # reference's law); PGPE tunes it (the shipped tuning, models/theta/iiwa/hit.json).
    wall_wait_y: float = 0.5
    wall_wait_speed: float = 0.02
    # The strike aims its target follow_through past the puck from its first step, so the DiffIK
    # drives the ee at its speed and acceleration caps over the run-up (False: the polar law's ds ramp).
    strike_burst: bool = False
    # [m/s] per robot kind, the ee speed the DiffIK may command while this skill drives the arm
    # (output ``max_ee_speed``; absent: the layer's own cap). Held to a speed the arm reaches
    # wherever it strikes, the mallet meets the puck as the aim assumes, and the shot goes where it
    # was aimed more often than at the arm's top speed.
    max_strike_speed: dict = dataclasses.field(default_factory=dict)
    # Shot selection (systems/shot_selection.py): with the opponent's ee seen (input
    # ``opponent_ee``), the strike aims the direct or one-rim bank shot that the opponent's mallet
    # covers least, chosen every ``shot_every`` steps while circling or waiting and kept through
    # the strike. Without it, or without an opponent, the aim is ``goal``.
    shot_selection: bool = True
    shots: ShotConfig = ShotConfig()
    shot_every: int = 5
    # Strike timing (input ``opponent_forecast``, the OpponentForecast's): a puck at rest is not
    # struck while the forecast puts the opponent's mallet on the shot's path when the puck
    # passes (within ``timing_margin`` of touching it) and a strike up to ``timing_max_wait``
    # [s] later would pass it; a moving puck is met at the feasible meeting time whose shot
    # passes (of those, the one nearest ``meet_preferred_x``). The shot is taken to leave
    # ``timing_strike_time`` [s] after the strike starts (at the meeting when met) at
    # ``timing_shot_speed`` [m/s], decaying as the free slide. The adjustment's timeout still
    # bounds the wait. Off: the strike goes as soon as the mallet is aligned.
    strike_timing: bool = False
    timing_shot_speed: float = 1.6
    timing_strike_time: float = 0.2
    timing_max_wait: float = 0.8
    timing_margin: float = 0.02
    adjust_timeout_steps: int = 75  # [control steps]  # adjustment longer than this: accelerate anyway
    accelerate_timeout_steps: int = 75  # no contact within this: give up (done)

    def __post_init__(self):
        if len(self.theta) != 4 or not all(math.isfinite(v) for v in self.theta):
            raise ValueError(f"hit theta must be 4 finite numbers, got {self.theta!r}")
        if not isinstance(self.shots, ShotConfig) or not (isinstance(self.shot_every, int) and self.shot_every >= 1):
            raise ValueError(
                f"hit shots must be a ShotConfig and shot_every an integer >= 1, "
                f"got {self.shots!r}, {self.shot_every!r}"
            )
        if (
            self.final_steps < 0
            or self.min_adjust_steps < 0
            or self.brake_max_steps < 0
            or self.adjust_timeout_steps < 1
            or self.accelerate_timeout_steps < 1
        ):
            raise ValueError(
                "hit step counts must be non-negative (final_steps, min_adjust_steps, brake_max_steps) "
                "or positive (the timeouts)"
            )
        positive = (
            "strike_lead",
            "head_on_strike_lead",
            "strike_speed",
            "reposition_speed",
            "wall_wait_y",
            "timing_shot_speed",
        )
        non_negative = (
            "run_box_margin",
            "meet_min_speed",
            "strike_run",
            "meet_slack",
            "meet_max_lateral",
            "min_adjust_speed",
            "wall_wait_speed",
            "timing_strike_time",
            "timing_max_wait",
            "timing_margin",
        )
        for name in ("head_on_strike_run", "brake_speed", "max_run"):
            if getattr(self, name) is not None:
                non_negative += (name,)
        for name in positive + non_negative:
            value = getattr(self, name)
            if not (math.isfinite(value) and (value > 0 if name in positive else value >= 0)):
                raise ValueError(
                    f"hit {name} must be finite and {'> 0' if name in positive else '>= 0'}, got {value!r}"
                )
        if not (self.meet_times and all(math.isfinite(t) and t > self.strike_lead for t in self.meet_times)):
            raise ValueError(
                f"hit meet_times must be a non-empty list of times after strike_lead "
                f"({self.strike_lead} s), got {self.meet_times!r}"
            )
        speeds = self.max_strike_speed
        if not (
            isinstance(speeds, dict)
            and all(
                isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v) and v > 0
                for v in speeds.values()
            )
        ):
            raise ValueError(f"hit max_strike_speed must map robot kinds to speeds > 0 [m/s], got {speeds!r}")
        fallback = self.head_on_fallback
        if fallback is not None and not (
            isinstance(fallback, tuple)
            and len(fallback) == 2
            and all(isinstance(v, (int, float)) and math.isfinite(v) for v in fallback)
            and fallback[0] >= 0.0
            and fallback[1] > 0.0
        ):
            raise ValueError(f"hit head_on_fallback must be None or (run >= 0 [m], lead > 0 [s]), got {fallback!r}")
        if not self.meet_line_x < self.meet_max_x:
            raise ValueError(f"hit meet_line_x ({self.meet_line_x}) must lie below meet_max_x ({self.meet_max_x})")


# [m] nearer than this to the point it aims at, the ee's direction to it is frozen (ill-defined)
AIM_FREEZE_DISTANCE = 0.03


def aim_direction(point, ee, fallback) -> np.ndarray:
    """The unit direction from ``ee`` to ``point``, or ``fallback`` within AIM_FREEZE_DISTANCE."""
    w = np.asarray(point) - np.asarray(ee)
    distance = np.linalg.norm(w)
    return w / distance if distance > AIM_FREEZE_DISTANCE else fallback


def wrap_degrees(angle: float) -> float:
    """An angle in degrees mapped to [0, 360)."""
    return angle % 360.0


class HitSkill(SkillController):
    """Outputs ``ee_target`` (x, y in R) that circles behind the puck and then strikes it at the goal.

    The target is a point in polar coordinates (r, phi) around the (filtered) puck. Each control
    step starts from the ee's own angle phi (and, while adjusting, its distance r). beta is the angle from puck->goal to puck->point, and correction = |180 - beta|: zero when the
    point is right behind the puck on the line to the goal. Each tick (SPEC section 11):

    - adjustment: phi turns toward the alignment by dbeta = (theta0 + theta1 t dt) correction and r
      shrinks by ds = theta2 (never closer than the contact distance plus ``circle_clearance``),
      until correction <= ``aligned_deg`` (for a puck slower than ``min_adjust_speed``, and no
      earlier than ``min_adjust_steps`` into the adjustment);
    - acceleration: ds <- ds + theta3 dt t / (r_puck + r_mallet), r <- r - ds, and the point lies at
      distance r - (r_puck + r_mallet) before the contact point C (the mallet centre touching the
      puck on the line to the goal) on the line from the ee through C: dbeta = correction / 2 per
      tick turns the aim onto that line within a step. The point runs through C up to
      ``follow_through`` past the puck;
    - final: from a contact while accelerating or striking on (``unplanned_follow_through``: any
      contact), the target stays ``follow_through`` past the puck along the strike
      direction for ``final_steps`` (the follow-through); then the ee is held where it is until it
      is slower than ``brake_speed`` (at most ``brake_max_steps``), and ``done``.

    The contact point is set by ``strike_normal``: with the iiwa's sticking mallet the puck leaves
    turned toward the mallet's motion, so the normal is turned the other way to send it at the goal.

    A moving puck is met instead, where a meeting can be planned (``HitConfig.meet``; see
    ``meet_plan``): wait (phase WAIT) behind the contact point at the puck's predicted place,
    then strike (phase STRIKE) from where the ee is through the contact point, re-aimed each
    step, and follow through as above. A puck coming at the mallet along the strike is waited
    for nearer the contact point and struck later (``strike_profile``): it brings its own speed.
    The plan is checked again every step; when it fails, the polar law takes over from where the
    ee is. Of the SPEC hit starts (puck up to 0.5 m/s), the skill scores more meeting moving pucks
    than chasing them.

    ``done`` also when the acceleration or the strike times out, or the puck leaves our half
    without a hit. r_puck + r_mallet normalises the acceleration term (the reference gives "r + r_mallet").

    Input ``opponent_ee`` (optional): the opponent's ee in R, for the shot selection;
    ``opponent_forecast`` (optional): the OpponentForecast's, for the strike timing. Outputs
    ``shot`` ([shot index, aim x, aim y, margin]), ``strike_direction`` and ``strike_point`` (for
    the DiffIK's posture pull) and ``max_ee_speed`` (the DiffIK's ee speed cap while active, NaN
    otherwise; HitConfig.max_strike_speed).

    .. pydrake_system::

        name: HitSkill
        input_ports:
        - agent_state
        - active_skill
        - opponent_ee (optional)
        - opponent_forecast (optional)
        output_ports:
        - ee_target
        - done
        - shot
        - strike_direction
        - strike_point
        - max_ee_speed
    """

    def __init__(
        self,
        num_joints: int,
        mallet_radius: float,
        control_period: float,
        config: HitConfig = HitConfig(),
        table: TableGeometry = TableGeometry(),
        name: str = "hit_skill",
        *,
        mallet_friction: float = 0.0,
        impact_law: ImpactLaw = ImpactLaw(),
        forecast_horizon: int = 100,
        kind: str | None = None,
    ):
        """``kind``: the robot's, for ``HitConfig.max_strike_speed`` (None: no cap)."""
        # memory: [phase, r (WAIT / STRIKE: time to the meeting), phi, ds, ticks in phase, target_x, target_y,
        #          shot, shot margin, aim_x, aim_y]
        super().__init__(
            Skill.HIT,
            num_joints=num_joints,
            output_name="ee_target",
            output_size=2,
            memory_size=11,
            control_period=control_period,
            name=name,
        )
        # The opponent's ee (x, y, z in R; NaN: none seen). Left unconnected: no opponent.
        self._opponent_port = self.DeclareVectorInputPort("opponent_ee", 3)
        # The OpponentForecast's (x then y at 1 ... forecast_horizon steps ahead; NaN or
        # unconnected: none), for the strike timing.
        self._forecast_port = self.DeclareVectorInputPort("opponent_forecast", 2 * forecast_horizon)
        self._forecast = None
        self.DeclareVectorOutputPort("shot", 4, self._CalcShot, prerequisites_of_calc=untimed(self))
        # Unit (x, y) from the puck to the aim while circling, waiting or striking; zero otherwise
        # (the DiffIkConstraintLayer's posture pull).
        self.DeclareVectorOutputPort("strike_direction", 2, self._CalcDirection, prerequisites_of_calc=untimed(self))
        # The mallet centre at contact on that line, behind the puck where the mallet will reach
        # it (``predicted_puck``); NaN otherwise (the layer's hitting posture is solved there).
        self.DeclareVectorOutputPort("strike_point", 2, self._CalcPoint, prerequisites_of_calc=untimed(self))
        # The DiffIK's ee speed cap while this skill is active (NaN otherwise, or without one).
        self._speed_cap = float(config.max_strike_speed.get(kind, math.nan)) if kind is not None else math.nan
        self.DeclareVectorOutputPort("max_ee_speed", 1, self._CalcSpeedCap, prerequisites_of_calc=untimed(self))
        self._opponent = np.full(3, np.nan)
        self._aim = np.asarray(config.goal, float)
        self._law = impact_law
        self.config = config
        self._contact = table.puck_radius + mallet_radius
        self._table = table
        self._goal = np.asarray(config.goal, float)
        # the box the ee centre keeps to (the DiffIK's: the mallet inside the rims), less the margin
        self._box_x_min = BASE_X - table.half_length + mallet_radius + config.run_box_margin
        self._box_y_max = table.half_width - mallet_radius - config.run_box_margin
        if not (math.isfinite(mallet_friction) and mallet_friction >= 0):
            raise ValueError(f"mallet_friction must be finite and >= 0, got {mallet_friction!r}")
        self._friction = mallet_friction

    def start(self, s):
        d = self.view.ee(s) - self.view.puck(s)
        e = self.view.ee(s)
        return np.array(
            [
                ADJUST,
                math.hypot(d[0], d[1]),
                math.atan2(d[1], d[0]),
                0.0,
                0.0,
                e[0],
                e[1],
                DIRECT,
                math.inf,
                *self.config.goal,
            ]
        )

    def idle_output(self, s):
        return self.view.ee(s).copy()

    def predicted_puck(self, s) -> np.ndarray:
        """Where the puck will be when the mallet gets there (its current place when at rest)."""
        c = self.config
        puck, v = self.view.puck(s), self.view.puck_velocity(s)
        lead = min(np.linalg.norm(self.view.ee(s) - puck) / c.lead_speed, c.max_lead)
        k = c.puck_damping_rate
        return puck + v * ((1.0 - math.exp(-k * lead)) / k if k > 0 else lead)

    def clearance(self, puck) -> float:
        """How far off the puck [m, beyond the contact distance] the ee circles: ``max_run``
        where the box leaves that much room behind the puck along the aim, less where it does not,
        and never below ``circle_clearance`` (see HitConfig.max_run)."""
        c = self.config
        if c.max_run is None:
            return c.circle_clearance
        g = self._aim - puck
        norm = np.linalg.norm(g)
        if norm < 1e-9:
            return c.circle_clearance
        back = -g / norm
        room = math.inf
        if back[0] < -1e-9:
            room = min(room, (self._box_x_min - puck[0]) / back[0])
        if abs(back[1]) > 1e-9:
            room = min(room, (math.copysign(self._box_y_max, back[1]) - puck[1]) / back[1])
        return float(np.clip(room - self._contact, c.circle_clearance, max(c.max_run, c.circle_clearance)))

    def correction(self, puck, phi: float):
        """(correction in degrees, direction of phi that reduces it)."""
        g = self._aim - puck
        beta = wrap_degrees(math.degrees(phi - math.atan2(g[1], g[0])))
        return abs(180.0 - beta), (1.0 if beta < 180.0 else -1.0)

    def _next(self, context):
        port = self._opponent_port
        self._opponent = port.Eval(context) if port.HasValue(context) else np.full(3, np.nan)
        forecast = self._forecast_port
        self._forecast = forecast.Eval(context) if self.config.strike_timing and forecast.HasValue(context) else None
        return super()._next(context)

    def shots_blocked(self, puck, departures):
        """(blocked, known) for shots from ``puck`` at the aim leaving at each of ``departures``
        [s from now] (HitConfig.strike_timing): whether the forecast opponent mallet meets the
        puck on its way over the opponent's half, and whether the forecast lasts until the puck
        reaches the goal line. None without a forecast. The puck leaves at ``timing_shot_speed``
        and slides freely; the opponent's mallet is taken to be as large as ours."""
        f = self._forecast
        if f is None or not np.all(np.isfinite(f)):
            return None
        c, T = self.config, self.control_period
        u = self._aim - puck
        norm = np.linalg.norm(u)
        if norm < 1e-9:
            return None
        u = u / norm
        H = len(f) // 2
        opponent = np.stack([f[:H], f[H:]], axis=1)
        tau = T * np.arange(1, H + 1)[None, :] - np.asarray(departures, float)[:, None]
        k = c.puck_damping_rate
        run = c.timing_shot_speed * ((1.0 - np.exp(-k * tau)) / k if k > 0 else tau)
        path = puck[None, None, :] + np.maximum(run, 0.0)[:, :, None] * u[None, None, :]
        on_their_half = (tau > 0) & (path[:, :, 0] > BASE_X) & (path[:, :, 0] < self._goal[0])
        gap = np.linalg.norm(path - opponent[None, :, :], axis=2)
        blocked = np.any(on_their_half & (gap < self._contact + c.timing_margin), axis=1)
        return blocked, path[:, -1, 0] >= self._goal[0]

    def opponent_in_the_way(self, puck) -> bool:
        """Whether to hold a strike at a puck at rest at ``puck``: the shot of a strike now is
        blocked, and that of a strike some later step within ``timing_max_wait`` is known to pass."""
        c = self.config
        delays = np.arange(0.0, c.timing_max_wait + 1e-9, self.control_period)
        result = self.shots_blocked(puck, delays + c.timing_strike_time)
        if result is None:
            return False
        blocked, known = result
        return bool(blocked[0] and np.any(~blocked[1:] & known[1:]))

    def _CalcShot(self, context, output: BasicVector):
        """[shot (an index into shot_selection.SHOTS), aim x, aim y, margin [s]] of the current strike."""
        memory = self._next_cache.Eval(context)[2 : 2 + 11]
        output.SetFromVector([memory[7], memory[9], memory[10], memory[8]])

    def _aim_line(self, context, puck_of):
        """(puck, w, |w|): the puck's place ``puck_of(agent state)`` and the vector w from it to the
        aim, while circling, waiting or striking with w not zero; None otherwise."""
        x = self._next_cache.Eval(context)
        if not (x[0] > 0.5 and x[2] != FINAL):
            return None
        puck = puck_of(self._state_port.Eval(context))
        w = x[2 + 9 : 2 + 11] - puck
        norm = np.linalg.norm(w)
        return (puck, w, norm) if norm > 1e-9 else None

    def _CalcSpeedCap(self, context, output: BasicVector):
        active = math.isfinite(self._speed_cap) and self._next_cache.Eval(context)[0] > 0.5
        output.SetAtIndex(0, self._speed_cap if active else math.nan)

    def _CalcDirection(self, context, output: BasicVector):
        line = self._aim_line(context, self.view.puck)
        output.SetFromVector(np.zeros(2) if line is None else line[1] / line[2])

    def _CalcPoint(self, context, output: BasicVector):
        line = self._aim_line(context, self.predicted_puck)
        if line is None:
            output.SetFromVector(np.full(2, np.nan))
            return
        puck, w, norm = line
        output.SetFromVector(puck - self._contact * w / norm)

    def act(self, memory, steps, s):
        c = self.config
        shot, margin, aim = memory[7], memory[8], memory[9:11]
        if (
            c.shot_selection
            and memory[0] in (ADJUST, WAIT)
            and steps % c.shot_every == 0
            and np.all(np.isfinite(self._opponent[:2]))
        ):
            choice = choose_shot(self.predicted_puck(s), self._opponent[:2], int(shot), c.shots, self._table, self._law)
            if choice is not None:
                shot, aim, margin = choice
                if shot == DIRECT:
                    aim = np.asarray(c.goal, float)
        self._aim = np.asarray(aim, float)
        memory, steps, target = self._act(memory[:7], steps, s)
        return np.concatenate([memory[:7], [shot, margin], self._aim]), steps, target

    def _act(self, memory, steps, s):
        c, T = self.config, self.control_period
        th0, th1, th2, th3 = c.theta
        phase, r, phi, ds, t = memory[0], memory[1], memory[2], memory[3], int(memory[4])
        puck = self.predicted_puck(s)
        if self.view.contact(s) and (phase in (ACCELERATE, STRIKE) or (c.unplanned_follow_through and phase != FINAL)):
            # Follow through: keep striking at the aim point past the puck (the flag is raised a
            # little before the touch, and the puck leaves about 5 ms after it).
            target = puck + c.follow_through * (puck - self.view.ee(s)) / max(
                np.linalg.norm(puck - self.view.ee(s)), 1e-9
            )
            memory = np.array([FINAL, r, phi, ds, 0, *target])
            phase, steps = FINAL, 0
        if phase == FINAL:
            if steps >= c.final_steps and c.brake_speed is not None:
                return memory, steps + 1, self.view.ee(s).copy()  # brake: hold the ee where it is
            return memory, steps + 1, memory[5:7].copy()
        if c.meet and phase in (ADJUST, WAIT, STRIKE):
            met = self.meet(memory, steps, s)
            if met is not None:
                return met
            phase = ADJUST  # no meeting to plan: circle the (predicted) puck
        # The law is applied to the ee where it is: the point that matters is the mallet's at contact.
        ee = self.view.ee(s)
        d = ee - puck
        if phase == ADJUST:
            r, phi = math.hypot(d[0], d[1]), math.atan2(d[1], d[0])
        start_phase = phase
        clearance = self.clearance(puck)
        # a slow puck is struck only once the filter has had min_adjust_steps more samples of it
        hold = bool(np.linalg.norm(self.view.puck_velocity(s)) < c.min_adjust_speed and steps + 1 < c.min_adjust_steps)
        hold = hold or self.leaving_wall(puck, s)  # let a puck at a long rim drift off it first
        if phase == ADJUST and not hold and self._forecast is not None:
            hold = self.opponent_in_the_way(puck)  # strike when the shot passes the opponent
        for _ in range(max(1, int(round(T / c.tick)))):
            if phase == ADJUST:
                correction, direction = self.correction(puck, phi)
                dbeta = min((th0 + th1 * t * c.tick) * correction, correction)
                phi += direction * math.radians(dbeta)
                r = max(r - th2, self._contact + clearance)
                if correction - dbeta <= c.aligned_deg and not hold:
                    phase, t, ds = ACCELERATE, -1, th2
            else:
                ds += th3 * c.tick * t / self._contact
                r = max(r - ds, -c.follow_through)
            t += 1
        if phase == ADJUST and steps + 1 >= c.adjust_timeout_steps:
            phase, t, ds = ACCELERATE, 0, th2
        steps = steps + 1 if phase == start_phase else 0
        if phase == ADJUST:
            target = puck + r * np.array([math.cos(phi), math.sin(phi)])
        else:
            # dbeta = correction / 2 per tick turns the aim onto the goal line within a control
            # step; its limit is the line from the ee through the contact point C behind the puck,
            # so that the mallet meets the puck there whatever its lateral offset. Inside 3 cm of C
            # the direction is frozen.
            approach = np.array([math.cos(phi), math.sin(phi)])
            contact_point = puck - self._contact * self.strike_normal(puck, ee, approach)
            w = contact_point - ee
            if np.linalg.norm(w) > AIM_FREEZE_DISTANCE:
                phi = math.atan2(w[1], w[0])
            run = self._contact + c.follow_through if c.strike_burst else self._contact - r
            target = contact_point + run * np.array([math.cos(phi), math.sin(phi)])
        return np.array([phase, r, phi, ds, t, *target]), steps, target

    def meet(self, memory, steps, s):
        """The meeting strike's (memory, steps, target), or None when there is none to plan.
        While waiting or striking, memory[1] holds the time left to the meeting."""
        c = self.config
        phase = memory[0]
        if phase == ADJUST:
            times = c.meet_times
        else:
            times = [memory[1] - self.control_period]
            if phase == WAIT and self._forecast is not None:
                replanned = self.retimed_meeting(s, times[0])
                if replanned is not None:
                    times = [replanned]
        ee = self.view.ee(s)
        best = None
        feasible = []
        for tau in times:
            meeting = self.meeting(s, tau, ee, check_reach=phase == ADJUST)
            if meeting is None:
                continue
            if phase == ADJUST:
                if self._forecast is not None:
                    feasible.append(meeting)
                    continue
                if c.meet_preferred_x is not None:
                    if best is None or abs(meeting[1][0] - c.meet_preferred_x) < abs(best[1][0] - c.meet_preferred_x):
                        best = meeting
                    continue
            best = meeting
            break
        if feasible:
            best = self.timed_meeting(feasible)
        if best is not None:
            tau, point, normal, wait_point, lead = best
            if phase == STRIKE or tau <= lead:
                new_phase = STRIKE
                if c.strike_through_contact:  # from where the ee is through the contact point, on past it
                    # the normal solved for the mallet coming along that line (feasibility is the same)
                    point, normal = self.meet_plan(s, tau, ee=ee)
                    contact_point = point - self._contact * normal
                    target = contact_point + (self._contact + c.follow_through) * aim_direction(
                        contact_point, ee, normal
                    )
                else:
                    target = point + normal * c.follow_through
            else:
                new_phase, target = WAIT, wait_point
            steps = steps + 1 if new_phase == phase else 0
            return np.array([new_phase, tau, *memory[2:5], *target]), steps, target
        if phase == STRIKE:  # the meeting is past: strike on at the last aim point
            return np.array([phase, memory[1] - self.control_period, *memory[2:7]]), steps + 1, memory[5:7].copy()
        return None

    def meeting(self, s, tau: float, ee, *, check_reach: bool):
        """(tau, the puck's place, the contact normal, the wait point, the strike's lead) of a
        meeting ``tau`` s from now, or None when none can be planned; with ``check_reach``, also
        None when the wait point lies outside the meeting region or the mallet, at
        ``reposition_speed`` from ``ee``, cannot be there ``meet_slack`` before the strike."""
        c = self.config
        plan = self._meet_plan(s, tau)
        if plan is None:
            return None
        point, normal, v_meet = plan
        run, lead = self.strike_profile(v_meet, normal, point)
        wait_point = point - normal * (self._contact + run)
        if check_reach:
            reachable = wait_point[0] >= c.meet_reach_x and abs(wait_point[1]) <= self._table.half_width - (
                self._contact - self._table.puck_radius
            )
            travel = np.linalg.norm(wait_point - ee) / c.reposition_speed
            if not reachable or travel + c.meet_slack > tau - lead:
                return None
        return tau, point, normal, wait_point, lead

    def retimed_meeting(self, s, tau: float):
        """While waiting (HitConfig.strike_timing): a later meeting time of ``meet_times`` whose
        shot the forecast opponent lets pass and whose wait point the mallet still reaches in
        time, when the shot of the meeting at ``tau`` is blocked; else None."""
        c = self.config
        plan = self._meet_plan(s, tau)
        if plan is None:
            return None
        result = self.shots_blocked(plan[0], [tau])
        if result is None or not result[0][0]:
            return None
        ee = self.view.ee(s)
        feasible = [self.meeting(s, later, ee, check_reach=True) for later in c.meet_times if later > tau]
        passing = [m for m in feasible if m is not None and self._passes(m)]
        return passing[0][0] if passing else None

    def _passes(self, meeting) -> bool:
        result = self.shots_blocked(meeting[1], [meeting[0]])
        return result is not None and not result[0][0] and bool(result[1][0])

    def timed_meeting(self, feasible):
        """Of the feasible meetings ((tau, point, normal, wait point, lead), in time order), the
        one nearest ``meet_preferred_x`` among those whose shot the forecast opponent lets pass
        (HitConfig.strike_timing; all of them when none is known to pass)."""
        c = self.config
        candidates = [m for m in feasible if self._passes(m)] or feasible
        if c.meet_preferred_x is None:
            return candidates[0]
        return min(candidates, key=lambda m: abs(m[1][0] - c.meet_preferred_x))

    def strike_profile(self, v_meet, normal, point) -> tuple:
        """(run, lead) of a meeting strike at ``point``: the head-on one for a puck coming at the
        mallet along the normal faster than ``meet_min_speed`` (``head_on_fallback`` where its
        wait point would lie nearer our end than ``meet_reach_x``; the same rule while waiting
        and striking, so that a plan keeps its profile), else ``strike_run`` and ``strike_lead``."""
        c = self.config
        if c.head_on_strike_run is not None and float(v_meet @ normal) < -c.meet_min_speed:
            if c.head_on_fallback is not None and (
                point[0] - normal[0] * (self._contact + c.head_on_strike_run) < c.meet_reach_x
            ):
                return c.head_on_fallback
            return c.head_on_strike_run, c.head_on_strike_lead
        return c.strike_run, c.strike_lead

    def leaving_wall(self, puck, s) -> bool:
        """Whether ``puck`` (a place) lies beyond ``wall_wait_y`` and the puck moves off its rim."""
        c = self.config
        if abs(puck[1]) <= c.wall_wait_y:
            return False
        vy = float(self.view.puck_velocity(s)[1])
        return -math.copysign(1.0, puck[1]) * vy > c.wall_wait_speed

    def meet_plan(self, s, tau: float, ee=None):
        """(the puck's place, the contact normal) for a meeting ``tau`` s from now, or None
        when the puck is slow, moving across the strike, or off the meeting region then. It is
        checked again every step while the mallet waits or strikes, and a plan that fails is
        dropped: a plan kept through the estimate's noise scored fewer goals."""
        plan = self._meet_plan(s, tau, ee)
        return None if plan is None else plan[:2]

    def _meet_plan(self, s, tau: float, ee=None):
        """``meet_plan``'s (place, normal) and the puck's velocity at the meeting."""
        c, table = self.config, self._table
        puck, v = self.view.puck(s), self.view.puck_velocity(s)
        if math.hypot(v[0], v[1]) < c.meet_min_speed or tau <= 0.0:
            return None
        # The side rims bounce it by the scenario's law (their tangential loss slows x too).
        point, v_meet = slide_for(puck, v, tau, table, damping=c.puck_damping_rate, law=self._law)
        x, y = float(point[0]), float(point[1])
        if not c.meet_line_x <= x <= c.meet_max_x:
            return None
        if abs(y) > c.wall_wait_y:
            return None  # no strike from behind it there (HitConfig.wall_wait_y)
        g = self._aim - point
        g = g / max(np.linalg.norm(g), 1e-9)
        if abs(v_meet[1] * g[0] - v_meet[0] * g[1]) > c.meet_max_lateral:
            return None  # across the strike, the contact point would move with the timing error
        goal_angle = math.atan2(g[1], g[0])
        angle = goal_angle
        for _ in range(5):
            n = np.array([math.cos(angle), math.sin(angle)])
            d = n if ee is None else aim_direction(point - self._contact * n, ee, n)  # the mallet's direction
            # the law pushes along the normal as the puck's slide along the mallet turns it
            n = self._law.hit_normal(n, v_meet - c.strike_speed * d, self._contact)
            t = np.array([-n[1], n[0]])
            u_n, u_t = c.strike_speed * float(d @ n), c.strike_speed * float(d @ t)
            v_n, v_t = float(v_meet @ n), float(v_meet @ t)
            # The hit by the scenario's mallet law (a spinless puck, the mallet not turning).
            speed = math.hypot(v_n - u_n, v_t - u_t)
            J_n, J_t = self._law.mallet_impulse(v_n - u_n, v_t - u_t, speed, self._friction, table.puck_radius)
            out_n, out_t = v_n + J_n / PUCK_MASS, v_t + J_t / PUCK_MASS
            heading = math.atan2(n[1], n[0]) + math.atan2(out_t, out_n)
            angle -= math.remainder(heading - goal_angle, 2 * math.pi)
        return point, np.array([math.cos(angle), math.sin(angle)]), v_meet

    def strike_normal(self, puck, ee, approach) -> np.ndarray:
        """The contact normal (unit, from the mallet to the puck) that sends the puck at the goal.

        Without friction that is the direction to the goal. With a sticking contact the puck also
        takes a third of the contact's tangential relative velocity (capped by mu times the normal
        impulse), so the normal is turned against that: a few fixed-point steps on the outgoing
        heading's error, for a puck at rest and the mallet moving from ``ee`` to the contact point
        (``approach`` once within 3 cm of it). The puck's own velocity is left out: accounting for
        it (with the estimated or the ee's measured velocities) lowered the success on moving pucks.
        """
        g = self._aim - puck
        goal_dir = g / max(np.linalg.norm(g), 1e-9)
        c = self.config
        if self._friction == 0.0:
            return goal_dir
        goal_angle = math.atan2(goal_dir[1], goal_dir[0])
        n = goal_dir
        for _ in range(4):
            w = aim_direction(puck - self._contact * n, ee, approach)  # the mallet's direction
            # the law pushes along the normal as the puck's slide along the mallet turns it
            m = self._law.hit_normal(n, -c.strike_speed * w, self._contact)
            t = np.array([-m[1], m[0]])
            w_n, w_t = float(w @ m), float(w @ t)
            if w_n <= 0.0:
                break
            normal = (1.0 + c.mallet_restitution) * w_n
            tangential = min(max(w_t / 3.0, -self._friction * normal), self._friction * normal)
            error = math.atan2(tangential, normal)  # the outgoing heading, from the pushing normal
            heading_error = math.remainder(math.atan2(m[1], m[0]) + error - goal_angle, 2 * math.pi)
            angle = math.atan2(n[1], n[0]) - heading_error
            n = np.array([math.cos(angle), math.sin(angle)])
        return n

    def finished(self, memory, steps, s):
        phase = memory[0]
        if phase == FINAL:
            c = self.config
            if steps < c.final_steps:
                return False
            return bool(
                c.brake_speed is None
                or steps >= c.final_steps + c.brake_max_steps
                or np.linalg.norm(self.view.ee_velocity(s)) <= c.brake_speed
            )
        if phase in (ACCELERATE, STRIKE) and steps >= self.config.accelerate_timeout_steps:
            return True
        return bool(self.view.puck(s)[0] > BASE_X)  # the puck is on the opponent's half: nothing to hit
