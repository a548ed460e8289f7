"""DiffIkConstraintLayer: an ee target in the table plane to safe joint commands, by Drake's diff IK."""

import dataclasses
import math

import numpy as np
from pydrake.multibody.inverse_kinematics import (
    DifferentialInverseKinematicsParameters,
    DifferentialInverseKinematicsStatus,
    DoDifferentialInverseKinematics,
)

from .hitting_posture import PostureSearch, hitting_posture, strike_speed_measure
from .joint_command_layer import JointCommandLayer
from .robot_frame import BASE_X, ee_box
from .robot_kinematics import RobotKinematics
from .table_geometry import TableGeometry


@dataclasses.dataclass(frozen=True)
class DiffIkConfig:
    """Margins and gains. The limits sit below the evaluator's 95 % (SPEC section 6)."""

    position_limit_fraction: float = 0.9  # of the joint position limits
    velocity_limit_fraction: float = 0.85  # of the joint velocity limits
    acceleration_limit_fraction: float = 0.9  # of the joint acceleration limits
    table_margin: float = 0.01  # [m] inside the evaluator's ee box
    max_ee_speed: float = 1.5  # [m/s] cap of the commanded ee speed
    speed_headroom: float = 0.8  # the ee speed is cut so that J+ V stays within this part of the limits
    approach_gain: float = 12.0  # [1/s] commanded ee velocity per metre of distance to the target
    # [m/s^2] the commanded ee velocity changes at most this fast (the planar arm's joint
    # acceleration limits are 4-5 times lower than the iiwa's)
    max_ee_acceleration: dict = dataclasses.field(default_factory=lambda: {"iiwa": 8.0, "planar": 2.5})
    box_braking_fraction: float = 0.5  # of max_ee_acceleration, for the stop at the box faces
    # [m/s^2] and at most this, per robot: the planar arm's joints brake the ee at about 1.3
    box_braking_limit: dict = dataclasses.field(default_factory=lambda: {"iiwa": math.inf, "planar": math.inf})
    height_gain: float = 0.5  # fraction of the ee height error corrected per step
    nominal_gain: float = 0.5  # [1/s] pull of the null space toward q_home
    link_z_guard: float = 0.32  # [m] below this the elbow / wrist height joins the task ...
    link_z_goal: float = 0.40  # [m] ... and is pushed back toward this height
    link_gain: float = 0.3  # fraction of the link height deficit corrected per step
    # Targets are kept within this horizontal distance of the base, inside the arm's comfortable
    # reach (at the border of the workspace the straight-line task becomes infeasible).
    reach: dict = dataclasses.field(default_factory=lambda: {"iiwa": 1.25, "planar": 1.3})
    # A target outside that part of the table is moved back along the line from the ee to it
    # (``clip_target_along``), so that the ee keeps its heading; False: to its nearest allowed
    # point (``clip_target``), which turns a strike aimed past the reach or a long wall.
    clip_along_line: bool = True
    clip_along_min_run: float = 0.05  # [m] a shorter run to the border: the nearest allowed point (slide along it)
    # With a strike direction given (input ``strike_direction``), the null space is pulled at this
    # gain [1/s] toward a posture ``strike_posture_step`` [rad] up the gradient of the directional
    # manipulability |d^T J|^2: the arm turns to where its joint speeds give the most ee speed
    # along the strike (SPEC section 10's hitting posture, step by step). 0: off.
    strike_posture_gain: float = 0.0
    strike_posture_step: float = 0.2
    # > 0: with the strike's contact point given too (input ``strike_point``), the pull is toward a
    # hitting posture solved at that point instead of up the local gradient: this many search
    # iterations a step (``hitting_posture.PostureSearch``), each step continuing from the last
    # step's posture, on the joint-speed ellipsoid along the strike (``strike_speed_measure``,
    # the QP's joint velocity bounds). The local gradient turns the arm only as far as it travels
    # while the skill circles; the solved posture is where that climb would end.
    # The iiwa's only: the planar arm's ee position leaves it a single joint of null space.
    strike_posture_iterations: dict = dataclasses.field(default_factory=lambda: {"iiwa": 0, "planar": 0})

    def __post_init__(self):
        if not (math.isfinite(self.box_braking_fraction) and 0.0 < self.box_braking_fraction <= 1.0):
            raise ValueError(f"box_braking_fraction must lie in (0, 1], got {self.box_braking_fraction!r}")
        if not all(isinstance(v, (int, float)) and v > 0 for v in self.box_braking_limit.values()):
            raise ValueError(
                f"box_braking_limit must map robot kinds to decelerations > 0, got {self.box_braking_limit!r}"
            )
        for name in ("strike_posture_gain", "strike_posture_step"):
            if not (math.isfinite(getattr(self, name)) and getattr(self, name) >= 0.0):
                raise ValueError(f"{name} must be finite and >= 0, got {getattr(self, name)!r}")
        iterations = self.strike_posture_iterations
        if not (
            isinstance(iterations, dict)
            and all(isinstance(v, int) and not isinstance(v, bool) and v >= 0 for v in iterations.values())
            and iterations.get("planar", 0) == 0
        ):
            raise ValueError(
                "strike_posture_iterations must map robot kinds to integers >= 0, 0 for the planar arm "
                f"(its null space is a single joint), got {iterations!r}"
            )
        if not (math.isfinite(self.clip_along_min_run) and self.clip_along_min_run >= 0.0):
            raise ValueError(f"clip_along_min_run must be finite and >= 0, got {self.clip_along_min_run!r}")


