"""ChallengeObservation: one robot's observation in the challenge's layout (SPEC section 5)."""

import numpy as np
from pydrake.common.value import Value
from pydrake.math import RigidTransform
from pydrake.systems.framework import BasicVector, LeafSystem

from .robot_frame import BASE_X, RobotFrame, wrap_angle

OPPONENT_EE_SIZE = 3  # the opponent's ee position (x, y, z) in the observer's frame


def observation_layouts(kind: str, num_joints: int) -> tuple[int, ...]:
    """The observation lengths an agent of ``kind`` accepts: 6 + 2n, and for the iiwa also
    6 + 2n + 3 (the two-robot layout, SPEC section 5)."""
    base = 6 + 2 * num_joints
    return (base, base + OPPONENT_EE_SIZE) if kind == "iiwa" else (base,)


def split_observation(observation, kind: str, num_joints: int) -> tuple[np.ndarray, np.ndarray]:
    """(the 6 + 2n puck and joint entries, the opponent's ee position or NaN (3)) of an observation
    in either of the layouts of :func:`observation_layouts`; any other length raises ValueError."""
    observation = np.asarray(observation, float)
    base = 6 + 2 * num_joints
    if observation.ndim != 1 or observation.shape[0] not in observation_layouts(kind, num_joints):
        n = num_joints
        expected = f"{base} (puck 6, q {n}, dq {n})"
        if kind == "iiwa":
            expected += f" or {base + OPPONENT_EE_SIZE} (the same plus the opponent's ee position 3)"
        robot = "the iiwa" if kind == "iiwa" else f"the {kind} arm"
        raise ValueError(
            f"expected {expected} values for {robot} (SPEC section 5 layout), got shape {observation.shape}"
        )
    if observation.shape[0] == base:
        return observation, np.full(OPPONENT_EE_SIZE, np.nan)
    return observation[:base], observation[base:]


class ChallengeObservation(LeafSystem):
    """``[puck x, y, yaw, x_dot, y_dot, yaw_rate, q, dq]`` in the robot's own frame R, and in a
    two-robot iiwa world the opponent's ee position (x, y, z) in R appended.

    The puck comes from the plant in the table frame and is converted once, here. ``dq`` is the
    filtered joint velocity (the world's 1 kHz EMA), as the challenge observes it. The opponent's
    ee is read from the plant's body poses (already computed for the impact law), so it costs one
    pose product. Noise is not this system's business: the NoiseInjector of the agent side adds it.

    .. pydrake_system::

        name: ChallengeObservation
        input_ports:
        - puck_state
        - robot_state
        - filtered_velocity
        - body_poses (only with an opponent)
        output_ports:
        - observation
    """

    def __init__(self, frame: RobotFrame, num_joints: int, opponent_ee: tuple | None = None):
        """``opponent_ee``: (body index, ee position in that body's frame) of the other robot's ee
        frame in the world's plant; the observation then has 3 more entries."""
        super().__init__()
        self.set_name(f"{frame.side}_observation")
        self._frame = frame
        self._sign, self._yaw = frame.sign, frame.yaw
        self._n = num_joints
        self._poses_port = None
        self._puck_port = self.DeclareVectorInputPort("puck_state", 6)
        self._state_port = self.DeclareVectorInputPort("robot_state", 2 * num_joints)
        self._dq_port = self.DeclareVectorInputPort("filtered_velocity", num_joints)
        size = 6 + 2 * num_joints
        self._opponent = None
        if opponent_ee is not None:
            body_index, p_BE = opponent_ee
            self._opponent = (int(body_index), np.asarray(p_BE, float).copy())
            self._poses_port = self.DeclareAbstractInputPort("body_poses", Value[list[RigidTransform]]([]))
            size += OPPONENT_EE_SIZE
        self.DeclareVectorOutputPort("observation", size, self._Calc)

    @property
    def has_opponent(self) -> bool:
        return self._opponent is not None

    def _Calc(self, context, output: BasicVector):
        # Written into the output in place (RobotFrame.puck_to_robot's arithmetic, entry by entry).
        out = output.get_mutable_value()
        x, y, yaw, vx, vy, w = self._puck_port.Eval(context).tolist()
        k, n = self._sign, self._n
        out[0:6] = (k * x + BASE_X, k * y, wrap_angle(yaw - self._yaw), k * vx, k * vy, w)
        out[6 : 6 + n] = self._state_port.Eval(context)[:n]
        out[6 + n : 6 + 2 * n] = self._dq_port.Eval(context)
        if self._opponent is not None:
            body_index, p_BE = self._opponent
            out[6 + 2 * n :] = self._frame.point_to_robot(self._poses_port.Eval(context)[body_index].multiply(p_BE))
