"""SkillController: the shared shape of the hierarchical agent's skills (one LeafSystem each)."""

import numpy as np
from pydrake.systems.framework import BasicVector, LeafSystem

from .observation_builder import agent_state_layout
from .skill import Skill
from .tickets import declare_value_cache


class AgentStateView:
    """Named slices of the unscaled agent state (``ObservationBuilder.agent_state_raw``)."""

    def __init__(self, num_joints: int):
        n = num_joints
        self.n = n
        self.size = len(agent_state_layout(n))
        self._q = slice(4, 4 + n)
        self._dq = slice(4 + n, 4 + 2 * n)
        self._ee = slice(4 + 2 * n, 6 + 2 * n)
        self._v_ee = slice(6 + 2 * n, 8 + 2 * n)
        self._contact = 8 + 2 * n

    def puck(self, s):
        return s[0:2]

    def puck_velocity(self, s):
        return s[2:4]

    def q(self, s):
        return s[self._q]

    def dq(self, s):
        return s[self._dq]

    def ee(self, s):
        return s[self._ee]

    def ee_velocity(self, s):
        return s[self._v_ee]

    def contact(self, s) -> bool:
        return bool(s[self._contact] > 0.5)


class SkillController(LeafSystem):
    """Base of the skills: runs while its Skill is active, restarts each time it becomes active
    and when the FSM keeps it after it was done.

    Inputs: ``agent_state`` (the ObservationBuilder's unscaled state) and ``active_skill`` (the
    SkillFsm's output; left unconnected, the skill is always active, as in a training rig).
    Outputs: the skill's command (``ee_target`` for the DiffIkConstraintLayer, or ``action`` for
    the AtacomLayer) and ``done`` (1 when the skill has finished).

    State: ``[active, steps, memory..., output...]``, where ``steps`` counts the control steps of the
    current phase (the output part is the last active step's: an idle skill's update stores
    nothing). As in the layers, the outputs are computed from the stored state of the previous
    step and the current inputs, and the periodic update stores the result, so a skill activated
    in this step acts in this step. ``done`` reads only the stored state and the agent state: it
    is what the SkillFsm uses to decide this step's skill, and it cannot depend on that decision.

    Subclasses implement ``start`` (memory at activation), ``act`` (memory, steps, state) ->
    (memory, steps, output), ``idle_output`` (output while inactive) and ``finished``.

    .. pydrake_system::

        name: SkillController
        input_ports:
        - agent_state
        - active_skill
        output_ports:
        - ee_target or action
        - done
    """

    def __init__(
        self,
        skill: Skill,
        *,
        num_joints: int,
        output_name: str,
        output_size: int,
        memory_size: int,
        control_period: float,
        name: str,
    ):
        super().__init__()
        self.set_name(name)
        self.skill = Skill(skill)
        self.view = AgentStateView(num_joints)
        self._T = control_period
        self._memory = memory_size
        self._output_size = output_size
        self._state_port = self.DeclareVectorInputPort("agent_state", self.view.size)
        self._active_port = self.DeclareVectorInputPort("active_skill", 1)
        self._index = self.DeclareDiscreteState(np.zeros(2 + memory_size + output_size))
        self.DeclarePeriodicDiscreteUpdateEvent(control_period, 0.0, self._Update)
        # Computed once per step (a cache entry on inputs, state and parameters); the output and
        # the update read it.
        self._next_cache = declare_value_cache(
            self, "next_state", np.zeros(2 + memory_size + output_size), self._next_value
        )
        self._command_port = self.DeclareVectorOutputPort(output_name, output_size, self._CalcOutput)
        self._done_port = self.DeclareVectorOutputPort(
            "done", 1, self._CalcDone, prerequisites_of_calc={self._state_port.ticket(), self.all_state_ticket()}
        )

    # ---------------------------------------------------------------- subclass interface

    def start(self, s: np.ndarray) -> np.ndarray:
        return np.zeros(self._memory)

    def act(self, memory: np.ndarray, steps: int, s: np.ndarray):
        raise NotImplementedError

    def idle_output(self, s: np.ndarray) -> np.ndarray:
        raise NotImplementedError

    def finished(self, memory: np.ndarray, steps: int, s: np.ndarray) -> bool:
        raise NotImplementedError

    # ---------------------------------------------------------------- mechanics

    @property
    def control_period(self) -> float:
        return self._T

    def Reset(self, context) -> None:
        """Inactive; the next activation starts afresh."""
        context.SetDiscreteState(self._index, np.zeros(2 + self._memory + self._output_size))

    def is_active(self, context) -> bool:
        if not self._active_port.HasValue(context):
            return True
        return int(round(self._active_port.Eval(context)[0])) == int(self.skill)

    def get_command_output_port(self):
        """The skill's command (``ee_target`` or ``action``)."""
        return self._command_port

    def next_state(self, context) -> np.ndarray:
        """The state the periodic update stores at this step (cached; do not modify)."""
        return self._next_cache.Eval(context)

    def memory(self, context) -> np.ndarray:
        """The stored memory (for tests and logging)."""
        x = context.get_discrete_state(self._index).get_value()
        return x[2 : 2 + self._memory].copy()

    def _next(self, context) -> np.ndarray:
        x = context.get_discrete_state(self._index).get_value()
        s = self._state_port.Eval(context)
        if not self.is_active(context):
            return np.concatenate([[0.0, 0.0], x[2 : 2 + self._memory], self.idle_output(s)])
        # A skill that the FSM keeps after it said done (the switcher proposed it again) starts
        # afresh, as the FSM's transition documents; it used to carry on from its finished
        # memory for as long as the proposal stood: a prepare that had retreated stayed put, a
        # hit that had struck held the ee, a strike past its meeting kept its last aim point.
        # Without an FSM (a training rig, ``active_skill`` unconnected) the episode owns the
        # skill's end. ``done`` is the FSM's own input (cached: evaluated once per step).
        if x[0] < 0.5 or (self._active_port.HasValue(context) and self._done_port.Eval(context)[0] > 0.5):
            memory, steps = self.start(s), 0
        else:
            memory, steps = x[2 : 2 + self._memory].copy(), int(x[1])
        memory, steps, output = self.act(memory, steps, s)
        return np.concatenate([[1.0, float(steps)], memory, output])

    def _next_value(self, context) -> np.ndarray:
        return np.array(self._next(context), dtype=float)

    def _Update(self, context, discrete_state):
        # Idle at the last step and still idle: the update would store the same flags and memory
        # (only the idle output, which nothing reads from the state), so the step's idle skills
        # leave their state as it is and skip computing it.
        if context.get_discrete_state(self._index).get_value()[0] < 0.5 and not self.is_active(context):
            return
        discrete_state.set_value(self._index, self._next_cache.Eval(context))

    def _CalcOutput(self, context, output: BasicVector):
        output.SetFromVector(self._next_cache.Eval(context)[2 + self._memory :])

    def _CalcDone(self, context, output: BasicVector):
        x = context.get_discrete_state(self._index).get_value()
        done = x[0] > 0.5 and self.finished(x[2 : 2 + self._memory], int(x[1]), self._state_port.Eval(context))
        output.SetFromVector([float(done)])
