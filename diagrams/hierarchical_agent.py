"""The hierarchical agent: filter -> observation -> switcher -> FSM -> skills -> layers, for one robot.

::

    observation (challenge layout, noisy) -> PuckKalmanFilter -> ObservationBuilder -> agent_state_raw
        agent_state_raw -> TaskSwitcher -> proposal -> SkillFsm <- <skill>_done (each skill) ; SkillFsm -> active_skill
        agent_state_raw + active_skill -> Hit / Prepare -> SkillSelector.ee_target -> DiffIkConstraintLayer
        agent_state_raw + active_skill -> Home / Defend / CounterAttack -> SkillSelector.action -> AtacomLayer
        SkillSelector.command (the active layer's) -> command; previous_command -> both layers

``AddHierarchicalAgent`` adds it to any builder (a match diagram embeds one per robot);
``HierarchicalAgent`` runs it in its own small diagram as a plain object with ``reset()`` and
``draw_action(observation)``, so any simulator that speaks SPEC section 5's layout can drive it.
"""

import dataclasses
import math
import time

import numpy as np
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder

from ..systems.atacom_layer import AtacomConfig, AtacomLayer
from ..systems.challenge_observation import OPPONENT_EE_SIZE, split_observation
from ..systems.diff_ik_constraint_layer import DiffIkConfig, DiffIkConstraintLayer
from ..systems.hit_skill import HitConfig
from ..systems.observation_builder import ObservationBuilder
from ..systems.opponent_forecast import OpponentForecast
from ..systems.prepare_skill import PrepareConfig
from ..systems.puck_kalman_filter import KalmanConfig, PuckKalmanFilter
from ..systems.robot_frame import BASE_X
from ..systems.shot_selection import SHOTS
from ..systems.skill import Skill
from ..systems.skill_fsm import SkillFsm, done_port_name
from ..systems.skill_selector import ACTION_SKILLS, TARGET_SKILLS, SkillSelector
from ..systems.table_geometry import HIT_REGION_X, HIT_WIDTH
from ..systems.task_switcher import SwitcherRules, TaskSwitcher
from .robots import robot_spec
from .simulate import late_step_command
from .skills import SKILLS_DIFF_IK, MakeSkill, SkillConfigs

# The skills an agent evaluated on one task may use (SPEC section 7 scores one task at a time: a
# prepared puck must stay put, a defended one must not be counter-attacked).
TASK_SKILLS = {
    "hit": ("home", "hit", "prepare"),
    "defend": ("home", "defend"),
    "prepare": ("home", "prepare"),
    "counter_attack": ("home", "counter_attack"),
    "home": ("home",),
}


# The game agent's DiffIK: strikes pull the null space toward a hitting posture solved at the
# contact point, two search steps a control step (DiffIkConfig.strike_posture_iterations). In
# games the strikes leave faster and score more, ours against ours too; in the hit task, whose
# agent keeps the local pull, the faster strikes land off the aim and the figure-8 opponent
# stops more (docs/game_tactics.md, "The solved hitting posture"). The ee turns and speeds up at
# 10 m/s^2 (the skills' 8): a meeting strike's short run ends at the speed that cap allows.
GAME_DIFF_IK = dataclasses.replace(
    SKILLS_DIFF_IK,
    strike_posture_iterations={"iiwa": 2, "planar": 0},
    reach=SKILLS_DIFF_IK.reach | {"iiwa": 1.36},
    max_ee_acceleration=SKILLS_DIFF_IK.max_ee_acceleration | {"iiwa": 10.0},
)


# The game agent's skills: the prepare skill pushes a puck hugging a long rim along it at 0.6 m/s
# (PrepareConfig.hug_push_step); at the tuned push speed such a puck crept along the rim and
# stopped short of the centre line until the 15 s fault. A task's agent keeps the tuned push.
# A puck coming at the mallet is met from 12 cm behind the contact, 0.19 s ahead (the task's
# 4 cm, 0.12 s): from the short run the ee met such pucks at 0.8-0.9 m/s
# (docs/game_tactics.md, "Head-on strikes at speed").
GAME_SKILLS = SkillConfigs(
    hit=HitConfig(head_on_strike_run=0.12, head_on_strike_lead=0.19),
    prepare=PrepareConfig(hug_push_step=0.012),
)


