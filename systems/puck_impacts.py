"""PuckImpacts: the analytic impact law of the puck against the rims, the goal posts and the mallets."""

import dataclasses
import math

import numpy as np
from pydrake.common.value import AbstractValue, Value
from pydrake.math import RigidTransform
from pydrake.multibody.math import SpatialVelocity
from pydrake.systems.framework import BasicVector, InputPortIndex, LeafSystem

from .table_geometry import TableGeometry


@dataclasses.dataclass(frozen=True)
class ImpactLaw:
    """Restitution and friction of the puck's impacts (defaults: SPEC section 2)."""

    rim_restitution: float = 0.77
    rim_tangential_ratio: float = 0.85
    rim_spin_ratio: float = 0.3
    mallet_restitution: float = 0.45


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

    Laws (n: contact normal into the puck, t = z x n):

    - rims and posts: ``v_n' = -e_rim v_n``, ``v_t' = ratio v_t``; the puck then spins in the rolling
      sense with ``omega' r = spin_ratio v_t``;
    - mallets (infinitely heavy, moving with the ee velocity, striking while the ee is no higher than
      ``MalletSpec.max_strike_height``): the relative normal velocity is
      reversed and scaled by ``e_mallet``; a Coulomb friction impulse (coefficient per mallet, limited
      by mu times the normal impulse) acts on the contact point's relative tangential velocity,
      coupling the puck's spin;
    - a puck squeezed between a mallet and a rim does not rebound (``_squeezed``): it slides along
      the rim, or stops in a corner or when squeezed head-on.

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

    def __init__(self, *, table: TableGeometry, law: ImpactLaw, mallets: list[MalletSpec],
                 puck_mass: float, puck_inertia: float, linear_damping: float, yaw_damping: float,
                 puck_velocity_start: int, num_plant_velocities: int, time_step: float,
                 control_period: float, gate_contacts: bool = True):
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

        # The law and the puck's damping are parameters (changed per episode by model mismatch); the
        # damping must equal the plant's puck joint damping, which World.SetPuckPhysics keeps in sync.
        self._params_index = self.DeclareNumericParameter(BasicVector(np.array([
            law.rim_restitution, law.rim_tangential_ratio, law.rim_spin_ratio,
            law.mallet_restitution, linear_damping, yaw_damping])))
        self._puck_port = self.DeclareVectorInputPort("puck_state", 6)
        self._poses_port = self.DeclareAbstractInputPort(
            "body_poses", Value[list[RigidTransform]]([]))
        self._velocities_port = self.DeclareAbstractInputPort(
            "body_spatial_velocities", Value[list[SpatialVelocity]]([]))

        # Discrete state groups: gate [active; mallet near flags], memory [puck state at the last
        # tick; its time], counts [rim bounces; mallet hits; mallet hits per mallet].
        nm = len(self._mallets)
        self._gate_index = self.DeclareDiscreteState(np.ones(1 + nm))
        self._memory_index = self.DeclareDiscreteState(np.zeros(7))  # puck state and its time
        self._counts_index = self.DeclareDiscreteState(np.zeros(2 + nm))
        self.DeclarePeriodicDiscreteUpdateEvent(control_period, 0.0, self._UpdatePeriod)

        self.DeclareVectorOutputPort("generalized_force", num_plant_velocities, self._CalcForce)
        self.DeclareAbstractOutputPort(
            "gate", lambda: AbstractValue.Make(InputPortIndex(0)), self._CalcGate,
            prerequisites_of_calc={self.discrete_state_ticket(self._gate_index)})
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
            self._memory_index, np.concatenate([np.asarray(puck_state, float), [context.get_time()]]))
        context.SetDiscreteState(self._gate_index, np.ones(1 + len(self._mallets)))

    # ---------------------------------------------------------------- the law

    def _mallet_states(self, context, which, striking_only: bool):
        """(MalletSpec, p_xy, v_xy) of the mallets in ``which``; with ``striking_only``, only those
        low enough to strike the puck."""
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
            out.append((spec, p[:2], v[:2]))
        return out

    PARAMETERS = ("rim_restitution", "rim_tangential_ratio", "rim_spin_ratio", "mallet_restitution",
                  "linear_damping", "yaw_damping")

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
        context.get_mutable_numeric_parameter(self._params_index).SetFromVector(
            np.array([current[n] for n in self.PARAMETERS]))

    def resolve(self, puck_state: np.ndarray, mallets, params) -> tuple[np.ndarray, float, bool]:
        """Post-impact (v_xy, omega) for the coming step, and whether any impact occurred.

        ``mallets`` is a list of (MalletSpec, p_xy, v_xy); ``params`` the parameter vector in the
        order of PARAMETERS. Pure function of its arguments.
        """
        dt, r = self._dt, self._table.puck_radius
        p = puck_state[0:2]
        v = puck_state[3:5].copy()
        w = puck_state[5]
        e, ratio, spin, e_m, b, _ = params
        decay = self._m / (self._m + dt * b)  # one implicit damping step
        hit = False
        pushers = []  # (normal, mallet velocity, overlap correction) of the mallets that struck it

        for spec, p_m, v_m in mallets:
            d = p - p_m
            dist = math.hypot(d[0], d[1])
            if dist < 1e-12:
                continue
            n = d / dist
            t = np.array([-n[1], n[0]])
            gap = dist - r - spec.radius
            # Relative velocity of the puck's contact point w.r.t. the mallet surface.
            u = v - r * w * t - v_m
            u_n = float(u @ n)
            if u_n >= 0 or gap + dt * (decay * float(v @ n) - float(v_m @ n)) >= 0:
                continue
            hit = True
            J_n = -self._m * (1 + e_m) * u_n
            u_t = float(u @ t)
            J_t = -u_t / (1 / self._m + r * r / self._I)
            J_t = max(-spec.friction * J_n, min(spec.friction * J_n, J_t))
            v = v + (J_n * n + J_t * t) / self._m
            w = w - r * J_t / self._I
            correction = np.zeros(2)
            if gap < 0:  # already overlapping: make sure the next step separates the bodies
                rel_n = float((v - v_m) @ n)
                if gap + dt * rel_n < 0:
                    correction = (-gap / dt - rel_n) * n
                    v = v + correction
            pushers.append((n, v_m, gap, correction))

        L, W, G = self._table.half_length, self._table.half_width, self._table.goal_half_width
        # Rims: (inward normal, gap). The short rims exist only outside the goal mouths, and only for
        # a puck still on the table: one that has crossed the goal line is in the goal.
        contacts = [((0.0, -1.0), W - p[1] - r), ((0.0, 1.0), p[1] + W - r)]
        if abs(p[1]) >= G and abs(p[0]) <= L:
            contacts += [((-1.0, 0.0), L - p[0] - r), ((1.0, 0.0), p[0] + L - r)]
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
            v_n_new = -e * v_n
            if gap < 0 and gap + dt * v_n_new < 0:
                v_n_new = -gap / dt
            v_t_new = ratio * v_t
            v = np.array([v_n_new * nx - v_t_new * ny, v_n_new * ny + v_t_new * nx])
            w = spin * v_t / r
            rims.append(np.array([nx, ny]))
        if rims and pushers:
            v = self._squeezed(v, rims, pushers)
        return v, w, hit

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
        mallets = self._mallet_states(context, near, striking_only=True) if near else []
        params = context.get_numeric_parameter(self._params_index).get_value()
        v_new, w_new, hit = self.resolve(x, mallets, params)
        force = np.zeros(self._nv)
        if hit:
            dt, b, b_yaw = self._dt, params[4], params[5]
            force[self._v0:self._v0 + 2] = ((self._m + dt * b) * v_new - self._m * x[3:5]) / dt
            force[self._v0 + 2] = ((self._I + dt * b_yaw) * w_new - self._I * x[5]) / dt
        output.SetFromVector(force)

    # ---------------------------------------------------------------- 50 Hz work

    def contact_possible(self, puck_state, mallets) -> tuple[bool, list[bool]]:
        """Whether the puck can touch a rim, a post or each mallet within one control period.

        ``mallets`` is a list of (MalletSpec, p_xy, v_xy); ``v_xy`` may be None, in which case the
        mallet is assumed to move at up to MALLET_SPEED_BOUND.
        """
        T, r = self._T, self._table.puck_radius
        x, y, _, vx, vy, _ = puck_state.tolist()
        reach = math.hypot(vx, vy) * T + self.GATE_MARGIN
        # The posts lie on the short rims' line, so the short-rim test covers them too.
        rim = (self._table.half_width - abs(y) - r < reach) or (self._table.half_length - abs(x) - r < reach)
        near = []
        for spec, p_m, v_m in mallets:
            speed = self.MALLET_SPEED_BOUND if v_m is None else math.hypot(v_m[0], v_m[1])
            mallet_reach = speed * T + 0.5 * self.MALLET_ACCEL_BOUND * T * T
            gap = math.hypot(x - p_m[0], y - p_m[1]) - r - spec.radius
            near.append(gap < reach + mallet_reach)
        return rim or any(near), near

    def _UpdatePeriod(self, context, discrete_state):
        x = self._puck_port.Eval(context)
        # Every mallet, high or low: a lifted mallet may come down before the next tick. Positions
        # first; velocities (a second port read) only when a mallet might be in reach.
        poses = self._poses_port.Eval(context)
        mallets = [(spec, poses[spec.body_index].multiply(spec.p_BE)[:2], None) for spec in self._mallets]
        active, near = self.contact_possible(x, mallets)
        if any(near):
            mallets = self._mallet_states(context, range(len(self._mallets)), striking_only=False)
            active, near = self.contact_possible(x, mallets)
        if not self._gate_contacts:
            active, near = True, [True] * len(near)
        discrete_state.set_value(self._gate_index, np.array([float(active)] + [float(f) for f in near]))

        pending = self._pending_counts(context)
        if pending.any():
            discrete_state.set_value(self._counts_index,
                                     context.get_discrete_state(self._counts_index).get_value() + pending)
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
        b = context.get_numeric_parameter(self._params_index).GetAtIndex(4)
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
                gaps = [math.hypot(*(x[0:2] - poses[spec.body_index].multiply(spec.p_BE)[:2])) - spec.radius
                        for spec in self._mallets]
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
