"""PolicySkill: the shared shape of the joint-acceleration skills (home, defend, counter-attack).

Each hosts a trained policy (a PolicyNetwork on the scaled agent state) when one is given, and
otherwise runs its documented rule-based fallback. A policy file whose config has ``residual: r``
was trained as a residual: its output times r is added to the fallback's action (SAC then starts
from the fallback's behaviour instead of from scratch). Both produce an action in [-1, 1]^n for the
AtacomLayer (double integrator). The fallbacks think in joint accelerations and convert them with
``AtacomLayer.action_for``, the exact inverse of the layer's map away from the constraints.
"""

import dataclasses
import math

import numpy as np

from .atacom_layer import AtacomConfig, AtacomLayer
from .observation_builder import agent_state_bounds, scale_agent_state
from .policy_network import PolicyNetwork, artifact_error
from .puck_impacts import ImpactLaw
from .robot_frame import BASE_X
from .skill import Skill
from .skill_controller import SkillController
from .table_geometry import TableGeometry, fold_between_rims


def _clip(value: float, lo: float, hi: float) -> float:
    """np.clip of one float (min of max, as np.clip), without numpy's call overhead."""
    return min(max(value, lo), hi)


def residual_action(base, learned, scale: float) -> np.ndarray:
    """The action of a residual policy: the fallback's ``base`` plus ``scale`` times the learned
    output, clipped to the layer's action box [-1, 1]."""
    return np.clip(np.asarray(base, float) + scale * np.asarray(learned, float), -1.0, 1.0)


def residual_fade(q, q_home, fade: float) -> float:
    """The factor (0..1) on a residual policy's part that fades it out near q_home: 1 while some
    joint is ``fade`` rad or more from home, falling linearly to 0 at home; 1 when ``fade`` is 0.
    With it the fallback alone settles the arm at home, so the policy can shape the way there but
    cannot leave a steady offset (a small non-zero output at home would)."""
    if fade <= 0.0:
        return 1.0
    return float(min(1.0, np.max(np.abs(np.asarray(q, float) - q_home)) / fade))


@dataclasses.dataclass(frozen=True)
class TaskSpaceGains:
    """The fallbacks' ee PD (per axis) and the null-space pull toward q_home."""

    kp: float = 150.0  # [1/s^2]
    kd: float = 24.0  # [1/s]
    null_kp: float = 20.0
    null_kd: float = 9.0


