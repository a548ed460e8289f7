"""The baseline opponent: BaselinePuckTracker -> BaselineTactics -> command.

Our port of the challenge baseline's design (SPEC section 10): its Kalman tracker with the rim
map of section 11, its tactics with their triggers and counters, Bezier plans executed 0.1 s at
a time, and the anchored QP, with the directional-manipulability hitting posture for SMASH.

::

    observation -> BaselinePuckTracker -> puck_estimate -> BaselineTactics -> command
    observation ---------------------------------------->/
"""

import dataclasses

from pydrake.systems.framework import DiagramBuilder

from ..systems.anchored_qp import AnchoredQpConfig
from ..systems.baseline_puck_tracker import BaselinePuckTracker, TrackerModel
from ..systems.baseline_tactics import BaselineConfig, BaselineTactics, Tactic
from .hierarchical_agent import BuildAgentDiagram, DiagramAgent
from .robots import robot_spec

# The tactics READY may start in each task's evaluation. As the challenge's evaluator runs it,
# the hit task's baseline is the whole agent; the defend and prepare tasks take only their own.
TASK_TACTICS = {
    "hit": ("smash", "defend", "prepare"),
    "defend": ("defend",),
    "prepare": ("prepare",),
    "counter_attack": ("defend",),
    "home": (),
}


@dataclasses.dataclass(frozen=True)
class BaselineAgentConfig:
    tactics: BaselineConfig = BaselineConfig()
    qp: AnchoredQpConfig = AnchoredQpConfig()
    tracker: TrackerModel = TrackerModel()

    @classmethod
    def for_task(cls, task: str | None) -> "BaselineAgentConfig":
        """The baseline for one task's evaluation (None: every tactic, as in a game)."""
        if task is None:
            return cls()
        if task not in TASK_TACTICS:
            raise ValueError(f"unknown task {task!r}; expected one of {sorted(TASK_TACTICS)}")
        return cls(tactics=BaselineConfig(allowed=TASK_TACTICS[task]))


@dataclasses.dataclass
class BaselineSystems:
    kind: str
    tracker: BaselinePuckTracker
    tactics: BaselineTactics
    observation_inputs: list

    def Reset(self, root_context, q=None) -> None:
        """The tracker and the tactics start over; the first step takes the joints it commands
        from from the observation (``q`` is accepted for the agents' shared reset signature)."""
        self.tracker.Reset(self.tracker.GetMyMutableContextFromRoot(root_context))
        self.tactics.Reset(self.tactics.GetMyMutableContextFromRoot(root_context))

    def command_port(self):
        return self.tactics.GetOutputPort("command")


def AddBaselineAgent(
    builder: DiagramBuilder,
    kind: str,
    control_period: float,
    config: BaselineAgentConfig = BaselineAgentConfig(),
    prefix: str = "",
) -> BaselineSystems:
    spec = robot_spec(kind)
    n = spec.num_joints
    tracker_model = dataclasses.replace(config.tracker, dt=control_period)
    tracker = builder.AddSystem(BaselinePuckTracker(n, tracker_model, name=f"{prefix}baseline_puck_tracker"))
    tactics = builder.AddSystem(
        BaselineTactics(
            kind, control_period, config.tactics, config.qp, tracker_model, name=f"{prefix}baseline_tactics"
        )
    )
    builder.Connect(tracker.GetOutputPort("estimate"), tactics.GetInputPort("puck_estimate"))
    return BaselineSystems(
        kind=kind,
        tracker=tracker,
        tactics=tactics,
        observation_inputs=[tracker.GetInputPort("observation"), tactics.GetInputPort("observation")],
    )


class BaselineAgent(DiagramAgent):
    """The baseline as a plain object: ``reset()``, ``draw_action(observation)``."""

    def __init__(
        self, kind: str = "iiwa", control_period: float = 0.02, config: BaselineAgentConfig = BaselineAgentConfig()
    ):
        builder = DiagramBuilder()
        systems = AddBaselineAgent(builder, kind, control_period, config)
        diagram = BuildAgentDiagram(
            builder,
            systems.observation_inputs,
            systems.command_port(),
            f"baseline_agent_{kind}",
            [(systems.tactics.GetOutputPort("tactic"), "tactic")],
        )
        self.systems = systems
        self.config = config
        super().__init__(diagram, kind, control_period, lambda context, q=None: systems.Reset(context, q))

    @property
    def active_tactic(self) -> Tactic:
        """The tactic that produced the last command."""
        return self.systems.tactics.tactic(self.systems.tactics.GetMyContextFromRoot(self.context))

    @property
    def memory(self):
        """The tactics' memory after the last command (TacticMemory)."""
        return self.systems.tactics.memory(self.systems.tactics.GetMyContextFromRoot(self.context))