@dataclasses.dataclass(frozen=True)
class HierarchicalAgentConfig:
    kalman: KalmanConfig = KalmanConfig()
    skills: SkillConfigs = GAME_SKILLS
    # The game's rules also attack a puck that slides away but will stop on our half (a task's
    # agent, ``for_task``, keeps SPEC section 11's rules). Two options stay off, each of which
    # gave 15 s faults away in games against the baseline (docs/game_tactics.md): guard, the wait
    # on the puck's line ("guard" in ``allowed``), and preparing pucks in our back corners
    # (``back_corner``).
    rules: SwitcherRules = SwitcherRules(slowing_damping_rate=0.5)
    # The game's strikes pull the arm toward a hitting posture solved at the contact point
    # (GAME_DIFF_IK); a task's agent keeps the skills' local gradient pull (SKILLS_DIFF_IK).
    diff_ik: DiffIkConfig = GAME_DIFF_IK
    atacom: AtacomConfig = AtacomConfig()
    # The skills see the agent's own previous command as the joint state instead of the measured
    # one (ObservationBuilder.use_commanded_joints): free of the joint noise, and the command delay
    # (0 or 1 step, SPEC section 9) drops out of the skills' feedback loops. The defend and hit
    # tasks' agents use it: both scored higher with it, with no more violations. Prepare and
    # counter-attack gained nothing beyond the noise, and games were not measured with it, so
    # those agents keep the measured joints (figures: docs/experiments.md,
    # "diagrams/hierarchical_agent.py").
    commanded_joints: bool = False
    # [s] With a deadline the agent times its own ``draw_action``; a step slower than it sends
    # the late-step command itself (its previous command at rest, the world's rule, SPEC section
    # 8) and its layers continue from that command, as ``command_replaced`` does. For a harness
    # that applies the computation rule without telling the agent. None (the default): the
    # harnesses here tell the agent, and a run with a fixed agent step time (a PGPE fitness,
    # ``evaluate --fixed-step-ms``) must not depend on how loaded the machine is.
    late_step_deadline: float | None = None

    def __post_init__(self):
        if self.late_step_deadline is not None and not (
            math.isfinite(self.late_step_deadline) and self.late_step_deadline > 0.0
        ):
            raise ValueError(
                f"late_step_deadline must be None or a finite time > 0 [s], got {self.late_step_deadline!r}"
            )
        # The switcher's rule-only done table must tell what the skills' done ports (the FSM's input) tell.
        if self.skills.defend.done_on_contact != self.rules.defend_done_on_contact:
            raise ValueError(
                f"DefendConfig.done_on_contact ({self.skills.defend.done_on_contact}) and "
                f"SwitcherRules.defend_done_on_contact ({self.rules.defend_done_on_contact}) must agree"
            )

    @classmethod
    def for_task(cls, task: str | None) -> "HierarchicalAgentConfig":
        """The agent for one task's evaluation (None: the whole agent, as in a game)."""
        if task is None:
            return cls()
        if task not in TASK_SKILLS:
            raise ValueError(f"unknown task {task!r}; expected one of {sorted(TASK_SKILLS)}")
        # The hit task has no counter-attack: its fast approaching pucks are met by the hit skill,
        # which scores more of them than the arm left at home.
        fast = {"defend": "defend", "hit": "hit"}.get(task, "counter_attack")
        # Without the hit skill, a slow puck the rules would hit but which lies outside the hit
        # region (SPEC section 7's prepare success region, in R) is prepared instead of left alone.
        region = (BASE_X + HIT_REGION_X[0], BASE_X + HIT_REGION_X[1], HIT_WIDTH) if task == "prepare" else ()
        # The defend and counter-attack tasks' pucks start on the opponent's half, beyond the
        # switcher's home line: their skill starts at once (SwitcherRules.fast_approach_beyond_home_x).
        early = task in ("defend", "counter_attack")
        # The hit task's strikes run at 1 m/s (HitConfig.max_strike_speed), below the arm's top
        # speed: against the figure-8 opponent the shots that go where they were aimed score more
        # than faster ones (docs/game_tactics.md, "A strike speed the arm holds").
        skills = SkillConfigs()
        if task == "hit":
            skills = dataclasses.replace(skills, hit=dataclasses.replace(skills.hit, max_strike_speed={"iiwa": 1.0}))
        return cls(
            skills=skills,
            rules=SwitcherRules(
                allowed=TASK_SKILLS[task],
                fast_approach_skill=fast,
                prepare_outside=region,
                fast_approach_beyond_home_x=early,
            ),
            commanded_joints=task in ("defend", "hit"),
            diff_ik=SKILLS_DIFF_IK,
        )


