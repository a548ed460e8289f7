"""The chain between the world and an agent: noise, puck filter (and, later, the safety layers).

::

    world observation[r] -> NoiseInjector -> noisy_observation -> PuckKalmanFilter -> puck_estimate
    <side>_command -> NoiseInjector (command delay) -> world CommandInterpolator[r]

``MakeNoisyWorld(scenario, noise)`` builds the world with a chain for every robot in one diagram and
returns a World whose Reset also seeds the noise, applies the episode's model mismatch and resets
the filters. Its exported ports: ``<side>_command`` (input, the agent's ``[q_des; dq_des]``),
``<side>_noisy_observation``, ``<side>_puck_estimate`` and every port of the plain world.
"""

import dataclasses

from pydrake.systems.framework import DiagramBuilder

from ..systems.noise_injector import NoiseInjector, NoiseModel
from ..systems.puck_kalman_filter import KalmanConfig, PuckKalmanFilter
from .scenario import Scenario
from .world import MakeWorld, World


@dataclasses.dataclass
class AgentChain:
    side: str
    noise: NoiseInjector
    filter: PuckKalmanFilter


def AddAgentChain(builder: DiagramBuilder, world: World, side: str, noise: NoiseModel,
                  kalman: KalmanConfig = KalmanConfig()) -> AgentChain:
    """Adds one robot's NoiseInjector and PuckKalmanFilter and connects them to ``world``.

    The injector's ``command`` input and the outputs are left for the caller to connect or export.
    """
    robot = world.robot(side)
    n = robot.num_joints
    injector = builder.AddSystem(NoiseInjector(noise, n, world.control_period, name=f"{side}_noise"))
    builder.Connect(robot.observation.get_output_port(), injector.GetInputPort("observation"))
    builder.Connect(injector.GetOutputPort("delayed_command"), robot.interpolator.get_input_port())
    puck_filter = builder.AddSystem(PuckKalmanFilter(
        kalman, num_joints=n, control_period=world.control_period, name=f"{side}_puck_filter"))
    builder.Connect(injector.GetOutputPort("noisy_observation"), puck_filter.GetInputPort("observation"))
    return AgentChain(side=side, noise=injector, filter=puck_filter)


def MakeNoisyWorld(scenario: Scenario, noise: NoiseModel = NoiseModel(),
                   kalman: KalmanConfig = KalmanConfig(), meshcat=None) -> tuple[World, dict]:
    """The world with an agent chain per robot; returns (world, {side: AgentChain})."""
    builder = DiagramBuilder()
    world = MakeWorld(scenario, meshcat=meshcat, builder=builder)
    chains = {side: AddAgentChain(builder, world, side, noise, kalman) for side in world.robots}
    for side, chain in chains.items():
        builder.ExportInput(chain.noise.GetInputPort("command"), f"{side}_command")
        builder.ExportOutput(chain.noise.GetOutputPort("noisy_observation"), f"{side}_noisy_observation")
        builder.ExportOutput(chain.filter.GetOutputPort("estimate"), f"{side}_puck_estimate")
    diagram = builder.Build()
    diagram.set_name(f"noisy_world_{scenario.name}")
    world.AttachDiagram(diagram)
    nominal = {
        "rim_restitution": scenario.puck.rim_restitution,
        "mallet_restitution": scenario.puck.mallet_restitution,
        "linear_damping": scenario.puck.linear_damping,
        "yaw_damping": scenario.puck.yaw_damping,
    }

    def reset_chains(context, seed):
        mismatch = None
        for side, chain in chains.items():
            chain.noise.Reset(chain.noise.GetMyMutableContextFromRoot(context), seed,
                              world.robot(side).hold_home_command)
            chain.filter.Reset(chain.filter.GetMyMutableContextFromRoot(context))
            mismatch = chain.noise.SampleModelMismatch(seed, nominal)
        if mismatch is not None:
            world.SetPuckPhysics(context, **mismatch)

    world.reset_hooks.append(reset_chains)
    return world, chains
