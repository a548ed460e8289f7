"""SkillSelector: routes the active skill's output to its layer and the layer's command to the robot."""

import numpy as np
from pydrake.systems.framework import BasicVector, LeafSystem

from .skill import Skill

TARGET_SKILLS = (Skill.HIT, Skill.PREPARE)  # ee targets for the DiffIkConstraintLayer
ACTION_SKILLS = (Skill.HOME, Skill.DEFEND, Skill.COUNTER_ATTACK, Skill.GUARD)  # actions for the AtacomLayer


class SkillSelector(LeafSystem):
    """The SkillFsm's choice made physical.

    Inputs: ``active_skill``; ``<skill>_target`` (2) for hit and prepare; ``<skill>_action`` (n) for
    home, defend, counter_attack and guard; ``diff_ik_command`` and ``atacom_command`` (2n) from the layers.
    Outputs: ``ee_target`` (the active target skill's, or hit's idle output, the ee, while an
    action skill is active), ``action`` (likewise), ``command`` (the active layer's) and
    ``previous_command`` (the command sent at the previous step, from state: both layers continue
    from it, so a switch between them is seamless), and ``diff_ik_enabled`` / ``atacom_enabled``
    (only the layer in use computes). ``Reset(q)`` holds q at rest.

    .. pydrake_system::

        name: SkillSelector
        input_ports:
        - active_skill
        - hit_target
        - prepare_target
        - home_action
        - defend_action
        - counter_attack_action
        - guard_action
        - diff_ik_command
        - atacom_command
        output_ports:
        - ee_target
        - action
        - command
        - previous_command
        - diff_ik_enabled
        - atacom_enabled
    """

    def __init__(self, num_joints: int, control_period: float, q_initial, name: str = "skill_selector"):
        super().__init__()
        self.set_name(name)
        n = self._n = num_joints
        self._active = self.DeclareVectorInputPort("active_skill", 1)
        self._targets = {s: self.DeclareVectorInputPort(f"{s.name.lower()}_target", 2) for s in TARGET_SKILLS}
        self._actions = {s: self.DeclareVectorInputPort(f"{s.name.lower()}_action", n) for s in ACTION_SKILLS}
        self._diff_ik = self.DeclareVectorInputPort("diff_ik_command", 2 * n)
        self._atacom = self.DeclareVectorInputPort("atacom_command", 2 * n)
        self._index = self.DeclareDiscreteState(np.concatenate([q_initial, np.zeros(n)]))
        self.DeclarePeriodicDiscreteUpdateEvent(control_period, 0.0, self._Update)
        active = self._active.ticket()
        self.DeclareVectorOutputPort(
            "ee_target",
            2,
            self._CalcTarget,
            prerequisites_of_calc={active} | {p.ticket() for p in self._targets.values()},
        )
        self.DeclareVectorOutputPort(
            "action", n, self._CalcAction, prerequisites_of_calc={active} | {p.ticket() for p in self._actions.values()}
        )
        self.DeclareVectorOutputPort(
            "command",
            2 * n,
            self._CalcCommand,
            prerequisites_of_calc={active, self._diff_ik.ticket(), self._atacom.ticket()},
        )
        self.DeclareVectorOutputPort(
            "previous_command", 2 * n, self._CalcPrevious, prerequisites_of_calc={self.xd_ticket()}
        )
        self.DeclareVectorOutputPort("diff_ik_enabled", 1, self._CalcDiffIkEnabled, prerequisites_of_calc={active})
        self.DeclareVectorOutputPort("atacom_enabled", 1, self._CalcAtacomEnabled, prerequisites_of_calc={active})

    def Reset(self, context, q) -> None:
        self.Hold(context, np.concatenate([np.asarray(q, float), np.zeros(self._n)]))

    def Hold(self, context, command) -> None:
        """Makes ``command`` ([q; dq]) the command sent at the previous step (the world used it
        instead of the one this selector output), so the layers continue from it."""
        context.SetDiscreteState(self._index, np.asarray(command, float))

    def active(self, context) -> Skill:
        return Skill(int(round(self._active.Eval(context)[0])))

    def _command(self, context) -> np.ndarray:
        port = self._diff_ik if self.active(context) in TARGET_SKILLS else self._atacom
        return port.Eval(context)

    def _Update(self, context, discrete_state):
        discrete_state.set_value(self._index, self._command(context))

    def _CalcTarget(self, context, output: BasicVector):
        skill = self.active(context)
        output.SetFromVector(self._targets[skill if skill in TARGET_SKILLS else Skill.HIT].Eval(context))

    def _CalcAction(self, context, output: BasicVector):
        skill = self.active(context)
        output.SetFromVector(self._actions[skill if skill in ACTION_SKILLS else Skill.HOME].Eval(context))

    def _CalcCommand(self, context, output: BasicVector):
        output.SetFromVector(self._command(context))

    def _CalcDiffIkEnabled(self, context, output: BasicVector):
        output.SetFromVector([float(self.active(context) in TARGET_SKILLS)])

    def _CalcAtacomEnabled(self, context, output: BasicVector):
        output.SetFromVector([float(self.active(context) in ACTION_SKILLS)])

    def _CalcPrevious(self, context, output: BasicVector):
        output.SetFromVector(context.get_discrete_state(self._index).get_value())
