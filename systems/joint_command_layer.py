"""JointCommandLayer: the shared shape of the safety layers (an agent input to world commands)."""

import numpy as np
from pydrake.systems.framework import BasicVector, LeafSystem

from .tickets import declare_value_cache


class JointCommandLayer(LeafSystem):
    """Base of the layers that turn an agent's input into ``[q_des; dq_des]`` every control step.

    The layer's state is ``[q_cmd; dq_cmd; status...; memory...]``: it integrates its own previous
    command; ``memory`` (``num_memory`` entries, zero at a reset, not an output) is what a layer
    carries from step to step besides.
    Subclasses implement :meth:`step` (state, input) -> next state, a pure function. The outputs
    ``command`` and ``status`` are that next state, computed from the stored state of the previous
    step and the current input; the periodic update stores it. So a command for an input set
    between two simulator steps reaches the world at the next step, not one step later.

    An optional input ``previous_command`` (``[q; dq]``) replaces the integrated joint state when
    it is connected: an agent that switches between layers feeds each layer the command that was
    actually sent, so the layer it switches to continues from there without a jump. An optional
    input ``enabled`` (1 or 0) skips the work while the layer is not the one in use: a disabled
    layer outputs that previous command unchanged.

    .. pydrake_system::

        name: JointCommandLayer
        input_ports:
        - <input> (ee_target or action)
        - previous_command (optional)
        - enabled (optional)
        output_ports:
        - command
        - status
    """

    def __init__(
        self,
        *,
        name: str,
        input_name: str,
        input_size: int,
        q_initial,
        num_status: int,
        control_period: float,
        num_memory: int = 0,
    ):
        super().__init__()
        self.set_name(name)
        self._n = n = len(q_initial)
        self._num_status = num_status
        self._num_memory = num_memory
        self._input_port = self.DeclareVectorInputPort(input_name, input_size)
        self._previous_port = self.DeclareVectorInputPort("previous_command", 2 * n)
        self._enabled_port = self.DeclareVectorInputPort("enabled", 1)
        self._index = self.DeclareDiscreteState(self.initial_state(q_initial))
        self.DeclarePeriodicDiscreteUpdateEvent(control_period, 0.0, self._Update)
        # The next state is computed once per step: the outputs and the update read this cache
        # entry, whose value the Context keeps until an input, the state or a parameter changes.
        self._next_cache = declare_value_cache(
            self, "next_state", np.zeros(2 * n + num_status + num_memory), self._next_value
        )
        self.DeclareVectorOutputPort("command", 2 * n, self._CalcCommand)
        self.DeclareVectorOutputPort("status", num_status, self._CalcStatus)

    def step(self, state: np.ndarray, value: np.ndarray) -> np.ndarray:
        raise NotImplementedError

    def Reset(self, context, q) -> None:
        """Holds ``q`` at rest and clears the status."""
        context.SetDiscreteState(self._index, self.initial_state(q))

    def initial_state(self, q) -> np.ndarray:
        """The state of a layer holding ``q`` at rest, status cleared."""
        return np.concatenate([q, np.zeros(self._n + self._num_status + self._num_memory)])

    def _next(self, context) -> np.ndarray:
        state = context.get_discrete_state(self._index).get_value()
        if self._previous_port.HasValue(context):
            state = state.copy()
            state[: 2 * self._n] = self._previous_port.Eval(context)
        if self._enabled_port.HasValue(context) and self._enabled_port.Eval(context)[0] < 0.5:
            return state
        return self.step_in_context(context, state)

    def step_in_context(self, context, state: np.ndarray) -> np.ndarray:
        """:meth:`step` with this step's input (called only while the layer is in use; a layer
        with more inputs reads them here)."""
        return self.step(state, self._input_port.Eval(context))

    def _next_value(self, context) -> np.ndarray:
        return np.array(self._next(context), dtype=float)

    def next_state(self, context) -> np.ndarray:
        """The state the periodic update stores at this step (cached; do not modify)."""
        return self._next_cache.Eval(context)

    def _Update(self, context, discrete_state):
        discrete_state.set_value(self._index, self._next_cache.Eval(context))

    def _CalcCommand(self, context, output: BasicVector):
        output.SetFromVector(self._next_cache.Eval(context)[: 2 * self._n])

    def _CalcStatus(self, context, output: BasicVector):
        output.SetFromVector(self._next_cache.Eval(context)[2 * self._n : 2 * self._n + self._num_status])
