"""SkillFsm: which skill drives the robot; Home between any two skills (SPEC section 11)."""

from pydrake.common.value import AbstractValue
from pydrake.systems.framework import BasicVector, LeafSystem

from .skill import Skill


def next_skill(current: Skill, proposal: Skill, done: bool, urgent=(Skill.DEFEND, Skill.COUNTER_ATTACK)) -> Skill:
    """The FSM's transition.

    - A skill that is not done keeps the robot, except Home, which yields at once to an ``urgent``
      proposal (a fast puck does not wait for the arm to be home).
    - A finished skill hands over to the proposal if it is Home, itself (it restarts), or if the
      finished skill is Home; any other proposal goes through Home first.
    """
    if not done:
        if current == Skill.HOME and proposal in urgent:
            return proposal
        return current
    if current == Skill.HOME or proposal in (Skill.HOME, current):
        return proposal
    return Skill.HOME


class SkillFsm(LeafSystem):
    """Holds the active Skill (an Enum in abstract state) and steps it every control period.

    Inputs: ``proposal`` ([Skill]) and ``done`` (per Skill) from the TaskSwitcher. Output
    ``active_skill`` ([Skill]) is the transition applied to the stored skill with the current
    inputs (so an agent reading it between two simulator steps sees this step's decision); the
    periodic update stores it. ``Reset`` makes Home active.

    .. pydrake_system::

        name: SkillFsm
        input_ports:
        - proposal
        - done
        output_ports:
        - active_skill
    """

    def __init__(self, control_period: float, urgent=(Skill.DEFEND, Skill.COUNTER_ATTACK), name: str = "skill_fsm"):
        super().__init__()
        self.set_name(name)
        self._urgent = tuple(urgent)
        self._proposal_port = self.DeclareVectorInputPort("proposal", 1)
        self._done_port = self.DeclareVectorInputPort("done", len(Skill))
        self._index = self.DeclareAbstractState(AbstractValue.Make(Skill.HOME))
        self.DeclarePeriodicUnrestrictedUpdateEvent(control_period, 0.0, self._Update)
        self.DeclareVectorOutputPort("active_skill", 1, self._CalcActive)

    def Reset(self, context, skill: Skill = Skill.HOME) -> None:
        context.get_mutable_abstract_state(self._index).set_value(Skill(skill))

    def current(self, context) -> Skill:
        return context.get_abstract_state(self._index).get_value()

    def _next(self, context) -> Skill:
        current = self.current(context)
        proposal = Skill(int(round(self._proposal_port.Eval(context)[0])))
        done = self._done_port.Eval(context)[int(current)] > 0.5
        return next_skill(current, proposal, done, self._urgent)

    def _Update(self, context, state):
        state.get_mutable_abstract_state(self._index).set_value(self._next(context))

    def _CalcActive(self, context, output: BasicVector):
        output.SetFromVector([float(self._next(context))])