class PolicySkill(SkillController):
    """Base: ``action`` from the policy if there is one, else from :meth:`fallback`.

    .. pydrake_system::

        name: PolicySkill
        input_ports:
        - agent_state
        - active_skill
        output_ports:
        - action
        - done
    """

    def __init__(
        self,
        skill: Skill,
        kind: str,
        control_period: float,
        *,
        policy: PolicyNetwork | None,
        atacom: AtacomConfig = AtacomConfig(),
        gains: TaskSpaceGains = TaskSpaceGains(),
        memory_size: int = 1,
        name: str,
    ):
        self._layer = AtacomLayer(kind, control_period, "double_integrator", atacom, name=f"{name}_atacom_map")
        k = self._layer.kinematics
        super().__init__(
            skill,
            num_joints=k.n,
            output_name="action",
            output_size=k.n,
            memory_size=memory_size,
            control_period=control_period,
            name=name,
        )
        self.kinematics = k
        self.gains = gains
        self._eye = np.eye(k.n)
        self._lower, self._upper = agent_state_bounds(k)
        if policy is not None and (policy.obs_dim, policy.act_dim) != (self.view.size, k.n):
            problem = (
                f"the policy maps {policy.obs_dim} -> {policy.act_dim} values, but the "
                f"{skill.name.lower()} skill has a state of {self.view.size} and {k.n} joints"
            )
            if policy.path is None:
                raise ValueError(f"{name}: {problem}")
            raise artifact_error(policy.path, problem, f"a {kind} policy of {self.view.size} -> {k.n}")
        self.policy = policy

    @property
    def uses_policy(self) -> bool:
        return self.policy is not None

    def idle_output(self, s):
        return np.zeros(self.view.n)

    @property
    def residual_scale(self) -> float:
        """0 for a policy that gives the whole action; r > 0 for a residual policy, whose output
        times r is added to the fallback's action (``config["residual"]`` of the policy file)."""
        return float(self.policy.config.get("residual", 0.0)) if self.policy is not None else 0.0

    @property
    def residual_fade(self) -> float:
        """[rad] a residual policy's part fades out within this of q_home (``config["residual_fade"]``
        of the policy file; 0: never)."""
        return float(self.policy.config.get("residual_fade", 0.0)) if self.policy is not None else 0.0

    def act(self, memory, steps, s):
        if self.policy is None:
            return self.fallback(memory, steps, s)
        learned = self.policy(scale_agent_state(s, self._lower, self._upper))
        r = self.residual_scale
        if r <= 0.0:
            return memory, steps + 1, learned
        memory, steps, base = self.fallback(memory, steps, s)
        r *= residual_fade(self.view.q(s), self.kinematics.spec.q_home, self.residual_fade)
        return memory, steps, residual_action(base, learned, r)

    def fallback(self, memory, steps, s):
        raise NotImplementedError

    def joint_action(self, s, u_desired) -> np.ndarray:
        return self._layer.action_for(self.view.q(s), self.view.dq(s), u_desired)

    def ee_action(self, s, ee_target_xy, ee_velocity_xy=(0.0, 0.0)) -> np.ndarray:
        """The action of the ee PD toward ``ee_target_xy`` moving at ``ee_velocity_xy`` (at the
        desired height, at rest vertically), with the null space pulled toward home."""
        k, g = self.kinematics, self.gains
        q, dq = self.view.q(s), self.view.dq(s)
        p, J, b, *_ = k.task_kinematics(q, dq)
        rows = 3 if k.n == 7 else 2
        target = np.array([ee_target_xy[0], ee_target_xy[1], k.spec.ee_height])[:rows]
        J, p, b = J[:rows], p[:rows], b[:rows]
        v_target = np.array([ee_velocity_xy[0], ee_velocity_xy[1], 0.0])[:rows]
        a_task = g.kp * (target - p) + g.kd * (v_target - J @ dq)
        J_pinv = np.linalg.pinv(J)
        null = self._eye - J_pinv @ J
        u = J_pinv @ (a_task - b) + null @ (g.null_kp * (k.spec.q_home - q) - g.null_kd * dq)
        return self.joint_action(s, u)


