"""A skill alone in the noisy world: the rig of the skill tests and of the training envs.

::

    world -> NoiseInjector -> PuckKalmanFilter -> ObservationBuilder -> agent_state_raw -> Skill
                                                                                           |
    world <- NoiseInjector (delay) <- DiffIkConstraintLayer / AtacomLayer <- ee_target / action

The skill is always active (its ``active_skill`` input is left unconnected); every other robot of
the scenario holds home through its exported ``<side>_command``. Guard takes the switcher's
``rules``, which tell when it is done.
"""

import dataclasses

from ...systems.diff_ik_constraint_layer import DiffIkConfig
from ...systems.noise_injector import NoiseModel
from ...systems.puck_kalman_filter import KalmanConfig
from ...systems.skill import Skill
from ...systems.task_switcher import SwitcherRules
from ..agent_chain import MakeNoisyWorld
from ..scenario import Scenario
from ..skills import SKILL_LAYER, SKILLS_DIFF_IK, MakeSkill, SkillConfigs
from ..world import World, WorldSimulation


@dataclasses.dataclass
class SkillRig:
    world: World
    chain: object  # AgentChain of the skill's side
    skill: object  # the SkillController
    simulation: WorldSimulation

    def done(self) -> bool:
        context = self.skill.GetMyContextFromRoot(self.simulation.context)
        return bool(self.skill.GetOutputPort("done").Eval(context)[0] > 0.5)

    def reset(self, seed: int, puck_state=None, q=None, v=None) -> None:
        """A new episode: the world reset with ``seed``, then optionally the puck placed at
        ``puck_state`` ([x, y, yaw, x_dot, y_dot, yaw_rate] in T) and the robot set to (q, v). The
        filter and the skill start over from there."""
        self.simulation.reset(seed)
        context = self.simulation.context
        if q is not None:
            self.world.SetRobotState(context, self.chain.side, q, v)
        if puck_state is not None:
            self.world.SetPuckState(context, puck_state)
        self.chain.filter.Reset(self.chain.filter.GetMyMutableContextFromRoot(context))
        self.skill.Reset(self.skill.GetMyMutableContextFromRoot(context))


def MakeSkillRig(
    scenario: Scenario,
    skill: Skill | str,
    *,
    side: str = "home",
    noise: NoiseModel = NoiseModel.off(),
    kalman: KalmanConfig = KalmanConfig(),
    configs: SkillConfigs = SkillConfigs(),
    diff_ik: DiffIkConfig = SKILLS_DIFF_IK,
    rules: SwitcherRules | None = None,
    seed: int = 0,
    meshcat=None,
) -> SkillRig:
    skill = Skill[skill.upper()] if isinstance(skill, str) else Skill(skill)
    layer = SKILL_LAYER[skill]
    held = {}

    def connect(builder, world, chains):
        chain = chains[side]
        robot = world.robot(side)
        system = builder.AddSystem(MakeSkill(skill, robot.spec.kind, world.control_period, configs, rules))
        builder.Connect(chain.observation.GetOutputPort("agent_state_raw"), system.GetInputPort("agent_state"))
        builder.Connect(system.get_command_output_port(), chain.layer.get_input_port(0))
        held["skill"] = system
        return [side]

    world, chains = MakeNoisyWorld(
        scenario, noise, kalman, layers={side: layer}, connect=connect, diff_ik=diff_ik, meshcat=meshcat
    )
    system = held["skill"]

    def reset_skill(context, *args):
        system.Reset(system.GetMyMutableContextFromRoot(context))

    world.reset_hooks.append(reset_skill)
    world.robot_reset_hooks.append(reset_skill)
    return SkillRig(world=world, chain=chains[side], skill=system, simulation=WorldSimulation(world, seed=seed))
