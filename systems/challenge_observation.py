"""ChallengeObservation: one robot's observation in the challenge's layout (SPEC section 5)."""

import numpy as np
from pydrake.systems.framework import BasicVector, LeafSystem

from .robot_frame import RobotFrame


class ChallengeObservation(LeafSystem):
    """``[puck x, y, yaw, x_dot, y_dot, yaw_rate, q, dq]`` in the robot's own frame R.

    The puck comes from the plant in the table frame and is converted once, here. ``dq`` is the
    filtered joint velocity (the world's 1 kHz EMA), as the challenge observes it. Noise is not this
    system's business: the NoiseInjector of the agent side adds it.

    .. pydrake_system::

        name: ChallengeObservation
        input_ports:
        - puck_state
        - robot_state
        - filtered_velocity
        output_ports:
        - observation
    """

    def __init__(self, frame: RobotFrame, num_joints: int):
        super().__init__()
        self.set_name(f"{frame.side}_observation")
        self._frame = frame
        self._n = num_joints
        self._puck_port = self.DeclareVectorInputPort("puck_state", 6)
        self._state_port = self.DeclareVectorInputPort("robot_state", 2 * num_joints)
        self._dq_port = self.DeclareVectorInputPort("filtered_velocity", num_joints)
        self.DeclareVectorOutputPort("observation", 6 + 2 * num_joints, self._Calc)

    def _Calc(self, context, output: BasicVector):
        puck = self._frame.puck_to_robot(self._puck_port.Eval(context))
        q = self._state_port.Eval(context)[: self._n]
        output.SetFromVector(np.concatenate([puck, q, self._dq_port.Eval(context)]))
