"""PuckImpacts: the analytic impact law of the puck against the rims, the goal posts and the mallets."""

import dataclasses
import math

import numpy as np
from pydrake.common.value import AbstractValue, Value
from pydrake.math import RigidTransform
from pydrake.multibody.math import SpatialVelocity
from pydrake.systems.framework import BasicVector, InputPortIndex, LeafSystem

from .table_geometry import TableGeometry

# Puck properties of SPEC section 2 (models/puck.sdf): the defaults of the law's helpers, for users
# (the filter, the skills) that have no plant; the world passes its plant's values.
PUCK_MASS = 0.010  # [kg]
PUCK_YAW_INERTIA = 5e-6  # [kg m^2]
PUCK_RADIUS = TableGeometry.puck_radius  # [m]


def _ramp(speed: float, slow: float, fast: float) -> float:
    """0 at or below ``slow``, 1 at or above ``fast``, linear in between."""
    if speed <= slow:
        return 0.0
    if speed >= fast:
        return 1.0
    return (speed - slow) / (fast - slow)


@dataclasses.dataclass(frozen=True)
class ImpactLaw:
    """Restitution and friction of the puck's impacts. Defaults: the challenge's world as measured
    side by side (SPEC section 2); the fit of the rim's parameters is docs/impact_law_fit.py."""

    rim_restitution: float = 0.7415
    """Normal restitution e_n of rim bounces at impact speeds up to ``rim_slow_speed``."""
    rim_restitution_drop: float = 0.021
    """e_n is this much lower from ``rim_fast_speed`` on, linear in the speed in between."""
    rim_slow_speed: float = 1.5
    """[m/s] (the puck's speed at the bounce, not its normal part: the drop measured at 3 m/s held at
    20-70 deg incidence, i.e. normal speeds of 1.0-2.8 m/s)."""
    rim_fast_speed: float = 3.0
    """[m/s]"""
    rim_tangential_ratio: float = 0.85
    """v_t' / v_t of a puck that meets a rim without spin. The rim's tangential impulse acts on the
    contact point's slip u = v_t - omega r and removes the same fraction of m u whatever the spin,
    so the spin changes both v_t' and omega' (omega' r = 0.30 v_t for a spinless puck)."""
    rim_friction: float = 1.0
    """Coulomb bound of the rim's tangential impulse (times the normal impulse). The measured
    bounces never reach it (the reference's rim friction is 10 000); 1.0 binds only at grazing
    incidence beyond about 85 deg."""
    mallet_restitution: float = 0.45
    """Restitution e of mallet hits (an infinitely heavy mallet) at relative speeds from
    ``mallet_fast_speed`` on."""
    mallet_restitution_drop: float = 0.06
    """e is this much lower up to ``mallet_slow_speed`` (a slow push: 1.32x the mallet's speed
    0.1 s on), linear in between."""
    mallet_slow_speed: float = 0.5
    """[m/s] relative speed of the puck's centre and the mallet's at the hit."""
    mallet_fast_speed: float = 1.0
    """[m/s]"""
    contact_time: float = 0.018
    """[s] How long the reference's soft mallet contact lasts. The law reads the mallet's velocity
    this much after first touch (v + a t: an accelerating strike gives more), and a puck that would
    meet the rim and the mallet within it is squeezed between them (it does not rebound)."""
    mallet_normal_drift: float = 0.35
    """The part of ``contact_time`` over which the puck's slide along the mallet turns the hit's
    normal: the soft contact pushes along the line of centres as it lies part-way through the
    contact, not as it lay at first touch. It matters for glancing hits (a defending mallet swept
    across a fast puck); 0 is the first touch's normal. Fitted on paired episodes against the
    reference (docs/impact_law.md)."""
    mallet_tangential_restitution: float = 1.0
    """Tangential restitution beta of mallet hits at relative speeds up to ``mallet_slow_speed``,
    falling linearly to 0 at ``mallet_fast_speed``: the tangential impulse reverses beta of the
    contact point's slip (0: it sticks, 1: the slip is returned), bounded by the mallet's friction.
    The reference's soft contact leaves more spin on a slow push than a sticking one; strikes from
    ``mallet_fast_speed`` on stick as before."""

    def validate(self, prefix: str = "") -> "ImpactLaw":
        """Raises ValueError naming the first bad field (``prefix`` + name); returns self."""
        for f in dataclasses.fields(self):
            value = getattr(self, f.name)
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value >= 0):
                raise ValueError(f"{prefix}{f.name}: must be a finite number >= 0, got {value!r}")
        for name in (
            "rim_restitution",
            "rim_tangential_ratio",
            "mallet_restitution",
            "mallet_tangential_restitution",
            "mallet_normal_drift",
        ):
            if getattr(self, name) > 1:
                raise ValueError(f"{prefix}{name}: must be in [0, 1], got {getattr(self, name)!r}")
        for drop, base in (
            ("rim_restitution_drop", "rim_restitution"),
            ("mallet_restitution_drop", "mallet_restitution"),
        ):
            if getattr(self, drop) > getattr(self, base):
                raise ValueError(
                    f"{prefix}{drop}: must not exceed {base} ({getattr(self, base)}), got {getattr(self, drop)!r}"
                )
        for slow, fast in (("rim_slow_speed", "rim_fast_speed"), ("mallet_slow_speed", "mallet_fast_speed")):
            if not getattr(self, slow) < getattr(self, fast):
                raise ValueError(
                    f"{prefix}{slow}: must be below {fast} ({getattr(self, fast)}), got {getattr(self, slow)!r}"
                )
        if self.contact_time > 0.1:
            raise ValueError(f"{prefix}contact_time: must be in [0, 0.1] s, got {self.contact_time!r}")
        return self

    def rim_e(self, speed: float) -> float:
        """e_n of a rim bounce at the puck's speed ``speed``."""
        return self.rim_restitution - self.rim_restitution_drop * _ramp(speed, self.rim_slow_speed, self.rim_fast_speed)

    def mallet_e(self, speed: float) -> float:
        """e of a mallet hit at the relative speed ``speed``."""
        return self.mallet_restitution - self.mallet_restitution_drop * (
            1.0 - _ramp(speed, self.mallet_slow_speed, self.mallet_fast_speed)
        )

    def mallet_beta(self, speed: float) -> float:
        """Tangential restitution of a mallet hit at the relative speed ``speed``."""
        return self.mallet_tangential_restitution * (1.0 - _ramp(speed, self.mallet_slow_speed, self.mallet_fast_speed))

    def hit_normal(self, n, rel, contact: float) -> np.ndarray:
        """The unit normal a mallet hit pushes the puck along: the first touch's ``n`` (from the
        mallet's centre to the puck's, ``contact`` apart) turned by the puck's slide along the
        mallet, its relative velocity ``rel``'s tangential part, over ``mallet_normal_drift`` of
        the contact time; the slide is capped at a puck radius (the turn at about 20 degrees)."""
        n = np.asarray(n, float)
        rel = np.asarray(rel, float)
        slide = self.mallet_normal_drift * self.contact_time * (rel - float(rel @ n) * n)
        length = math.hypot(slide[0], slide[1])
        if length == 0.0:
            return n
        if length > PUCK_RADIUS:
            slide = slide * (PUCK_RADIUS / length)
        d = contact * n + slide
        return d / math.hypot(d[0], d[1])

    def mallet_impulse(
        self,
        u_n: float,
        u_t: float,
        speed: float,
        friction: float,
        radius: float,
        mass: float = PUCK_MASS,
        inertia: float = PUCK_YAW_INERTIA,
    ) -> tuple[float, float]:
        """(J_n, J_t) of a hit by an infinitely heavy mallet: u_n < 0 the contact point's relative
        velocity along the mallet's normal into the puck, u_t along t = z x n, ``speed`` the
        relative speed of the centres. J_n reverses u_n with e(speed); J_t reverses beta(speed) of
        the slip u_t (the disc's effective mass m / (1 + m r^2 / I)), bounded by ``friction`` J_n."""
        J_n = -mass * (1.0 + self.mallet_e(speed)) * u_n
        J_t = -(1.0 + self.mallet_beta(speed)) * u_t / (1.0 / mass + radius * radius / inertia)
        return J_n, max(-friction * J_n, min(friction * J_n, J_t))

    def rim_bounce(
        self,
        v_n: float,
        v_t: float,
        omega: float,
        radius: float,
        mass: float = PUCK_MASS,
        inertia: float = PUCK_YAW_INERTIA,
    ) -> tuple[float, float, float]:
        """(v_n', v_t', omega') of a bounce off a rim at rest: v_n < 0 the velocity along the rim's
        inward normal n, v_t along t = z x n, omega the yaw rate. The contact point (at -r n) slips
        at u = v_t - omega r; the impulse m (1 + e) |v_n| along n and -(1 - ratio) m u along t, the
        latter bounded by rim_friction times the former."""
        e = self.rim_e(math.hypot(v_n, v_t))
        J_n = -mass * (1.0 + e) * v_n
        u = v_t - omega * radius
        bound = self.rim_friction * J_n
        J_t = max(-bound, min(bound, -(1.0 - self.rim_tangential_ratio) * mass * u))
        return -e * v_n, v_t + J_t / mass, omega - radius * J_t / inertia

    def long_rim_bounce(self, vx: float, vy: float, omega: float, radius: float) -> tuple[float, float, float]:
        """(vx', vy', omega') in the table's axes of a bounce off the long rim the puck moves
        toward (+y for vy > 0): ``rim_bounce`` in that rim's frame. The rim at +y has inward
        normal -y and tangent t = z x n = +x; the one at -y, +y and -x."""
        side = 1.0 if vy > 0 else -1.0
        v_n, v_t, omega = self.rim_bounce(-side * vy, side * vx, omega, radius)
        return side * v_t, -side * v_n, omega


