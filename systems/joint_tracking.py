"""JointTracking: plays back every robot's set-point table at 1 kHz through a PD with torque limits."""

import numpy as np
from pydrake.systems.framework import BasicVector, LeafSystem


class JointTracking(LeafSystem):
    """Joint-space PD tracking of the interpolated set-points, for all robots in one call.

    For robot r with set-point (q_sp, v_sp) and feed-forward tau_ff at the current physics step::

        tau = clip(Kp (q_sp - q) + Kd v_sp + tau_ff, -tau_max, tau_max)

    The part that does not depend on the measured q, ``f = Kp q_sp + Kd v_sp + tau_ff``, comes
    precomputed for every sample of the control period (the CommandInterpolators' ``tracking_feed``,
    concatenated by a Multiplexer as ``tracking_feeds``); here only ``f - Kp q`` and the clip remain.
    The damping half of the PD, ``-Kd v``, is not computed here: the world adds Kd to the joints'
    damping, which the discrete plant integrates implicitly. That keeps the light iiwa wrist joints
    stable at a 1 ms step; an explicit ``-Kd v`` is not. The implicit term is not subject to the
    torque clip.

    This is the only Python system called at every physics step (a Python call costs about as much
    as the arithmetic), so it serves all robots with one read and a few vectorised numpy operations.

    .. pydrake_system::

        name: JointTracking
        input_ports:
        - plant_state
        - tracking_feeds
        output_ports:
        - actuation
    """

    def __init__(
        self,
        *,
        robots,
        num_plant_positions: int,
        num_plant_velocities: int,
        num_actuators: int,
        steps: int,
        time_step: float,
    ):
        """
        Args:
            robots: one dict per robot, in the order of the feeds, with ``q_indices`` (into the
                plant positions), ``actuator_indices`` (into the plant actuation vector), ``kp``
                and ``tau_max`` arrays.
            num_plant_positions, num_plant_velocities: sizes of the plant state [q; v].
            num_actuators: size of the plant's actuation input.
            steps: physics steps per control period (each feed has steps + 1 samples).
            time_step: physics step [s].
        """
        super().__init__()
        self.set_name("joint_tracking")
        self._steps = steps
        self._inv_dt = 1.0 / time_step
        rows = steps + 1
        # Index of every robot's feed for sample j in the concatenated feeds.
        index = [[] for _ in range(rows)]
        offset = 0
        for r in robots:
            n = len(r["q_indices"])
            for j in range(rows):
                index[j].extend(offset + 1 + j * n + np.arange(n))
            offset += 1 + rows * n
        self._index = [np.array(i) for i in index]
        self._q = _as_slice(np.concatenate([r["q_indices"] for r in robots]))
        self._act = _as_slice(np.concatenate([r["actuator_indices"] for r in robots]))
        self._kp = np.concatenate([r["kp"] for r in robots]).astype(float)
        self._tau_max = np.concatenate([r["tau_max"] for r in robots]).astype(float)
        self._tau_min = -self._tau_max
        self._plant_state_port = self.DeclareVectorInputPort("plant_state", num_plant_positions + num_plant_velocities)
        self._feeds_port = self.DeclareVectorInputPort("tracking_feeds", offset)
        self.DeclareVectorOutputPort("actuation", num_actuators, self._CalcActuation)

    def _CalcActuation(self, context, output: BasicVector):
        x = self._plant_state_port.Eval(context)
        feeds = self._feeds_port.Eval(context)
        j = int((context.get_time() - feeds[0]) * self._inv_dt + 0.5)
        if j > self._steps:
            j = self._steps
        u = feeds[self._index[j]] - self._kp * x[self._q]
        np.maximum(u, self._tau_min, out=u)
        np.minimum(u, self._tau_max, out=u)
        output.get_mutable_value()[self._act] = u


def _as_slice(indices) -> slice | np.ndarray:
    """A slice equal to ``indices`` when they are consecutive, else the index array itself."""
    indices = np.asarray(indices, int)
    if len(indices) and np.array_equal(indices, np.arange(indices[0], indices[0] + len(indices))):
        return slice(int(indices[0]), int(indices[0]) + len(indices))
    return indices