@dataclasses.dataclass
class AgentSystems:
    """Handles to one agent's systems inside a diagram, and its exported-port-ready ports."""

    kind: str
    filter: PuckKalmanFilter
    observation: ObservationBuilder
    switcher: TaskSwitcher
    fsm: SkillFsm
    skills: dict  # Skill -> SkillController
    diff_ik: DiffIkConstraintLayer
    atacom: AtacomLayer
    selector: SkillSelector
    observation_inputs: list  # input ports to feed the challenge-layout observation
    # The input ports fed the opponent's ee (3, in R; NaN: none): the hit skill's shot selection
    # and, with the hit's strike timing, the OpponentForecast.
    opponent_inputs: tuple = ()
    forecast: OpponentForecast | None = None

    def Reset(self, root_context, q=None) -> None:
        """Home skill, filter cleared, layers and selector holding ``q`` (default q_home)."""
        q = robot_spec(self.kind).q_home if q is None else np.asarray(q, float)
        self.filter.Reset(self.filter.GetMyMutableContextFromRoot(root_context))
        self.fsm.Reset(self.fsm.GetMyMutableContextFromRoot(root_context))
        for skill in self.skills.values():
            skill.Reset(skill.GetMyMutableContextFromRoot(root_context))
        self.diff_ik.Reset(self.diff_ik.GetMyMutableContextFromRoot(root_context), q)
        self.atacom.Reset(self.atacom.GetMyMutableContextFromRoot(root_context), q)
        self.selector.Reset(self.selector.GetMyMutableContextFromRoot(root_context), q)
        if self.forecast is not None:
            self.forecast.Reset(self.forecast.GetMyMutableContextFromRoot(root_context))

    def active_skill(self, root_context) -> Skill:
        return self.fsm.current(self.fsm.GetMyContextFromRoot(root_context))


