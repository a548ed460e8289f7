"""MakeMatchDiagram: the world with both agents embedded in one diagram, the builder behind
``airhockey graph --agents`` (``harness/match.py: RunMatch`` plays the match with plain objects)."""

from pydrake.systems.framework import DiagramBuilder

from ..systems.noise_injector import NoiseModel
from .agent_chain import MakeNoisyWorld
from .baseline_agent import AddBaselineAgent
from .hierarchical_agent import AddHierarchicalAgent
from .scenario import Scenario


def MakeMatchDiagram(scenario: Scenario, agents: dict, noise: NoiseModel = NoiseModel()):
    """The world with both agents embedded in one diagram (for rendering the full system graph).

    ``agents`` maps sides to ``hierarchical`` or ``baseline``. Returns (world, {side: systems}).
    The agents' observation inputs take the NoiseInjector's 6 + 2n values; in a two-robot iiwa
    world the opponent's ee is the chain's ``opponent_ee`` port, which feeds the hierarchical
    agent's shot selection.
    """
    embedded = {}

    def connect(builder: DiagramBuilder, world, chains):
        for side, name in agents.items():
            robot = world.robot(side)
            chain = chains[side]
            if name == "hierarchical":
                systems = AddHierarchicalAgent(builder, robot.spec.kind, world.control_period, prefix=f"{side}_agent_")
                command = systems.selector.GetOutputPort("command")
            elif name == "baseline":
                systems = AddBaselineAgent(builder, robot.spec.kind, world.control_period, prefix=f"{side}_agent_")
                command = systems.command_port()
            else:
                raise ValueError(f"cannot embed agent {name!r}; expected 'hierarchical' or 'baseline'")
            for port in systems.observation_inputs:
                builder.Connect(chain.noise.GetOutputPort("noisy_observation"), port)
            if chain.opponent_ee is not None:
                for port in getattr(systems, "opponent_inputs", ()):
                    builder.Connect(chain.opponent_ee, port)
            builder.Connect(command, chain.noise.GetInputPort("command"))
            embedded[side] = systems
        return list(agents)

    world, _ = MakeNoisyWorld(scenario, noise, connect=connect)
    return world, embedded
