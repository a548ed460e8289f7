"""The baseline opponent: filter -> observation -> BaselineTactics -> DiffIkConstraintLayer.

Our implementation of the challenge baseline's design (SPEC section 10). Its layer runs at the
baseline's limits, 0.92 of the position and 0.9 of the velocity limits (ours run at 0.9 / 0.85).
"""

import dataclasses

from pydrake.systems.framework import DiagramBuilder

from ..systems.baseline_tactics import BaselineConfig, BaselineTactics, Tactic
from ..systems.diff_ik_constraint_layer import DiffIkConfig, DiffIkConstraintLayer
from ..systems.observation_builder import ObservationBuilder
from ..systems.puck_kalman_filter import KalmanConfig, PuckKalmanFilter
from .hierarchical_agent import BuildAgentDiagram, DiagramAgent
from .robots import robot_spec

BASELINE_DIFF_IK = DiffIkConfig(position_limit_fraction=0.92, velocity_limit_fraction=0.9)


TASK_TACTICS = {"hit": ("smash", "prepare"), "defend": ("defend",), "prepare": ("prepare",),
                "counter_attack": ("defend",), "home": ()}


@dataclasses.dataclass(frozen=True)
class BaselineAgentConfig:
    tactics: BaselineConfig = BaselineConfig()
    kalman: KalmanConfig = KalmanConfig()
    diff_ik: DiffIkConfig = BASELINE_DIFF_IK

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
    filter: PuckKalmanFilter
    observation: ObservationBuilder
    tactics: BaselineTactics
    diff_ik: DiffIkConstraintLayer
    observation_inputs: list

    def Reset(self, root_context, q=None) -> None:
        q = robot_spec(self.kind).q_home if q is None else q
        self.filter.Reset(self.filter.GetMyMutableContextFromRoot(root_context))
        self.tactics.Reset(self.tactics.GetMyMutableContextFromRoot(root_context))
        self.diff_ik.Reset(self.diff_ik.GetMyMutableContextFromRoot(root_context), q)

    def command_port(self):
        return self.diff_ik.GetOutputPort("command")


def AddBaselineAgent(builder: DiagramBuilder, kind: str, control_period: float,
                     config: BaselineAgentConfig = BaselineAgentConfig(), prefix: str = "") -> BaselineSystems:
    spec = robot_spec(kind)
    n, T = spec.num_joints, control_period
    puck_filter = builder.AddSystem(PuckKalmanFilter(config.kalman, num_joints=n, control_period=T,
                                                     name=f"{prefix}puck_filter"))
    observation = builder.AddSystem(ObservationBuilder(kind, name=f"{prefix}observation_builder"))
    tactics = builder.AddSystem(BaselineTactics(n, spec.mallet_radius, T, config.tactics, name=f"{prefix}baseline_tactics"))
    diff_ik = builder.AddSystem(DiffIkConstraintLayer(kind, T, config.diff_ik, name=f"{prefix}diff_ik"))
    builder.Connect(puck_filter.GetOutputPort("estimate"), observation.GetInputPort("puck_estimate"))
    builder.Connect(observation.GetOutputPort("agent_state_raw"), tactics.GetInputPort("agent_state"))
    builder.Connect(tactics.GetOutputPort("ee_target"), diff_ik.GetInputPort("ee_target"))
    return BaselineSystems(kind=kind, filter=puck_filter, observation=observation, tactics=tactics, diff_ik=diff_ik,
                           observation_inputs=[puck_filter.GetInputPort("observation"),
                                               observation.GetInputPort("observation")])


class BaselineAgent(DiagramAgent):
    """The baseline as a plain object: ``reset()``, ``draw_action(observation)``."""

    def __init__(self, kind: str = "iiwa", control_period: float = 0.02,
                 config: BaselineAgentConfig = BaselineAgentConfig()):
        builder = DiagramBuilder()
        systems = AddBaselineAgent(builder, kind, control_period, config)
        diagram = BuildAgentDiagram(builder, systems.observation_inputs, systems.command_port(), f"baseline_agent_{kind}")
        self.systems = systems
        super().__init__(diagram, kind, control_period, lambda context, q=None: systems.Reset(context, q))

    @property
    def active_tactic(self) -> Tactic:
        return self.systems.tactics.tactic(self.systems.tactics.GetMyContextFromRoot(self.context))
