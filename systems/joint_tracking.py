"""JointTracking: plays back every robot's set-point table at 1 kHz through a PD with torque limits."""

import numpy as np
from pydrake.systems.framework import BasicVector, LeafSystem


class JointTracking(LeafSystem):
    """Joint-space PD tracking of the interpolated set-points, for all robots in one call.

    For robot r with set-point (q_sp, v_sp) at the current physics step::

        tau = clip(Kp (q_sp - q) + Kd v_sp + tau_ff, -tau_max, tau_max)

    where tau_ff is the table's inverse-dynamics feed-forward.

    The damping half of the PD, ``-Kd v``, is not computed here: the world adds Kd to the joints'
    damping, which the discrete plant integrates implicitly. That keeps the light iiwa wrist joints
    stable at a 1 ms step; an explicit ``-Kd v`` is not. The implicit term is not subject to the
    torque clip.

    This is the only Python system called at every physics step (a Python call costs about as much
    as the arithmetic), so it serves all robots with one read of the concatenated set-point tables
    (``setpoints``: the robots' CommandInterpolator outputs, in order, through a Multiplexer) and a
    few vectorised numpy operations.

    .. pydrake_system::

        name: JointTracking
        input_ports:
        - plant_state
        - setpoints
        output_ports:
        - actuation
    """

    def __init__(self, *, robots, num_plant_positions: int, num_plant_velocities: int,
                 num_actuators: int, steps: int, time_step: float):
        """
        Args:
            robots: one dict per robot, in the order of the set-point tables, with ``q_indices``
                (into the plant positions), ``actuator_indices`` (into the plant actuation
                vector), ``kp``, ``kd`` and ``tau_max`` arrays.
            num_plant_positions, num_plant_velocities: sizes of the plant state [q; v].
            num_actuators: size of the plant's actuation input.
            steps: physics steps per control period (each table has steps + 1 samples).
            time_step: physics step [s].
        """
        super().__init__()
        self.set_name("joint_tracking")
        self._steps = steps
        self._inv_dt = 1.0 / time_step
        rows = steps + 1
        # Index of every robot's q and v set-point for sample j in the concatenated tables.
        iq = [[] for _ in range(rows)]
        iv = [[] for _ in range(rows)]
        it = [[] for _ in range(rows)]
        offset = 0
        for r in robots:
            n = len(r["q_indices"])
            for j in range(rows):
                iq[j].extend(offset + 1 + j * n + np.arange(n))
                iv[j].extend(offset + 1 + (rows + j) * n + np.arange(n))
                it[j].extend(offset + 1 + (2 * rows + j) * n + np.arange(n))
            offset += 1 + 3 * rows * n
        # One gather per step: sample j's q, v and feed-forward set-points for all robots.
        self._iqv = [np.array(q + v + t) for q, v, t in zip(iq, iv, it)]
        self._num = len(iq[0])
        self._q = _as_slice(np.concatenate([r["q_indices"] for r in robots]))
        self._act = _as_slice(np.concatenate([r["actuator_indices"] for r in robots]))
        self._kp = np.concatenate([r["kp"] for r in robots]).astype(float)
        self._kd = np.concatenate([r["kd"] for r in robots]).astype(float)
        self._tau_max = np.concatenate([r["tau_max"] for r in robots]).astype(float)
        self._plant_state_port = self.DeclareVectorInputPort(
            "plant_state", num_plant_positions + num_plant_velocities)
        self._setpoints_port = self.DeclareVectorInputPort("setpoints", offset)
        self.DeclareVectorOutputPort("actuation", num_actuators, self._CalcActuation)

    def _CalcActuation(self, context, output: BasicVector):
        x = self._plant_state_port.Eval(context)
        table = self._setpoints_port.Eval(context)
        j = int((context.get_time() - table[0]) * self._inv_dt + 0.5)
        if j > self._steps:
            j = self._steps
        sp = table[self._iqv[j]]
        m = self._num
        u = self._kp * (sp[:m] - x[self._q]) + self._kd * sp[m:2 * m] + sp[2 * m:]
        np.maximum(u, -self._tau_max, out=u)
        np.minimum(u, self._tau_max, out=u)
        output.get_mutable_value()[self._act] = u


def _as_slice(indices) -> slice | np.ndarray:
    """A slice equal to ``indices`` when they are consecutive, else the index array itself."""
    indices = np.asarray(indices, int)
    if len(indices) and np.array_equal(indices, np.arange(indices[0], indices[0] + len(indices))):
        return slice(int(indices[0]), int(indices[0]) + len(indices))
    return indices
