"""SkillFsm: which skill drives the robot; Home between any two skills (SPEC section 11), Guard
counting as Home's stance."""

from pydrake.systems.framework import BasicVector, LeafSystem

from .skill import Skill
from .tickets import untimed

# The skills that wait for the puck rather than act on it: Home, and Guard, home's stance moved
# onto the puck's line in front of our goal, entered only from Home, with the null space held
# toward q_home. Any skill may follow either.
WAITING = (Skill.HOME, Skill.GUARD)


def next_skill(current: Skill, proposal: Skill, done: bool, urgent=(Skill.DEFEND, Skill.COUNTER_ATTACK)) -> Skill:
    """The FSM's transition.

    - A skill that is not done keeps the robot, except a waiting one (Home, Guard), which yields at
      once to an ``urgent`` proposal (a fast puck does not wait for the arm to be home).
    - A finished skill hands over to the proposal if it is Home, itself (it restarts), or if the
      finished skill is a waiting one; any other proposal goes through Home first (Guard too, so
      that it starts from home).
    """
    if not done:
        if current in WAITING and proposal in urgent:
            return proposal
        return current
    if current in WAITING or proposal in (Skill.HOME, current):
        return proposal
    return Skill.HOME


def done_port_name(skill: Skill) -> str:
    """The SkillFsm's input for ``skill``'s done flag."""
    return f"{Skill(skill).name.lower()}_done"


class SkillFsm(LeafSystem):
    """Holds the active Skill and steps it every control period.

    The Skill (an IntEnum) is kept as a one-entry discrete state, not as abstract state: Drake
    applies unrestricted (abstract) updates before the discrete ones of the same time, so the skills
    and layers updating after it would see the next decision instead of the one that produced this
    step's command, and recompute their outputs. With a discrete state all updates of a step read
    the same Context.

    Inputs: ``proposal`` ([Skill]) from the TaskSwitcher and ``<skill>_done`` ([0 or 1]) from each
    skill; a step reads only the current skill's (the others are never evaluated, so an idle skill
    does no work for it). Output
    ``active_skill`` ([Skill]) is the transition applied to the stored skill with the current
    inputs (so an agent reading it between two simulator steps sees this step's decision); the
    periodic update stores it. ``Reset`` makes Home active.

    .. pydrake_system::

        name: SkillFsm
        input_ports:
        - proposal
        - home_done
        - hit_done
        - prepare_done
        - defend_done
        - counter_attack_done
        - guard_done
        output_ports:
        - active_skill
    """

    def __init__(self, control_period: float, urgent=(Skill.DEFEND, Skill.COUNTER_ATTACK), name: str = "skill_fsm"):
        super().__init__()
        self.set_name(name)
        self._urgent = tuple(urgent)
        self._proposal_port = self.DeclareVectorInputPort("proposal", 1)
        self._done_ports = [self.DeclareVectorInputPort(done_port_name(skill), 1) for skill in Skill]
        self._index = self.DeclareDiscreteState([float(Skill.HOME)])
        self.DeclarePeriodicDiscreteUpdateEvent(control_period, 0.0, self._Update)
        self.DeclareVectorOutputPort("active_skill", 1, self._CalcActive, prerequisites_of_calc=untimed(self))

    def Reset(self, context, skill: Skill = Skill.HOME) -> None:
        context.SetDiscreteState(self._index, [float(Skill(skill))])

    def current(self, context) -> Skill:
        return Skill(int(round(context.get_discrete_state(self._index).get_value()[0])))

    def _next(self, context) -> Skill:
        current = self.current(context)
        proposal = Skill(int(round(self._proposal_port.Eval(context)[0])))
        done = self._done_ports[int(current)].Eval(context)[0] > 0.5
        return next_skill(current, proposal, done, self._urgent)

    def _Update(self, context, discrete_state):
        discrete_state.set_value(self._index, [float(self._next(context))])

    def _CalcActive(self, context, output: BasicVector):
        output.SetFromVector([float(self._next(context))])