def AddHierarchicalAgent(
    builder: DiagramBuilder,
    kind: str,
    control_period: float,
    config: HierarchicalAgentConfig = HierarchicalAgentConfig(),
    prefix: str = "",
) -> AgentSystems:
    """Adds one agent's systems to ``builder``; connect ``observation_inputs`` and read
    ``selector.GetOutputPort("command")``."""
    spec = robot_spec(kind)
    n, T = spec.num_joints, control_period
    add = builder.AddSystem
    puck_filter = add(PuckKalmanFilter(config.kalman, num_joints=n, control_period=T, name=f"{prefix}puck_filter"))
    observation = add(
        ObservationBuilder(kind, use_commanded_joints=config.commanded_joints, name=f"{prefix}observation_builder")
    )
    builder.Connect(puck_filter.GetOutputPort("estimate"), observation.GetInputPort("puck_estimate"))
    diff_ik = add(DiffIkConstraintLayer(kind, T, config.diff_ik, name=f"{prefix}diff_ik"))
    atacom = add(AtacomLayer(kind, T, "double_integrator", config.atacom, name=f"{prefix}atacom"))
    home_ee = diff_ik.kinematics.ee_position(spec.q_home)[:2]
    switcher = add(TaskSwitcher(n, home_ee, config.rules, name=f"{prefix}task_switcher"))
    fsm = add(SkillFsm(T, name=f"{prefix}skill_fsm"))
    selector = add(SkillSelector(n, T, spec.q_home, name=f"{prefix}skill_selector"))
    state = observation.GetOutputPort("agent_state_raw")
    builder.Connect(state, switcher.GetInputPort("agent_state"))
    builder.Connect(switcher.GetOutputPort("proposal"), fsm.GetInputPort("proposal"))
    active = fsm.GetOutputPort("active_skill")
    builder.Connect(active, selector.GetInputPort("active_skill"))
    skills = {}
    for skill in Skill:
        system = add(MakeSkill(skill, kind, T, config.skills, config.rules))
        system.set_name(f"{prefix}{system.get_name()}")
        builder.Connect(state, system.GetInputPort("agent_state"))
        builder.Connect(active, system.GetInputPort("active_skill"))
        builder.Connect(system.GetOutputPort("done"), fsm.GetInputPort(done_port_name(skill)))
        if skill in TARGET_SKILLS:
            builder.Connect(system.GetOutputPort("ee_target"), selector.GetInputPort(f"{skill.name.lower()}_target"))
        else:
            builder.Connect(system.GetOutputPort("action"), selector.GetInputPort(f"{skill.name.lower()}_action"))
        skills[skill] = system
    assert set(ACTION_SKILLS) | set(TARGET_SKILLS) == set(Skill)
    builder.Connect(selector.GetOutputPort("ee_target"), diff_ik.GetInputPort("ee_target"))
    for port in ("strike_direction", "strike_point", "max_ee_speed"):
        builder.Connect(skills[Skill.HIT].GetOutputPort(port), diff_ik.GetInputPort(port))
    opponent_inputs = (skills[Skill.HIT].GetInputPort("opponent_ee"),)
    forecast = None
    if config.skills.hit.strike_timing:
        forecast = add(OpponentForecast(T, name=f"{prefix}opponent_forecast"))
        builder.Connect(forecast.GetOutputPort("forecast"), skills[Skill.HIT].GetInputPort("opponent_forecast"))
        opponent_inputs += (forecast.GetInputPort("opponent_ee"),)
    builder.Connect(selector.GetOutputPort("action"), atacom.GetInputPort("action"))
    builder.Connect(diff_ik.GetOutputPort("command"), selector.GetInputPort("diff_ik_command"))
    builder.Connect(atacom.GetOutputPort("command"), selector.GetInputPort("atacom_command"))
    builder.Connect(selector.GetOutputPort("diff_ik_enabled"), diff_ik.GetInputPort("enabled"))
    builder.Connect(selector.GetOutputPort("atacom_enabled"), atacom.GetInputPort("enabled"))
    previous = selector.GetOutputPort("previous_command")
    for system in (diff_ik, atacom, observation):
        builder.Connect(previous, system.GetInputPort("previous_command"))
    return AgentSystems(
        kind=kind,
        filter=puck_filter,
        observation=observation,
        switcher=switcher,
        fsm=fsm,
        skills=skills,
        diff_ik=diff_ik,
        atacom=atacom,
        selector=selector,
        observation_inputs=[puck_filter.GetInputPort("observation"), observation.GetInputPort("observation")],
        opponent_inputs=opponent_inputs,
        forecast=forecast,
    )