@dataclasses.dataclass(frozen=True)
class MalletSpec:
    """One robot's mallet: where it sits on the plant and how it hits."""

    body_index: int  # plant BodyIndex of the body carrying the ee frame
    p_BE: np.ndarray  # ee frame origin in that body's frame
    radius: float
    friction: float
    # The mallet strikes only while its ee is at most this high in T (desired height + tolerance);
    # an arm lifted higher carries the mallet over the puck.
    max_strike_height: float = np.inf


class PuckImpacts(LeafSystem):
    """Resolves puck impacts as velocity jumps, applied through the plant's generalized forces.

    The puck is a body of the plant on a planar (x, y, yaw) joint; the plant has no contact geometry.
    Before each physics step this system predicts, from the current state, whether the puck will
    touch a rim, a goal post or a mallet during the step. If it will, it computes the post-impact
    velocity from the impact law and outputs the generalized force that makes the plant's next
    velocity exactly that value (the plant treats the joint damping implicitly, and the force
    accounts for it). The impact is thus resolved at the start of the step in which it occurs: up to
    one physics step early, and the puck never penetrates a rim or a mallet, at any speed for which it
    moves less than its radius per step (32 m/s at 1 ms).

    Laws (n: contact normal into the puck, t = z x n; ``ImpactLaw`` holds the parameters):

    - rims and posts: ``v_n' = -e_n(|v|) v_n``, e_n falling a little with the speed; a tangential
      impulse on the contact point's slip ``u = v_t - omega r`` (a fixed fraction of the sticking
      impulse, bounded by the rim's friction), so the incoming spin changes v_t' and omega';
    - mallets (infinitely heavy, striking while the ee is no higher than
      ``MalletSpec.max_strike_height``): the law reads the mallet's velocity a contact time after
      first touch (``v_m + a_m contact_time``, a_m estimated from the mallet's velocity at the last
      control ticks), as the reference's soft contact lasts that long and the mallet keeps
      accelerating through it. The relative normal velocity is reversed and scaled by
      ``e_mallet(relative speed)``; a tangential impulse reverses ``beta(relative speed)`` of the
      contact point's relative tangential velocity (``ImpactLaw.mallet_impulse``; beta 0 sticks),
      limited by the mallet's Coulomb coefficient times the normal impulse, the mallet's surface
      turning with the ee's yaw rate, coupling the puck's spin;
    - a squeeze: a puck that would meet a rim and a mallet pushing it into that rim within one
      contact time is not bounced between the two. It moves into the rim, or away from it, no
      faster than the mallet does (``_pinned``); and when both touch it in the same step it slides
      along the rim, or stops in a corner or when squeezed head-on (``_squeezed``).

    Contact gating: every control period this system also checks whether any contact is possible
    before the next one (the puck moves at most |v| T; a mallet at most |v_m| T + a_max T^2 / 2). If
    none is, its ``gate`` output selects a zero force in the world's PortSwitch, and this system is
    not called at 1 kHz. Gating changes nothing in the trajectory (tested bit for bit).

    It also counts the rim bounces and mallet hits (each control period's, once at its end, and the
    current period's so far in the outputs). A
    mallet hit is credited to the mallet nearest the puck at the end of the period (``mallet_hits``,
    one count per mallet): the robots' mallets stay on their own halves, so the nearest one is the
    one that struck.

    .. pydrake_system::

        name: PuckImpacts
        input_ports:
        - puck_state
        - body_poses
        - body_spatial_velocities
        output_ports:
        - generalized_force
        - gate
        - contact_counts
        - mallet_hits
    """

    MALLET_ACCEL_BOUND = 200.0  # [m/s^2] bound on ee acceleration used by the gate (conservative)
    MALLET_SPEED_BOUND = 5.0  # [m/s] bound on ee speed, to skip reading mallet velocities when far
    GATE_MARGIN = 0.005  # [m]

    def __init__(
        self,
        *,
        table: TableGeometry,
        law: ImpactLaw,
        mallets: list[MalletSpec],
        puck_mass: float,
        puck_inertia: float,
        linear_damping: float,
        yaw_damping: float,
        puck_velocity_start: int,
        num_plant_velocities: int,
        time_step: float,
        control_period: float,
        gate_contacts: bool = True,
    ):
        super().__init__()
        self.set_name("puck_impacts")
        self._table = table
        self._mallets = list(mallets)
        self._m = puck_mass
        self._I = puck_inertia
        self._v0 = puck_velocity_start
        self._nv = num_plant_velocities
        self._dt = time_step
        self._T = control_period
        self._gate_contacts = gate_contacts
        self._posts = table.posts
        law.validate()
        self._law = law
        self._damping = (linear_damping, yaw_damping)
        self._law_key, self._law_of_key = None, None

        # The law and the puck's damping are parameters (changed per episode by model mismatch); the
        # damping must equal the plant's puck joint damping, which World.SetPuckPhysics keeps in sync.
        self._params_index = self.DeclareNumericParameter(
            BasicVector(self.parameter_vector(linear_damping=linear_damping, yaw_damping=yaw_damping))
        )
        self._puck_port = self.DeclareVectorInputPort("puck_state", 6)
        self._poses_port = self.DeclareAbstractInputPort("body_poses", Value[list[RigidTransform]]([]))
        self._velocities_port = self.DeclareAbstractInputPort(
            "body_spatial_velocities", Value[list[SpatialVelocity]]([])
        )

        # Discrete state groups: gate [active; mallet near flags], memory [puck state at the last
        # tick; its time], counts [rim bounces; mallet hits; mallet hits per mallet].
        nm = len(self._mallets)
        self._gate_index = self.DeclareDiscreteState(np.ones(1 + nm))
        self._memory_index = self.DeclareDiscreteState(np.zeros(7))  # puck state and its time
        self._counts_index = self.DeclareDiscreteState(np.zeros(2 + nm))
        # The mallets' (x, y) velocities at the last two control ticks, and the ticks' times (NaN:
        # none yet): the law's estimate of their acceleration.
        self._mallet_memory_index = self.DeclareDiscreteState(np.full(4 * nm + 2, np.nan))
        self.DeclarePeriodicDiscreteUpdateEvent(control_period, 0.0, self._UpdatePeriod)

        self.DeclareVectorOutputPort("generalized_force", num_plant_velocities, self._CalcForce)
        self.DeclareAbstractOutputPort(
            "gate",
            lambda: AbstractValue.Make(InputPortIndex(0)),
            self._CalcGate,
            prerequisites_of_calc={self.discrete_state_ticket(self._gate_index)},
        )
        # The counts up to now: those of the past periods and the current one's so far.
        self.DeclareVectorOutputPort("contact_counts", 2, self._CalcCounts)
        self.DeclareVectorOutputPort("mallet_hits", nm, self._CalcMalletHits)
        # Port indices of the world's PortSwitch that the gate selects between.
        self.idle_switch_input = InputPortIndex(0)
        self.active_switch_input = InputPortIndex(1)

    # ---------------------------------------------------------------- state helpers

    def ResetMemory(self, context, puck_state) -> None:
        """Records ``puck_state`` as the start of the current control period (after a reset)."""
        context.SetDiscreteState(
            self._memory_index, np.concatenate([np.asarray(puck_state, float), [context.get_time()]])
        )
        context.SetDiscreteState(self._gate_index, np.ones(1 + len(self._mallets)))
        context.SetDiscreteState(self._mallet_memory_index, np.full(4 * len(self._mallets) + 2, np.nan))

    # ---------------------------------------------------------------- the law

    def _mallet_states(self, context, which, striking_only: bool):
        """(index, MalletSpec, p_xy, v_xy) of the mallets in ``which``; with ``striking_only``, only
        those low enough to strike the puck."""
        poses = self._poses_port.Eval(context)
        velocities = self._velocities_port.Eval(context)
        out = []
        for i in which:
            spec = self._mallets[i]
            X = poses[spec.body_index]
            p = X.multiply(spec.p_BE)
            if striking_only and p[2] > spec.max_strike_height:
                continue
            v = velocities[spec.body_index].Shift(p - X.translation()).translational()
            out.append((i, spec, p[:2], v[:2]))
        return out

    def _acceleration(self, time, i, v, memory) -> np.ndarray:
        """Mallet i's (x, y) acceleration: its velocity now against the latest control tick at
        least half a period ago (a 10-30 ms backward difference), bounded by MALLET_ACCEL_BOUND."""
        nm = len(self._mallets)
        t_k, t_prev = memory[4 * nm], memory[4 * nm + 1]
        if np.isfinite(t_k) and time - t_k >= 0.5 * self._T - 1e-9:
            v_ref, t_ref = memory[4 * i : 4 * i + 2], t_k
        else:
            v_ref, t_ref = memory[4 * i + 2 : 4 * i + 4], t_prev
        if not (math.isfinite(t_ref) and math.isfinite(v_ref[0]) and math.isfinite(v_ref[1])):
            return np.zeros(2)
        a = (np.asarray(v) - v_ref) / (time - t_ref)
        norm = math.hypot(a[0], a[1])
        return a if norm <= self.MALLET_ACCEL_BOUND else a * (self.MALLET_ACCEL_BOUND / norm)

    PARAMETERS = tuple(f.name for f in dataclasses.fields(ImpactLaw)) + ("linear_damping", "yaw_damping")

    def parameter_vector(self, **values) -> np.ndarray:
        """The parameter vector (order of PARAMETERS) of this system's law and damping, with
        ``values`` replacing some entries (for ``resolve``)."""
        current = dict(dataclasses.asdict(self._law), linear_damping=self._damping[0], yaw_damping=self._damping[1])
        for name, value in values.items():
            if name not in current:
                raise ValueError(f"unknown puck physics parameter {name!r}; known: {list(self.PARAMETERS)}")
            current[name] = float(value)
        return np.array([current[n] for n in self.PARAMETERS], float)

    def GetParameters(self, context) -> dict:
        values = context.get_numeric_parameter(self._params_index).get_value()
        return dict(zip(self.PARAMETERS, (float(v) for v in values)))

    def SetParameters(self, context, **values) -> None:
        """Sets some of PARAMETERS in ``context``; unknown names and bad values raise ValueError."""
        current = self.GetParameters(context)
        for name, value in values.items():
            if name not in current:
                raise ValueError(f"unknown puck physics parameter {name!r}; known: {list(self.PARAMETERS)}")
            if not (np.isfinite(value) and value >= 0):
                raise ValueError(f"{name} must be finite and >= 0, got {value!r}")
            current[name] = float(value)
        n = len(self.PARAMETERS) - 2
        ImpactLaw(*(current[k] for k in self.PARAMETERS[:n])).validate()
        context.get_mutable_numeric_parameter(self._params_index).SetFromVector(
            np.array([current[n] for n in self.PARAMETERS])
        )

    def resolve(self, puck_state: np.ndarray, mallets, params) -> tuple[np.ndarray, float, bool]:
        """Post-impact (v_xy, omega) for the coming step, and whether any impact occurred.

        ``mallets`` is a list of (MalletSpec, p_xy, v_xy[, a_xy[, yaw rate]]) (acceleration and
        yaw rate zero when left out); ``params`` the parameter vector in the order of PARAMETERS.
        Pure function of its arguments.
        """
        dt, r = self._dt, self._table.puck_radius
        p = puck_state[0:2]
        v = puck_state[3:5].copy()
        w = puck_state[5]
        n_law = len(self.PARAMETERS) - 2
        key = np.asarray(params, float).tobytes()
        if key != self._law_key:  # the law's object, rebuilt only when the parameters change
            self._law_key, self._law_of_key = key, ImpactLaw(*(float(x) for x in params[:n_law]))
        law = self._law_of_key
        b = params[n_law]
        tau = law.contact_time
        decay = self._m / (self._m + dt * b)  # one implicit damping step
        hit = False
        pushers = []  # (normal, mallet velocity, gap, overlap correction) of the mallets that struck it

        L, W, G = self._table.half_length, self._table.half_width, self._table.goal_half_width
        # Rims: (inward normal, gap). The short rims exist only outside the goal mouths, and only for
        # a puck still on the table: one that has crossed the goal line is in the goal.
        contacts = [((0.0, -1.0), W - p[1] - r), ((0.0, 1.0), p[1] + W - r)]
        if abs(p[1]) >= G and abs(p[0]) <= L:
            contacts += [((-1.0, 0.0), L - p[0] - r), ((1.0, 0.0), p[0] + L - r)]

        nearby = []  # (normal, mallet velocity, gap) of every mallet in reach, for the squeeze
        for entry in mallets:
            spec, p_m, v_m = entry[0], entry[1], entry[2]
            a_m = entry[3] if len(entry) > 3 else None
            w_m = entry[4] if len(entry) > 4 else 0.0
            d = p - p_m
            dist = math.hypot(d[0], d[1])
            if dist < 1e-12:
                continue
            n = d / dist
            t = np.array([-n[1], n[0]])
            gap = dist - r - spec.radius
            nearby.append((n, v_m, gap))
            # Relative velocity of the puck's contact point w.r.t. the mallet surface.
            u = v - r * w * t - v_m - w_m * spec.radius * t
            u_n = float(u @ n)
            if u_n >= 0 or gap + dt * (decay * float(v @ n) - float(v_m @ n)) >= 0:
                continue
            hit = True
            # The soft contact pushes on for contact_time: the mallet's velocity by then.
            v_c = v_m if a_m is None else v_m + tau * np.asarray(a_m)
            # ... along the line of centres as it lies after the puck's slide along the mallet
            # over mallet_normal_drift of that time (the geometric n stays for the overlap).
            n_geo = n
            n = law.hit_normal(n, v - v_c, dist)
            t = np.array([-n[1], n[0]])
            u_c = v - r * w * t - v_c - w_m * spec.radius * t
            if float(u_c @ n) < 0:
                u = u_c
            else:  # braking that hard it would have left the puck: the first touch's velocity
                v_c = v_m
                u = v - r * w * t - v_m - w_m * spec.radius * t
                if float(u @ n) >= 0:  # ... and the first touch's normal, along which it closes
                    n = n_geo
                    t = np.array([-n[1], n[0]])
                    u = v - r * w * t - v_m - w_m * spec.radius * t
            J_n, J_t = law.mallet_impulse(
                float(u @ n), float(u @ t), math.hypot(*(v - v_c)), spec.friction, r, self._m, self._I
            )
            v = v + (J_n * n + J_t * t) / self._m
            w = w - r * J_t / self._I
            v = self._pinned_after_hit(v, n, v_c, contacts, tau)
            n = n_geo
            correction = np.zeros(2)
            if gap < 0:  # already overlapping: make sure the next step separates the bodies
                rel_n = float((v - v_m) @ n)
                if gap + dt * rel_n < 0:
                    correction = (-gap / dt - rel_n) * n
                    v = v + correction
            pushers.append((n, v_m, gap, correction))

        for post in self._posts:
            d = p - post
            dist = math.hypot(d[0], d[1])
            if 1e-12 < dist < r + 0.05:
                contacts.append(((d[0] / dist, d[1] / dist), dist - r))
        rims = []  # inward normals of the rims and posts it bounced off this step
        for (nx, ny), gap in contacts:
            v_n = v[0] * nx + v[1] * ny
            if v_n >= 0 or gap + dt * decay * v_n >= 0:
                continue
            hit = True
            v_t = v[1] * nx - v[0] * ny  # t = z x n = (-ny, nx)
            v_n_new, v_t_new, w = law.rim_bounce(v_n, v_t, w, r, self._m, self._I)
            if gap < 0 and gap + dt * v_n_new < 0:
                v_n_new = -gap / dt
            v = np.array([v_n_new * nx - v_t_new * ny, v_n_new * ny + v_t_new * nx])
            n_r = np.array([nx, ny])
            v = self._pinned_after_bounce(v, n_r, nearby, tau)
            rims.append(n_r)
        if rims and pushers:
            v = self._squeezed(v, rims, pushers)
        return v, w, hit

    # The squeeze over one contact time. MuJoCo's soft contacts hold the mallet and the rim on the
    # puck for 17-19 ms and their damping takes its rebound: the reference stops a puck pushed into
    # a rim (0.06 m/s), where bouncing it between the two rigid laws sent it back at 0.41 m/s.

    @staticmethod
    def _pinned_after_hit(v, n_m, v_m, rims, tau) -> np.ndarray:
        """After a mallet hit (``n_m`` the mallet's normal into the puck, ``v_m`` its velocity): a
        puck that would reach a rim (inward normal, gap) the mallet pushes it toward within ``tau``
        moves into it no faster than the mallet does."""
        for (nx, ny), gap in rims:
            n_r = np.array([nx, ny])
            if float(n_m @ n_r) >= 0.0:
                continue  # the mallet does not push it toward this rim
            approach = -float(v @ n_r)
            if approach <= 0.0 or gap >= tau * approach:
                continue
            limit = min(0.0, float(v_m @ n_r))
            if -approach < limit:
                v = v + (limit + approach) * n_r
        return v

    @staticmethod
    def _pinned_after_bounce(v, n_r, mallets, tau) -> np.ndarray:
        """After a rim bounce (``n_r`` the rim's inward normal): a puck that would meet a mallet
        (normal into the puck, velocity, gap) on the far side from the rim within ``tau`` leaves
        the rim no faster than that mallet backs away."""
        for n_m, v_m, gap in mallets:
            if float(n_m @ n_r) >= 0.0:
                continue  # the mallet is not across the puck from the rim
            closing = -float((v - v_m) @ n_m)
            if closing <= 0.0 or gap >= tau * closing:
                continue
            out = float(v @ n_r)
            limit = max(0.0, float(v_m @ n_r))
            if out > limit:
                v = v + (limit - out) * n_r
        return v

    # A squeezed puck slides out along the rim only when the mallet comes at it obliquely enough
    # (the cosine of the mallet's normal with the rim's tangent at least this): squeezed head-on it
    # stays where it is (the slide's speed, |v_m . n_m| / cos, would have no bound).
    SQUEEZE_MIN_COSINE = 0.3

    def _squeezed(self, v, rims, pushers) -> np.ndarray:
        """The velocity of a puck squeezed between the rims it bounced off this step (inward
        normals ``rims``) and a mallet that pushes it into them: after the rebound it would meet
        the mallet again within the step. Applied one after the other, the two laws bounced such a
        puck between the two faster and faster, and the mallet's overlap correction (-gap / dt)
        grew with the overlap, since the puck could not get out of the way: pucks pressed into
        our end wall by the prepare's push came out at 10-58 m/s. A squeezed puck does not
        rebound. Against one rim it slides along it, at its own speed or at the least speed that
        keeps it out of the mallet's way (an oblique squeeze) if that is more; in a corner, or
        squeezed head-on, it stops, and the (kinematic) mallet overlaps it until it backs off.
        Overlap corrections are dropped."""
        dt = self._dt
        squeezing = []
        for n_m, v_m, gap, correction in pushers:
            rel = float((v - v_m) @ n_m)
            if rel < 0.0 and gap + dt * rel < 0.0 and any(float(n_m @ n) < 0.0 for n in rims):
                squeezing.append((n_m, v_m, correction))
        if not squeezing:
            return v
        for _, _, correction in squeezing:
            v = v - correction
        walls = [n for n in rims if any(float(n_m @ n) < 0.0 for n_m, _, _ in squeezing)]
        if len(walls) > 1:
            return np.zeros(2)
        n_r = walls[0]
        t = np.array([-n_r[1], n_r[0]])
        slide = float(v @ t)
        for n_m, v_m, _ in squeezing:
            cosine = float(t @ n_m)
            if abs(cosine) < self.SQUEEZE_MIN_COSINE:
                return np.zeros(2)
            need = float(v_m @ n_m) / cosine  # the slide that keeps the relative normal velocity at 0
            slide = max(slide, need) if cosine > 0 else min(slide, need)
        return slide * t

    def _CalcForce(self, context, output: BasicVector):
        x = self._puck_port.Eval(context)
        flags = context.get_discrete_state(self._gate_index).get_value()
        near = [i for i in range(len(self._mallets)) if flags[1 + i] > 0.5]
        mallets = []
        for i, spec, p_m, v_m in self._mallet_states(context, near, striking_only=True) if near else []:
            # The acceleration and the yaw rate matter only at a hit: only for a mallet about to touch.
            gap = math.hypot(x[0] - p_m[0], x[1] - p_m[1]) - self._table.puck_radius - spec.radius
            if gap < self._dt * (math.hypot(x[3], x[4]) + math.hypot(v_m[0], v_m[1])) + 1e-3:
                memory = context.get_discrete_state(self._mallet_memory_index).get_value()
                V = self._velocities_port.Eval(context)[spec.body_index]
                mallets.append(
                    (spec, p_m, v_m, self._acceleration(context.get_time(), i, v_m, memory), float(V.rotational()[2]))
                )
            else:
                mallets.append((spec, p_m, v_m))
        params = context.get_numeric_parameter(self._params_index).get_value()
        v_new, w_new, hit = self.resolve(x, mallets, params)
        force = np.zeros(self._nv)
        if hit:
            dt, b, b_yaw = self._dt, params[-2], params[-1]
            force[self._v0 : self._v0 + 2] = ((self._m + dt * b) * v_new - self._m * x[3:5]) / dt
            force[self._v0 + 2] = ((self._I + dt * b_yaw) * w_new - self._I * x[5]) / dt
        output.SetFromVector(force)

    # ---------------------------------------------------------------- 50 Hz work

    def contact_possible(self, puck_state, mallets) -> tuple[bool, list[bool]]:
        """Whether the puck can touch a rim, a post or each mallet within one control period.

        ``mallets`` is a list of (MalletSpec, p_xy, v_xy, ...); ``v_xy`` may be None, in which case
        the mallet is assumed to move at up to MALLET_SPEED_BOUND.
        """
        T, r = self._T, self._table.puck_radius
        x, y, _, vx, vy, _ = puck_state.tolist()
        reach = math.hypot(vx, vy) * T + self.GATE_MARGIN
        # The posts lie on the short rims' line, so the short-rim test covers them too.
        rim = (self._table.half_width - abs(y) - r < reach) or (self._table.half_length - abs(x) - r < reach)
        near = []
        for spec, p_m, v_m, *_ in mallets:
            speed = self.MALLET_SPEED_BOUND if v_m is None else math.hypot(v_m[0], v_m[1])
            mallet_reach = speed * T + 0.5 * self.MALLET_ACCEL_BOUND * T * T
            gap = math.hypot(x - p_m[0], y - p_m[1]) - r - spec.radius
            near.append(gap < reach + mallet_reach)
        return rim or any(near), near

    def _UpdatePeriod(self, context, discrete_state):
        x = self._puck_port.Eval(context)
        # Every mallet, high or low: a lifted mallet may come down before the next tick. Positions
        # first; velocities (a second port read) only when a mallet might be in reach. The law's
        # acceleration estimate keeps them; far mallets leave NaN (no estimate, none needed: a
        # mallet reaches the puck at least 0.1 s after it first comes into reach).
        poses = self._poses_port.Eval(context)
        mallets = [(spec, poses[spec.body_index].multiply(spec.p_BE)[:2], None) for spec in self._mallets]
        active, near = self.contact_possible(x, mallets)
        velocities = None
        if any(near):
            mallets = [m[1:] for m in self._mallet_states(context, range(len(self._mallets)), striking_only=False)]
            velocities = [v for _, _, v in mallets]
            active, near = self.contact_possible(x, mallets)
        memory = context.get_discrete_state(self._mallet_memory_index).get_value()
        nm = len(self._mallets)
        # With every mallet far now and at the last two ticks there is nothing to remember (a
        # NaN is the only value unequal to itself).
        remembered = False
        for i in range(nm):
            remembered = remembered or memory[4 * i] == memory[4 * i] or memory[4 * i + 2] == memory[4 * i + 2]
        if velocities is not None or remembered:
            updated = np.empty_like(memory)
            for i in range(nm):
                updated[4 * i : 4 * i + 2] = np.nan if velocities is None else velocities[i]
                updated[4 * i + 2 : 4 * i + 4] = memory[4 * i : 4 * i + 2]
            updated[4 * nm], updated[4 * nm + 1] = context.get_time(), memory[4 * nm]
            discrete_state.set_value(self._mallet_memory_index, updated)
        if not self._gate_contacts:
            active, near = True, [True] * len(near)
        discrete_state.set_value(self._gate_index, np.array([float(active)] + [float(f) for f in near]))

        pending = self._pending_counts(context)
        if pending.any():
            discrete_state.set_value(
                self._counts_index, context.get_discrete_state(self._counts_index).get_value() + pending
            )
        discrete_state.set_value(self._memory_index, np.concatenate([x, [context.get_time()]]))

    def _pending_counts(self, context) -> np.ndarray:
        """The counts' increments [rims; mallet hits; per mallet] since the last tick: any velocity
        change beyond free damping is an impact, a rim bounce if a normal velocity reversed at a
        rim, else a mallet hit."""
        increments = np.zeros(2 + len(self._mallets))
        x = self._puck_port.Eval(context)
        memory = context.get_discrete_state(self._memory_index).get_value()
        prev = memory[:6]
        steps = int(round((context.get_time() - memory[6]) / self._dt))
        b = context.get_numeric_parameter(self._params_index).GetAtIndex(len(self.PARAMETERS) - 2)
        decay = (self._m / (self._m + self._dt * b)) ** steps
        if math.hypot(*(x[3:5] - decay * prev[3:5])) <= 1e-6:
            return increments
        rims = self.rim_reversed(prev, x)
        if rims:
            increments[0] = rims
        else:
            increments[1] = 1
            if self._mallets:
                poses = self._poses_port.Eval(context)
                gaps = [
                    math.hypot(*(x[0:2] - poses[spec.body_index].multiply(spec.p_BE)[:2])) - spec.radius
                    for spec in self._mallets
                ]
                increments[2 + int(np.argmin(gaps))] = 1
        return increments

    def rim_reversed(self, before, after) -> int:
        """How many rims the puck bounced off between two control ticks (normal velocity reversed)."""
        r = self._table.puck_radius
        L, W = self._table.half_length, self._table.half_width
        reach = 0.05 + (math.hypot(before[3], before[4]) + math.hypot(after[3], after[4])) * self._T
        n = 0
        for axis, limit in ((0, L), (1, W)):
            for sign in (1.0, -1.0):
                close = limit - sign * after[axis] - r < reach
                if close and sign * before[3 + axis] > 0 and sign * after[3 + axis] < 0:
                    n += 1
        return n

    def _CalcGate(self, context, output):
        active = context.get_discrete_state(self._gate_index).get_value()[0] > 0.5
        output.set_value(self.active_switch_input if active else self.idle_switch_input)

    def _counts_now(self, context) -> np.ndarray:
        return context.get_discrete_state(self._counts_index).get_value() + self._pending_counts(context)

    def _CalcCounts(self, context, output: BasicVector):
        output.SetFromVector(self._counts_now(context)[:2])

    def _CalcMalletHits(self, context, output: BasicVector):
        output.SetFromVector(self._counts_now(context)[2:])
