"""ObservationBuilder: the agent state of the skills, scaled to [-1, 1] (SPEC section 5)."""

import dataclasses

import numpy as np
from pydrake.systems.framework import BasicVector, LeafSystem

from .robot_frame import BASE_X
from .robot_kinematics import RobotKinematics
from .table_geometry import TableGeometry
from .tickets import untimed


@dataclasses.dataclass(frozen=True)
class ObservationBounds:
    """The ranges that map to [-1, 1]; values outside are clipped. Frames: the robot frame R."""

    puck_speed: float = 5.0  # |x_dot|, |y_dot| of the puck [m/s] (the hardest curriculum level)
    ee_speed: float = 2.0  # |x_dot|, |y_dot| of the ee [m/s] (the joint limits cap it near 1.5)
    contact_margin: float = 0.02  # [m] beyond touching that still counts as the mallet's contact


def agent_state_layout(n: int) -> list[str]:
    """Names of the agent state's entries, in order."""
    return (
        ["puck_x", "puck_y", "puck_vx", "puck_vy"]
        + [f"q{i + 1}" for i in range(n)]
        + [f"dq{i + 1}" for i in range(n)]
        + ["ee_x", "ee_y", "ee_vx", "ee_vy", "collision"]
    )


def agent_state_bounds(
    kinematics: RobotKinematics, bounds: ObservationBounds = ObservationBounds(), table: TableGeometry = TableGeometry()
) -> tuple[np.ndarray, np.ndarray]:
    """(lower, upper) of the agent state's entries: the ranges mapped onto [-1, 1]."""
    k = kinematics
    L, W = table.half_length, table.half_width
    lo = np.concatenate(
        [
            [BASE_X - L, -W, -bounds.puck_speed, -bounds.puck_speed],
            k.q_min,
            -k.v_max,
            [BASE_X - L, -W, -bounds.ee_speed, -bounds.ee_speed, 0.0],
        ]
    )
    hi = np.concatenate(
        [
            [BASE_X + L, W, bounds.puck_speed, bounds.puck_speed],
            k.q_max,
            k.v_max,
            [BASE_X + L, W, bounds.ee_speed, bounds.ee_speed, 1.0],
        ]
    )
    return lo, hi


def scale_agent_state(raw, lower, upper) -> np.ndarray:
    """The agent state mapped onto [-1, 1] (clipped)."""
    return np.clip(2.0 * (np.asarray(raw) - lower) / (upper - lower) - 1.0, -1.0, 1.0)


class ObservationBuilder(LeafSystem):
    """Builds ``[p_puck, v_puck, q, dq, p_ee, v_ee, collision_flag]`` for one robot's skills.

    - The puck comes from the PuckKalmanFilter (``puck_estimate``: x, y, x_dot, y_dot, yaw, rate).
    - q and dq are the (noisy) measured ones of ``observation``, or, with
      ``use_commanded_joints``, the agent's own previous command ``[q_des; dq_des]`` (the seed's
      switch: the command is free of measurement noise and, with good tracking, close to the state).
    - p_ee and v_ee come from forward kinematics of q and J(q) dq.
    - ``collision_flag`` is 1 in a step where the mallet touches the puck (centre distance at most
      the two radii plus ``contact_margin``), else 0.

    Scaling (``agent_state``): puck x over the table's length in R ([1.51 - 0.974, 1.51 + 0.974]),
    puck and ee y over its width ([-0.519, 0.519]), velocities over +-``puck_speed`` and
    +-``ee_speed``, q over the joint limits, dq over the velocity limits, the flag {0, 1} to {-1, 1};
    all clipped to [-1, 1]. ``agent_state_raw`` is the same vector unscaled, and
    ``challenge_observation`` the SPEC section 5 layout with the filtered puck.

    .. pydrake_system::

        name: ObservationBuilder
        input_ports:
        - observation
        - puck_estimate
        - previous_command
        output_ports:
        - agent_state
        - agent_state_raw
        - challenge_observation
    """

    def __init__(
        self,
        kind: str,
        *,
        use_commanded_joints: bool = False,
        bounds: ObservationBounds = ObservationBounds(),
        table: TableGeometry = TableGeometry(),
        name: str = "observation_builder",
    ):
        super().__init__()
        self.set_name(name)
        self._kin = k = RobotKinematics(kind)
        self._n = n = k.n
        self._commanded = use_commanded_joints
        self._contact = table.puck_radius + k.spec.mallet_radius + bounds.contact_margin
        self.lower, self.upper = lo, hi = agent_state_bounds(k, bounds, table)
        size = len(lo)
        self._obs_port = self.DeclareVectorInputPort("observation", 6 + 2 * n)
        self._puck_port = self.DeclareVectorInputPort("puck_estimate", 6)
        self._command_port = self.DeclareVectorInputPort("previous_command", 2 * n)
        self.DeclareVectorOutputPort("agent_state", size, self._CalcScaled, prerequisites_of_calc=untimed(self))
        # The scaled state reads the raw one's cached value: an env reads both every step.
        self._raw_port = self.DeclareVectorOutputPort(
            "agent_state_raw", size, self._CalcRaw, prerequisites_of_calc=untimed(self)
        )
        self.DeclareVectorOutputPort(
            "challenge_observation", 6 + 2 * n, self._CalcChallenge, prerequisites_of_calc=untimed(self)
        )

    @property
    def kinematics(self) -> RobotKinematics:
        return self._kin

    def scale(self, raw: np.ndarray) -> np.ndarray:
        return scale_agent_state(raw, self.lower, self.upper)

    def unscale(self, scaled: np.ndarray) -> np.ndarray:
        return self.lower + 0.5 * (np.asarray(scaled) + 1.0) * (self.upper - self.lower)

    def raw(self, context) -> np.ndarray:
        n = self._n
        puck = self._puck_port.Eval(context)
        if self._commanded:
            command = self._command_port.Eval(context)
            q, dq = command[:n], command[n:]
        else:
            obs = self._obs_port.Eval(context)
            q, dq = obs[6 : 6 + n], obs[6 + n : 6 + 2 * n]
        ee = self._kin.ee_position(q)
        v_ee = self._kin.ee_jacobian(q) @ dq
        touching = float(np.hypot(puck[0] - ee[0], puck[1] - ee[1]) <= self._contact)
        return np.concatenate([puck[0:4], q, dq, ee[0:2], v_ee[0:2], [touching]])

    def _CalcScaled(self, context, output: BasicVector):
        output.SetFromVector(self.scale(self._raw_port.Eval(context)))

    def _CalcRaw(self, context, output: BasicVector):
        output.SetFromVector(self.raw(context))

    def _CalcChallenge(self, context, output: BasicVector):
        obs = self._obs_port.Eval(context)
        puck = self._puck_port.Eval(context)
        output.SetFromVector(np.concatenate([puck[[0, 1, 4, 2, 3, 5]], obs[6:]]))