@dataclasses.dataclass(frozen=True)
class InterceptConfig:
    """The intercept fallback of defend and counter-attack (robot frame R, metres, seconds)."""

    line_x: float = 0.85  # [m, R] the mallet waits on this line
    max_y: float = 0.40  # and covers |y| up to this
    meet_time: float = 0.15  # [s] when the puck is this close in time, the mallet moves along x ...
    meet_speed: float = -0.35  # ... at this fraction of the puck's speed: negative backs off (a soft
    # catch: with e = 0.45 a mallet moving back at about 0.3 times the puck's speed stops it),
    # positive strikes
    meet_min_speed: float = 0.0  # [m/s] the strike's least speed
    # Catch along the puck's path: wait with the mallet centre on the path (not level with the
    # puck centre's crossing) and, in the meeting, move along the puck's velocity, so that the
    # contact normal lies along it and the tangential speed an angled puck keeps is small.
    along_path: bool = False
    # [1/s] the puck's speed decay (SPEC section 2: e^(-0.5 t)) for the along-path meeting's timing;
    # a straight-line time would start the meeting early and the mallet would give way too far
    damping: float = 0.5
    # Along the path, by the puck's speed: at or below ``slow_speed`` the line is ``slow_line_x``
    # and the meeting speed ``meet_speed``; at or above ``fast_speed`` they are ``line_x`` and
    # ``fast_meet_speed``; linear in between (0: the same as line_x / meet_speed). A slow puck is
    # stopped nearly dead, so it is met further out, away from the back of the success region; a
    # fast one needs the time to be met nearer the base, and the arm lags its meeting speed.
    slow_line_x: float = 0.0
    fast_meet_speed: float = 0.0
    slow_speed: float = 1.3  # [m/s]
    fast_speed: float = 1.8  # [m/s]

    def __post_init__(self):
        for name in ("line_x", "max_y", "meet_time", "meet_min_speed", "damping", "slow_line_x", "slow_speed"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value >= 0.0):
                raise ValueError(f"intercept {name} must be finite and >= 0, got {value!r}")
        for name in ("meet_speed", "fast_meet_speed"):
            if not math.isfinite(getattr(self, name)):
                raise ValueError(f"intercept {name} must be finite, got {getattr(self, name)!r}")
        if not (self.line_x > 0.0 and self.max_y > 0.0 and self.meet_time > 0.0):
            raise ValueError(
                f"intercept line_x, max_y and meet_time must be > 0, got "
                f"{self.line_x!r}, {self.max_y!r}, {self.meet_time!r}"
            )
        if not self.slow_speed < self.fast_speed:
            raise ValueError(f"intercept slow_speed ({self.slow_speed}) must lie below fast_speed ({self.fast_speed})")


def predict_crossing_y(puck, velocity, line_x: float, table: TableGeometry = TableGeometry()):
    """(y, time) where a puck moving at ``velocity`` crosses x = line_x, with the side rims unfolded.

    Damping is ignored (it only delays the crossing). None when the puck does not head for the line.
    """
    vx = velocity[0]
    if abs(vx) < 1e-6 or (line_x - puck[0]) / vx <= 0.0:
        return None
    t = (line_x - puck[0]) / vx
    y, _ = fold_between_rims(puck[1] + velocity[1] * t, table.half_width - table.puck_radius)
    return y, t


def intercept_target(view, s, config: InterceptConfig, mallet_radius: float, table: TableGeometry = TableGeometry()):
    """Where the intercepting mallet should be now and how fast it should move: ((x, y), (vx, vy)) in R.

    Before the meeting: on the line at the predicted crossing, at rest. Within ``meet_time`` of it:
    the same y, and along x the speed ``meet_speed`` times the puck's (at least
    ``meet_min_speed``), with the x target moving along (no pull back to the line).
    """
    puck, v = view.puck(s), view.puck_velocity(s)
    line = config.line_x
    if config.along_path:
        return _along_path_target(view, s, puck, v, config, mallet_radius, table)
    crossing = predict_crossing_y(puck, v, line + table.puck_radius + mallet_radius, table)
    if crossing is None or v[0] >= 0.0:
        y = _clip(float(puck[1]), -config.max_y, config.max_y)
        return np.array([line, y]), np.zeros(2)
    y, t = crossing
    y = _clip(float(y), -config.max_y, config.max_y)
    if t >= config.meet_time:
        return np.array([line, y]), np.zeros(2)
    speed = config.meet_speed * math.hypot(v[0], v[1])
    speed = math.copysign(max(abs(speed), config.meet_min_speed), speed)
    return np.array([view.ee(s)[0], y]), np.array([speed, 0.0])