def BuildAgentDiagram(
    builder: DiagramBuilder, observation_inputs, command_port, name: str, extra_outputs=(), opponent_inputs=()
):
    """Exports ``observation`` (feeding every port of ``observation_inputs``), ``command``, and
    with ``opponent_inputs`` an ``opponent_ee`` input feeding each of them."""
    if opponent_inputs:
        builder.ExportInput(opponent_inputs[0], "opponent_ee")
        for port in opponent_inputs[1:]:
            builder.ConnectInput("opponent_ee", port)
    builder.ExportInput(observation_inputs[0], "observation")
    for port in observation_inputs[1:]:
        builder.ConnectInput("observation", port)
    builder.ExportOutput(command_port, "command")
    for port, port_name in extra_outputs:
        builder.ExportOutput(port, port_name)
    diagram = builder.Build()
    diagram.set_name(name)
    return diagram


class DiagramAgent:
    """A plain-object agent: a small diagram with input ``observation`` and output ``command``,
    stepped by hand once per ``draw_action``. Records its step times.

    ``draw_action`` takes either layout of SPEC section 5: 6 + 2n values, or for the iiwa 23 (a
    two-robot world: the opponent's ee position appended). The diagram's ``observation`` input
    gets the first 6 + 2n; the opponent's ee of the last observation (NaN when it had none) is
    kept as :attr:`opponent_ee` and fed to the diagram's ``opponent_ee`` input where it has one
    (the hit skill chooses its shot around it).

    ``reset(context, q)`` puts the agent's systems back at their start, with the layers holding
    ``q``. The first ``draw_action`` after ``reset()`` takes q from that observation (the robot
    need not start at q_home: the home task starts it elsewhere), so the first command continues
    from where the arm is rather than from q_home."""

    def __init__(self, diagram, kind: str, control_period: float, reset):
        self.kind = kind
        self.control_period = control_period
        self.diagram = diagram
        self._reset = reset
        self._simulator = Simulator(diagram)
        self.context = self._simulator.get_mutable_context()
        self._observation = diagram.GetInputPort("observation")
        self._opponent = diagram.GetInputPort("opponent_ee") if diagram.HasInputPort("opponent_ee") else None
        self._command = diagram.GetOutputPort("command")
        self._size = self._observation.size()
        # A diagram of discrete state alone with one periodic update (every control period, at
        # offset 0) is stepped by evaluating that update directly: the Simulator would run the
        # same callbacks on the same Context, with the cost of its event handling. A diagram with
        # abstract or continuous state (the baseline's tactics), or other update periods, goes
        # through the Simulator. Publish events are not run on the direct path; the agents'
        # diagrams declare none.
        attribute = diagram.GetUniquePeriodicDiscreteUpdateAttribute()
        self._direct_update = (
            self.context.num_abstract_states() == 0
            and self.context.num_continuous_states() == 0
            and attribute is not None
            and attribute.period_sec() == control_period
            and attribute.offset_sec() == 0.0
        )
        self.opponent_ee = np.full(OPPONENT_EE_SIZE, np.nan)
        self._steps = 0
        self.step_times = []
        self.reset()

    def reset(self) -> None:
        self.context.SetTime(0.0)
        self._reset(self.context)
        # The fixed input values, kept to be overwritten in place each step (cheaper than a new
        # FixValue, with the same invalidation of what depends on them).
        self._fixed_observation = self._observation.FixValue(self.context, np.zeros(self._size))
        self.opponent_ee = np.full(OPPONENT_EE_SIZE, np.nan)
        self._fixed_opponent = None
        if self._opponent is not None:
            self._fixed_opponent = self._opponent.FixValue(self.context, self.opponent_ee)
        self._simulator.Initialize()
        self._steps = 0

    def draw_action(self, observation) -> np.ndarray:
        """``[q_des; dq_des]`` (2n) for one observation in the challenge layout (6 + 2n values, or
        23 for the iiwa in a two-robot world)."""
        start = time.perf_counter()
        n = robot_spec(self.kind).num_joints
        observation, opponent_ee = split_observation(observation, self.kind, n)
        self.opponent_ee = opponent_ee.copy()
        if observation.shape != (self._size,):
            raise ValueError(
                f"{self.kind} agent's diagram takes {self._size} observation values, not {observation.shape}"
            )
        self._fixed_observation.GetMutableData().get_mutable_value().SetFromVector(observation)
        if self._fixed_opponent is not None:
            self._fixed_opponent.GetMutableData().get_mutable_value().SetFromVector(self.opponent_ee)
        if self._steps == 0:
            self._reset(self.context, observation[6 : 6 + n])
        command = self._step()
        self.step_times.append(time.perf_counter() - start)
        return command

    def _step(self) -> np.ndarray:
        """The command for the observation just fixed, and the diagram advanced by one period."""
        command = self._command.Eval(self.context).copy()
        self._steps += 1
        if self._direct_update:
            self.context.SetDiscreteState(self.diagram.EvalUniquePeriodicDiscreteUpdate(self.context))
            self.context.SetTime(self._steps * self.control_period)
        else:
            self._simulator.AdvanceTo(self._steps * self.control_period)
        return command