class DiffIkConstraintLayer(JointCommandLayer):
    """Maps a desired ee position ``ee_target`` = (x, y) in the robot frame R to ``[q_des; dq_des]``.

    Each control step it solves Drake's differential IK QP (``DoDifferentialInverseKinematics``)
    for joint velocities that move the ee toward the target along a straight line, as fast as the
    limits allow, under joint position, velocity and acceleration limits (``DiffIkConfig``
    fractions of the robot's, below the 95 % the evaluator checks). The task is:

    - the ee (x, y) toward the target clipped into the evaluator's table box (SPEC section 6) minus
      ``table_margin``, on the far side into the table minus the mallet radius, and within
      ``reach`` of the base;
    - the ee height toward the desired height (7-DoF; the planar arm's is fixed by construction);
    - for the iiwa, the elbow and wrist heights, which join the task when they sink below
      ``link_z_guard`` and are pushed back up;
    - in the null space, a pull toward q_home.

    The joint state it integrates is its own previous command (not the noisy measurement), so the
    commands are smooth. The commanded ee velocity is scaled down when its least-norm joint
    velocities would come close to the limits. When the QP has no solution (a sharp change of
    target), a second one slows the ee down along its current direction, and a third asks for
    the ee velocity of the joint brake (each joint decelerating at its acceleration limit), which
    the joints can deliver; when that fails too, or the target is not finite, the arm brakes so. ``status`` counts such steps (``[last status, non-finite targets, failed solves]``,
    status 0 ok, 1 no solution, 2 stuck, 3 bad target).

    As every JointCommandLayer, its output for a target set between two simulator steps takes
    effect at the next step. The commanded ee velocity is ``approach_gain`` times the distance to
    the (clipped) target, capped at ``max_ee_speed``, so that the arm slows down as it arrives.

    .. pydrake_system::

        name: DiffIkConstraintLayer
        input_ports:
        - ee_target
        - previous_command (optional)
        - enabled (optional)
        - strike_direction (optional)
        - strike_point (optional)
        - max_ee_speed (optional)
        output_ports:
        - command
        - status
    """

    def __init__(
        self,
        kind: str,
        control_period: float,
        config: DiffIkConfig = DiffIkConfig(),
        table: TableGeometry = TableGeometry(),
        name: str = "diff_ik",
    ):
        k = RobotKinematics(kind)
        solved = config.strike_posture_iterations.get(kind, 0) > 0
        super().__init__(
            name=name,
            input_name="ee_target",
            input_size=2,
            q_initial=k.spec.q_home,
            num_status=3,
            control_period=control_period,
            # the solved posture's [found; q] (found 0: none, the next strike starts afresh)
            num_memory=1 + k.n if solved else 0,
        )
        self._kin = k
        self._c = config
        # The strike's direction (x, y in R; zero or unconnected: none), for the posture pull.
        self._direction_port = self.DeclareVectorInputPort("strike_direction", 2)
        # The strike's contact point (the ee's x, y in R there; NaN or unconnected: none), where
        # the hitting posture is solved (strike_posture_iterations > 0).
        self._point_port = self.DeclareVectorInputPort("strike_point", 2)
        # A cap of the commanded ee speed for this step [m/s] below ``max_ee_speed`` (NaN or
        # unconnected: none): the hit skill's strike speed (HitConfig.max_strike_speed).
        self._speed_cap_port = self.DeclareVectorInputPort("max_ee_speed", 1)
        self._posture_search = (
            PostureSearch(
                iterations=config.strike_posture_iterations[kind], limit_fraction=config.position_limit_fraction
            )
            if solved
            else None
        )
        self._T = control_period
        self._n = n = k.n
        spec = k.spec
        self._spatial = n == 7  # the iiwa controls x, y and z; the planar arm x and y
        acc = spec.acceleration_limits
        params = DifferentialInverseKinematicsParameters(n, n)
        params.set_time_step(control_period)
        params.set_joint_position_limits(
            (config.position_limit_fraction * k.q_min, config.position_limit_fraction * k.q_max)
        )
        params.set_joint_velocity_limits(
            (-config.velocity_limit_fraction * k.v_max, config.velocity_limit_fraction * k.v_max)
        )
        params.set_joint_acceleration_limits(
            (-config.acceleration_limit_fraction * acc, config.acceleration_limit_fraction * acc)
        )
        params.set_nominal_joint_position(spec.q_home)
        params.set_joint_centering_gain(config.nominal_gain * np.eye(n))
        self._params = params
        r_m = spec.mallet_radius
        box_x_min, box_y_max = ee_box(table, r_m)
        self._x_min = box_x_min + config.table_margin
        self._x_max = BASE_X + table.half_length - r_m - 0.0065
        self._y_max = box_y_max - config.table_margin
        self._ee_height = spec.ee_height
        self._reach = config.reach[kind]
        self._max_ee_acceleration = config.max_ee_acceleration[kind]
        self._box_braking_limit = config.box_braking_limit[kind]
        self._posture_velocities = config.velocity_limit_fraction * k.v_max
        # State: [q command (n); dq command (n); last status; bad targets; failed solves], and with
        # a solved posture [found; posture (n)].

    @property
    def kinematics(self) -> RobotKinematics:
        return self._kin

    def Reset(self, context, q=None) -> None:
        """Holds ``q`` (default q_home) at rest."""
        super().Reset(context, self._kin.spec.q_home if q is None else np.asarray(q, float))

    def clip_target(self, target) -> np.ndarray:
        """The target moved into the reachable, allowed part of the table."""
        p = np.array([np.clip(target[0], self._x_min, self._x_max), np.clip(target[1], -self._y_max, self._y_max)])
        distance = np.hypot(p[0], p[1])
        if distance > self._reach:
            p *= self._reach / distance
            p[0] = max(p[0], self._x_min)
        return p

    def clip_target_along(self, ee, target) -> np.ndarray:
        """The point where the line from ``ee`` to ``target`` leaves the allowed part of the table
        (the target itself when inside): the ee keeps its heading to an outside target instead of
        turning toward ``clip_target``'s nearest allowed point. Within ``clip_along_min_run`` of
        that border, or with the ee itself outside it, ``clip_target`` (the ee slides along it)."""
        target = np.asarray(target, float)
        ee = np.asarray(ee, float)
        nearest = self.clip_target(target)
        if np.array_equal(nearest, target):
            return target
        if not np.allclose(self.clip_target(ee), ee, atol=1e-9, rtol=0.0):
            return nearest
        d = target - ee
        s = 1.0
        # A component under a picometre moves the point by less than that along its axis, and
        # its ratio would overflow (a denormal-sized target offset): it is left out.
        for axis, lo, hi in ((0, self._x_min, self._x_max), (1, -self._y_max, self._y_max)):
            if d[axis] > 1e-12:
                s = min(s, (hi - ee[axis]) / d[axis])
            elif d[axis] < -1e-12:
                s = min(s, (lo - ee[axis]) / d[axis])
        a, b, c = d @ d, 2.0 * (ee @ d), ee @ ee - self._reach**2  # |ee + s d| = reach
        if a > 0:
            s = min(s, (-b + math.sqrt(max(b * b - 4 * a * c, 0.0))) / (2 * a))
        s = max(s, 0.0)
        if s * math.sqrt(a) < self._c.clip_along_min_run:  # at the border already: slide along it
            return nearest
        return ee + s * d

    def brake(self, state: np.ndarray) -> np.ndarray:
        """The fallback: every joint decelerates at its acceleration limit toward rest."""
        n, T = self._n, self._T
        out = state.copy()
        v = state[n : 2 * n]
        v_next = np.sign(v) * np.maximum(0.0, np.abs(v) - T * self._params.get_joint_acceleration_limits()[1])
        out[:n] = np.clip(state[:n] + T * v_next, *self._params.get_joint_position_limits())
        out[n : 2 * n] = v_next
        return out

    def step_in_context(self, context, state: np.ndarray) -> np.ndarray:
        # Only while the layer is in use: a disabled one does not evaluate the strike direction
        # (the hit skill would compute it every step while another skill drives the arm).
        port = self._direction_port
        direction = port.Eval(context) if port.HasValue(context) else None
        point = None
        if self._posture_search is not None and self._point_port.HasValue(context):
            point = self._point_port.Eval(context)
        cap = None
        if self._speed_cap_port.HasValue(context):
            cap = float(self._speed_cap_port.Eval(context)[0])
        return self.step(state, self._input_port.Eval(context), direction, point, max_ee_speed=cap)

    def manipulability_gradient(self, q, direction) -> np.ndarray:
        """d |d^T J(q)|^2 / dq for the ee position Jacobian J and the unit planar ``direction``."""
        d = np.array([direction[0], direction[1], 0.0])[: 3 if self._spatial else 2]
        rows = d.shape[0]
        f0 = d @ self._kin.ee_jacobian(q)[:rows]
        m0 = float(f0 @ f0)
        h = 1e-6
        g = np.empty(self._n)
        for i in range(self._n):
            dq = q.copy()
            dq[i] += h
            f = d @ self._kin.ee_jacobian(dq)[:rows]
            g[i] = (float(f @ f) - m0) / h
        return g

    def strike_posture(self, memory, point, direction, q) -> np.ndarray:
        """The hitting posture for a contact at ``point`` (x, y; held inside the allowed table)
        along the unit ``direction``: the search continued from the posture in ``memory``
        ([found; q]), or from ``q`` when none was found yet."""
        p = self.clip_target(point)
        k, limits = self._kin, self._posture_velocities
        _, posture = hitting_posture(
            k,
            self._posture_search,
            np.array([p[0], p[1], self._ee_height]),
            lambda qq: strike_speed_measure(k, qq, direction, limits),
            memory[1:] if memory[0] > 0.5 else q,
        )
        return posture

    def step(
        self, state: np.ndarray, target: np.ndarray, direction=None, point=None, *, max_ee_speed=None
    ) -> np.ndarray:
        """The next state vector [q_cmd; dq_cmd; status...; memory...] for ``target`` (pure function of its
        arguments; ``direction``: the strike's, None for none; ``point``: its contact point, for
        the solved posture, None for none; ``max_ee_speed``: this step's cap of the ee speed
        [m/s], kept below the config's, None or NaN for the config's)."""
        c = self._c
        n = self._n
        cap = c.max_ee_speed
        if max_ee_speed is not None and max_ee_speed < cap:  # a NaN compares False
            if not max_ee_speed > 0.0:
                raise ValueError(f"{self.get_name()}: max_ee_speed must be > 0 [m/s] or NaN, got {max_ee_speed!r}")
            cap = max_ee_speed
        solved = self._posture_search is not None
        pull = (
            c.strike_posture_gain > 0
            and direction is not None
            and np.all(np.isfinite(direction))
            and np.hypot(direction[0], direction[1]) > 1e-6
            and np.all(np.isfinite(target))
        )
        use_point = solved and pull and point is not None and bool(np.all(np.isfinite(point)))
        if solved and not use_point:
            state = state.copy()
            state[2 * n + 3 :] = 0.0  # no strike: the next one solves its posture afresh
        if not pull:
            return self._step(state, target, cap)
        q = state[:n]
        d = np.asarray(direction, float) / np.hypot(direction[0], direction[1])
        memory = None
        if use_point:
            posture = self.strike_posture(state[2 * n + 3 :], point, d, q)
            memory = np.concatenate([[1.0], posture])
            offset = posture - q
            distance = np.linalg.norm(offset)
            nominal = q + offset * min(1.0, c.strike_posture_step / distance) if distance > 0 else posture
        else:
            g = self.manipulability_gradient(q, d)
            norm = np.linalg.norm(g)
            if norm < 1e-9:
                return self._step(state, target, cap)
            nominal = q + c.strike_posture_step * g / norm
        params = self._params
        params.set_nominal_joint_position(nominal)
        params.set_joint_centering_gain(c.strike_posture_gain * np.eye(self._n))
        try:
            out = self._step(state, target, cap)
        finally:
            params.set_nominal_joint_position(self._kin.spec.q_home)
            params.set_joint_centering_gain(c.nominal_gain * np.eye(self._n))
        if memory is not None:
            out[2 * n + 3 :] = memory
        return out

    def _step(self, state: np.ndarray, target: np.ndarray, max_ee_speed: float) -> np.ndarray:
        n, T, c, k = self._n, self._T, self._c, self._kin
        q, v = state[:n], state[n : 2 * n]
        if not np.all(np.isfinite(target)):
            out = self.brake(state)
            out[2 * n], out[2 * n + 1] = 3, state[2 * n + 1] + 1
            return out
        out = state.copy()
        ee = k.ee_position(q)
        goal = self.clip_target_along(ee[:2], target) if c.clip_along_line else self.clip_target(target)
        J_ee = k.ee_jacobian(q)
        rows = 3 if self._spatial else 2
        V = np.empty(rows)
        V[:2] = c.approach_gain * (goal - ee[:2])
        if self._spatial:
            V[2] = c.height_gain * (self._ee_height - ee[2]) / T
        speed = np.linalg.norm(V[:2])
        if speed > max_ee_speed:
            V[:2] *= max_ee_speed / speed
        # Turn and brake gradually: a velocity the joints' acceleration limits can reach.
        v_ee = J_ee[:2] @ v
        change = V[:2] - v_ee
        step = np.linalg.norm(change)
        if step > self._max_ee_acceleration * T:
            V[:2] = v_ee + change * (self._max_ee_acceleration * T / step)
        # Never toward a face of the box faster than allows stopping at it (nor past it in a step),
        # braking at a part of the ee acceleration cap: the joints' acceleration limits do not
        # always deliver the full cap (measured: a hit circling into our end's face at 0.66 m/s
        # braked at 2.5-6.5 m/s^2 and crossed it by 1.2 cm with the full 8 m/s^2).
        a = min(self._max_ee_acceleration * c.box_braking_fraction, self._box_braking_limit)
        for axis, lo, hi in ((0, self._x_min, self._x_max), (1, -self._y_max, self._y_max)):
            room = (hi - ee[axis]) if V[axis] > 0 else (ee[axis] - lo)
            room = max(room, 0.0)
            limit = min(room / T, np.sqrt(2 * a * room))
            V[axis] = np.clip(V[axis], -limit, limit)
        J = J_ee[:rows]
        # Keep clear of the joint velocity limits: at one, the straight-line task can turn infeasible.
        v_ls = np.linalg.lstsq(J, V, rcond=None)[0]
        ratio = np.max(np.abs(v_ls) / (c.speed_headroom * self._params.get_joint_velocity_limits()[1]))
        if ratio > 1:
            V[:2] /= ratio
        if k.num_links:
            heights = k.link_heights(q)
            low = heights < c.link_z_guard
            if np.any(low):
                J = np.vstack([J, k.link_height_jacobians(q)[low]])
                V = np.concatenate([V, c.link_gain * (c.link_z_goal - heights[low]) / T])
        result = DoDifferentialInverseKinematics(q, v, V, J, self._params)
        if result.status == DifferentialInverseKinematicsStatus.kNoSolutionFound:
            # Second try: slow down along the current direction, keeping the height and links.
            V_brake = V.copy()
            speed = np.linalg.norm(v_ee)
            V_brake[:2] = v_ee * (max(0.0, speed - self._max_ee_acceleration * T) / speed if speed > 0 else 0.0)
            result = DoDifferentialInverseKinematics(q, v, V_brake, J, self._params)
        if result.status == DifferentialInverseKinematicsStatus.kNoSolutionFound:
            # Third try: the task velocity of the joint brake itself, which the joints can deliver
            # (a stretched arm cannot always slow the ee along its line at the ee's rate).
            braked = self.brake(state)[n : 2 * n]
            result = DoDifferentialInverseKinematics(q, v, J @ braked, J, self._params)
            if (
                result.status != DifferentialInverseKinematicsStatus.kNoSolutionFound
                and result.joint_velocities is not None
            ):
                v_next = np.asarray(result.joint_velocities).reshape(-1)
                out[:n] = q + T * v_next
                out[n : 2 * n] = v_next
                out[2 * n] = 1
                return out
        if result.status == DifferentialInverseKinematicsStatus.kNoSolutionFound or result.joint_velocities is None:
            out = self.brake(state)
            out[2 * n], out[2 * n + 2] = 1, state[2 * n + 2] + 1
            return out
        v_next = np.asarray(result.joint_velocities).reshape(-1)
        out[:n] = q + T * v_next
        out[n : 2 * n] = v_next
        out[2 * n] = 2 if result.status == DifferentialInverseKinematicsStatus.kStuck else 0
        return out