def predict_path_to_line(
    puck,
    velocity,
    line_x: float,
    table: TableGeometry = TableGeometry(),
    *,
    damping: float = 0.5,
    law: ImpactLaw = ImpactLaw(),
    spin: float = 0.0,
    max_bounces: int = 4,
):
    """Where, when and how a puck reaches the line x = ``line_x``, bouncing off the side rims:
    ((x, y), time, velocity there), or None when it does not get there.

    Each rim bounce follows the world's impact law ``law`` (its speed-dependent e_n and the
    tangential impulse on the contact point's slip, with the puck's ``spin`` [rad/s]; the agent
    state carries no spin, hence 0 by default; the spin's slow decay is left out). The speed
    decays as e^(-``damping`` t), which leaves the path's shape alone: along the path the speed
    falls linearly with the distance (dv/ds = -c), so a leg of length L started at speed u takes
    -ln(1 - c L / u) / c, and the puck stops after u / c.
    """
    x, y = float(puck[0]), float(puck[1])
    vx, vy = float(velocity[0]), float(velocity[1])
    if vx >= 0.0 or x <= line_x:
        return None
    half = table.half_width - table.puck_radius
    y = min(max(y, -half), half)
    c, t = max(damping, 0.0), 0.0
    for _ in range(max_bounces + 1):
        u = math.hypot(vx, vy)
        tau_line = (line_x - x) / vx
        tau_rim = (half - y) / vy if vy > 1e-9 else ((-half - y) / vy if vy < -1e-9 else math.inf)
        tau = min(tau_line, tau_rim)
        length = u * tau
        if c * length >= u:  # it stops on the way
            return None
        t += tau if c == 0.0 else -math.log(1.0 - c * length / u) / c
        x, y = x + vx * tau, y + vy * tau
        scale = (u - c * length) / u
        vx, vy = vx * scale, vy * scale
        if tau_line <= tau_rim:
            return np.array([line_x, y]), t, np.array([vx, vy])
        vx, vy, spin = law.long_rim_bounce(vx, vy, spin, table.puck_radius)
    return None


def slide_for(
    puck,
    velocity,
    duration: float,
    table: TableGeometry = TableGeometry(),
    *,
    damping: float = 0.5,
    law: ImpactLaw = ImpactLaw(),
    spin: float = 0.0,
    max_bounces: int = 8,
):
    """Where a free puck is ``duration`` s on, and its velocity then: ((x, y), (vx, vy)).

    The velocity decays as e^(-``damping`` t) along straight legs (a leg covers
    (1 - e^(-c t)) / c times its start velocity); at a side rim (the centre at +-(half_width -
    puck_radius)) it bounces by ``law`` (``ImpactLaw.rim_bounce``, carrying the spin it leaves).
    Only the side rims: x is left unbounded (the callers limit it). Past ``max_bounces`` the
    path folds on elastically, as a puck that grazes the rim that often hardly moves across."""
    x, y = float(puck[0]), float(puck[1])
    vx, vy = float(velocity[0]), float(velocity[1])
    half = table.half_width - table.puck_radius
    y = min(max(y, -half), half)
    c, left = max(damping, 0.0), max(duration, 0.0)
    for _ in range(max_bounces):
        u_rim = (half - y) / vy if vy > 1e-9 else ((-half - y) / vy if vy < -1e-9 else math.inf)
        t_rim = math.inf if c * u_rim >= 1.0 else (u_rim if c == 0.0 else -math.log(1.0 - c * u_rim) / c)
        if t_rim >= left:
            break
        x, y = x + vx * u_rim, math.copysign(half, vy)
        decay = math.exp(-c * t_rim)
        vx, vy, spin = law.long_rim_bounce(decay * vx, decay * vy, spin, table.puck_radius)
        left -= t_rim
    travel = left if c == 0.0 else (1.0 - math.exp(-c * left)) / c
    y, reflections = fold_between_rims(y + vy * travel, half)
    decay = math.exp(-c * left)
    return np.array([x + vx * travel, y]), decay * np.array([vx, vy * (-1.0) ** reflections])