class HierarchicalAgent(DiagramAgent):
    """The hierarchical agent as a plain object (see the module docstring)."""

    def __init__(
        self,
        kind: str = "iiwa",
        control_period: float = 0.02,
        config: HierarchicalAgentConfig = HierarchicalAgentConfig(),
    ):
        builder = DiagramBuilder()
        systems = AddHierarchicalAgent(builder, kind, control_period, config)
        diagram = BuildAgentDiagram(
            builder,
            systems.observation_inputs,
            systems.selector.GetOutputPort("command"),
            f"hierarchical_agent_{kind}",
            [
                (systems.fsm.GetOutputPort("active_skill"), "active_skill"),
                (systems.skills[Skill.HIT].GetOutputPort("shot"), "shot"),
            ],
            opponent_inputs=systems.opponent_inputs,
        )
        self.systems = systems
        self.config = config
        self._sent = None  # the command the world is taken to have used at the last step
        super().__init__(diagram, kind, control_period, lambda context, q=None: systems.Reset(context, q))

    def reset(self) -> None:
        super().reset()
        self._sent = None

    def draw_action(self, observation) -> np.ndarray:
        command = super().draw_action(observation)
        deadline = self.config.late_step_deadline
        if deadline is not None and self._sent is not None and self.step_times[-1] > deadline:
            command = late_step_command(self, self._sent)  # calls command_replaced
        self._sent = command
        return command

    @property
    def active_skill(self) -> Skill:
        """The skill that produced the last command."""
        return self.systems.active_skill(self.context)

    @property
    def shot(self) -> dict:
        """The hit skill's chosen shot: ``name`` (shot_selection.SHOTS), ``aim`` (x, y in R) and
        ``margin`` [s] (its predicted lead over the opponent's mallet; inf without an opponent)."""
        value = self.diagram.GetOutputPort("shot").Eval(self.context)
        return {"name": SHOTS[int(round(value[0]))], "aim": value[1:3].copy(), "margin": float(value[3])}

    def command_replaced(self, command) -> None:
        """The world did not use the last command of :meth:`draw_action` but ``command`` (a late
        step: the previous command with its velocity zeroed, SPEC section 8). The layers continue
        from the command sent, so without this the next command would start where the discarded
        one ended, moving, while the world's command is at rest one step behind: the world's cubic
        then makes up two steps of motion in one from rest, which exceeds the joint velocity and
        ee limits. The harnesses (``RunTaskEpisode``, ``RunMatch``) call it; in a harness that
        does not, set ``HierarchicalAgentConfig.late_step_deadline`` and the agent times its own
        step."""
        command = np.asarray(command, float).reshape(-1)
        n = robot_spec(self.kind).num_joints
        if command.shape != (2 * n,) or not np.all(np.isfinite(command)):
            raise ValueError(f"command_replaced expects {2 * n} finite values, got {command!r}")
        self._sent = command.copy()
        self.systems.selector.Hold(self.systems.selector.GetMyMutableContextFromRoot(self.context), command)