def _along_path_target(view, s, puck, v, config: InterceptConfig, mallet_radius: float, table: TableGeometry):
    """``intercept_target`` with the mallet on the puck's path: it waits where the path crosses
    the line and, within ``meet_time`` of the contact, moves at ``meet_speed`` times the puck's
    velocity there (negative: along with it), its target sliding along the path."""
    reach = table.puck_radius + mallet_radius
    fast = min(max((math.hypot(v[0], v[1]) - config.slow_speed) / (config.fast_speed - config.slow_speed), 0.0), 1.0)

    def by_speed(slow_value, fast_value):
        return slow_value + fast * (fast_value - slow_value)

    line = config.line_x if config.slow_line_x == 0.0 else by_speed(config.slow_line_x, config.line_x)
    meet_speed = (
        config.meet_speed if config.fast_meet_speed == 0.0 else by_speed(config.meet_speed, config.fast_meet_speed)
    )
    arrival = predict_path_to_line(puck, v, line, table, damping=config.damping) if v[0] < 0.0 else None
    if arrival is None:
        y = _clip(float(puck[1]), -config.max_y, config.max_y)
        return np.array([line, y]), np.zeros(2)
    point, t, v_line = arrival
    speed = float(np.linalg.norm(v_line))
    y_line = _clip(float(point[1]), -config.max_y, config.max_y)
    if t - reach / speed >= config.meet_time:  # the contact comes a reach before the line
        return np.array([line, y_line]), np.zeros(2)
    d = v_line / speed
    # The path near the line: through ``point`` along d; the target is the ee's foot on it.
    ee = view.ee(s)[:2]
    foot = point + d * float(np.dot(ee - point, d))
    foot[1] = _clip(float(foot[1]), -config.max_y, config.max_y)
    velocity = -meet_speed * speed * d  # meet_speed < 0: the mallet gives way along the path
    if config.meet_min_speed > 0.0 and np.linalg.norm(velocity) < config.meet_min_speed:
        velocity = math.copysign(config.meet_min_speed, -meet_speed) * d
    return foot, velocity


class InterceptSkill(PolicySkill):
    """Base of defend and counter-attack: the intercept fallback and SPEC section 11's done rule.

    Subclasses give a config with ``intercept`` (an InterceptConfig), ``done_speed`` and ``gains``
    (the fallback's TaskSpaceGains).

    .. pydrake_system::

        name: InterceptSkill
        input_ports:
        - agent_state
        - active_skill
        output_ports:
        - action
        - done
    """

    def __init__(self, skill: Skill, kind: str, control_period: float, config, *, policy, atacom, table, name):
        super().__init__(skill, kind, control_period, policy=policy, atacom=atacom, gains=config.gains, name=name)
        self.config = config
        self._table = table
        # A residual policy was trained on top of one fallback: its file names that fallback's
        # intercept (``config["intercept"]``), and the policy keeps it when the defaults move on.
        self.base_intercept = config.intercept
        pinned = policy.config.get("intercept") if policy is not None else None
        if pinned is not None:
            try:
                self.base_intercept = InterceptConfig(**pinned)
            except TypeError as error:
                raise ValueError(
                    f"{name}: the policy's intercept config {pinned!r} is not an InterceptConfig: {error}"
                ) from None

    def fallback(self, memory, steps, s):
        target, velocity = intercept_target(
            self.view, s, self.base_intercept, self.kinematics.spec.mallet_radius, self._table
        )
        return memory, steps + 1, self.ee_action(s, target, velocity)

    def finished(self, memory, steps, s):
        return fast_skill_done(s, self.view, self.config.done_speed, on_contact=self.config.done_on_contact)


def fast_skill_done(s, view, done_speed: float, *, on_contact: bool = True) -> bool:
    """SPEC section 11: defend and counter-attack end on a hit, when the puck moves away, or below
    a speed. ``on_contact``: the agent state's contact flag (the mallet within 2 cm of touching)
    counts as the hit; off, a hit counts once it shows in the puck's motion (away, or slow)."""
    v = view.puck_velocity(s)
    return bool(
        (on_contact and view.contact(s))
        or v[0] > 0.0
        or math.hypot(v[0], v[1]) < done_speed
        or view.puck(s)[0] > BASE_X
    )
