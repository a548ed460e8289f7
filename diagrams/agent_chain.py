"""The chain between the world and an agent: noise, puck filter, agent state and a safety layer.

::

    world observation[r] -> NoiseInjector -> noisy_observation -> PuckKalmanFilter -> puck_estimate
                                          \\-> ObservationBuilder (noisy q, dq; filtered puck) -> agent_state
    agent -> [DiffIkConstraintLayer] -> NoiseInjector (command delay) -> world CommandInterpolator[r]

``MakeNoisyWorld(scenario, noise, layers=...)`` builds the world with a chain for every robot in one
diagram (``scripted`` sides excepted: a scripted robot, such as the hit task's figure-8 opponent,
drives its interpolator directly, with no noise, filter or monitor). For each chained side it exports:

- input ``<side>_command`` (``[q_des; dq_des]``; layer ``"command"``), ``<side>_ee_target``
  (an ee position (x, y) in the robot frame; layer ``"diff_ik"``) or ``<side>_action`` (in
  [-1, 1]^n; layers ``"atacom_double"``, joint accelerations, and ``"atacom_single"``, velocities);
- input ``<side>_agent_step_time`` (seconds, for the ConstraintMonitor's computation rule; may
  stay unset);
- outputs ``<side>_noisy_observation``, ``<side>_puck_estimate``, ``<side>_agent_state`` (scaled
  to [-1, 1]), ``<side>_agent_state_raw``, ``<side>_challenge_observation`` (filtered puck) and
  ``<side>_violations`` (the ConstraintMonitor on the world's observation);

In a two-robot iiwa world the world's observation has the opponent's ee position appended (23
values). The chain splits it off: the NoiseInjector, filter, ObservationBuilder and monitor see the
first 20, and ``<side>_noisy_observation`` is the noisy 20 with the opponent's ee appended as the
world gives it (no noise: the challenge's observation holds the simulator's value), so the noise
stream of the first 20 is the same as in a single-robot world.

and every port of the plain world is reachable through ``World``. The returned World's Reset also
seeds the noise, applies the episode's model mismatch and resets the filters and layers; a robot
sent home by the referee resets its chain too.
"""

import dataclasses

import numpy as np
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import Demultiplexer, Multiplexer

from ..systems.atacom_layer import AtacomConfig, AtacomLayer
from ..systems.constraint_monitor import ConstraintMonitor
from ..systems.diff_ik_constraint_layer import DiffIkConfig, DiffIkConstraintLayer
from ..systems.noise_injector import NoiseInjector, NoiseModel
from ..systems.observation_builder import ObservationBuilder
from ..systems.puck_kalman_filter import KalmanConfig, PuckKalmanFilter
from .scenario import Scenario
from .world import MakeWorld, World

LAYERS = ("command", "diff_ik", "atacom_double", "atacom_single")
_INPUTS = {"command": "command", "diff_ik": "ee_target", "atacom_double": "action", "atacom_single": "action"}


@dataclasses.dataclass
class AgentChain:
    side: str
    noise: NoiseInjector
    filter: PuckKalmanFilter | None  # None without the chain's agent state (``agent_state=False``)
    observation: ObservationBuilder | None
    layer: DiffIkConstraintLayer | AtacomLayer | None
    monitor: ConstraintMonitor
    input_name: str  # the exported input the agent drives
    # The agent's view: the noisy observation, 23 wide with the opponent's ee in a two-robot iiwa
    # world (then ``opponent_ee`` is that part alone), else the NoiseInjector's own output.
    noisy_observation: object = None
    opponent_ee: object = None

    def constraint_report(self, context):
        """The ConstraintMonitor's report of the episode so far (world observations, SPEC 6)."""
        return self.monitor.Report(self.monitor.GetMyContextFromRoot(context))


def AddAgentChain(
    builder: DiagramBuilder,
    world: World,
    side: str,
    noise: NoiseModel,
    kalman: KalmanConfig = KalmanConfig(),
    layer: str = "command",
    diff_ik: DiffIkConfig = DiffIkConfig(),
    use_commanded_joints: bool = False,
    atacom: AtacomConfig = AtacomConfig(),
    agent_state: bool = True,
) -> AgentChain:
    """Adds one robot's chain, connected to ``world``; the agent-side ports are left unexported.
    Without ``agent_state`` the chain has no puck filter and ObservationBuilder (an agent that
    reads the noisy observation and filters it itself, as in a match, needs neither)."""
    if layer not in LAYERS:
        raise ValueError(f"unknown layer {layer!r}; expected one of {list(LAYERS)}")
    robot = world.robot(side)
    n, T = robot.num_joints, world.control_period
    injector = builder.AddSystem(NoiseInjector(noise, n, T, name=f"{side}_noise"))
    world_observation = robot.observation.get_output_port()
    noisy_observation, opponent_ee = injector.GetOutputPort("noisy_observation"), None
    if robot.observation.has_opponent:
        size = world_observation.size() - 3
        split = builder.AddSystem(Demultiplexer([size, 3]))
        split.set_name(f"{side}_observation_split")
        builder.Connect(world_observation, split.get_input_port())
        world_observation, opponent_ee = split.get_output_port(0), split.get_output_port(1)
        joined = builder.AddSystem(Multiplexer([size, 3]))
        joined.set_name(f"{side}_noisy_observation_join")
        builder.Connect(injector.GetOutputPort("noisy_observation"), joined.get_input_port(0))
        builder.Connect(opponent_ee, joined.get_input_port(1))
        noisy_observation = joined.get_output_port()
    builder.Connect(world_observation, injector.GetInputPort("observation"))
    builder.Connect(injector.GetOutputPort("delayed_command"), robot.interpolator.get_input_port())
    puck_filter = observation = None
    if agent_state:
        puck_filter = builder.AddSystem(
            PuckKalmanFilter(
                kalman,
                num_joints=n,
                control_period=T,
                impact_law=world.scenario.puck.impact_law(),
                name=f"{side}_puck_filter",
            )
        )
        builder.Connect(injector.GetOutputPort("noisy_observation"), puck_filter.GetInputPort("observation"))
        observation = builder.AddSystem(
            ObservationBuilder(
                robot.spec.kind, use_commanded_joints=use_commanded_joints, name=f"{side}_observation_builder"
            )
        )
        builder.Connect(injector.GetOutputPort("noisy_observation"), observation.GetInputPort("observation"))
        builder.Connect(puck_filter.GetOutputPort("estimate"), observation.GetInputPort("puck_estimate"))
        builder.Connect(injector.GetOutputPort("previous_command"), observation.GetInputPort("previous_command"))
    monitor = builder.AddSystem(ConstraintMonitor(robot.spec.kind, T))
    monitor.set_name(f"{side}_constraint_monitor")
    builder.Connect(world_observation, monitor.GetInputPort("observation"))
    ik = None
    if layer == "diff_ik":
        ik = builder.AddSystem(DiffIkConstraintLayer(robot.spec.kind, T, diff_ik, name=f"{side}_diff_ik"))
    elif layer.startswith("atacom"):
        mode = "double_integrator" if layer == "atacom_double" else "single_integrator"
        ik = builder.AddSystem(AtacomLayer(robot.spec.kind, T, mode, atacom, name=f"{side}_atacom"))
    if ik is not None:
        builder.Connect(ik.GetOutputPort("command"), injector.GetInputPort("command"))
    return AgentChain(
        side=side,
        noise=injector,
        filter=puck_filter,
        observation=observation,
        layer=ik,
        monitor=monitor,
        input_name=f"{side}_{_INPUTS[layer]}",
        noisy_observation=noisy_observation,
        opponent_ee=opponent_ee,
    )


def MakeNoisyWorld(
    scenario: Scenario,
    noise: NoiseModel = NoiseModel(),
    kalman: KalmanConfig = KalmanConfig(),
    *,
    layers: dict | None = None,
    diff_ik: DiffIkConfig = DiffIkConfig(),
    use_commanded_joints: bool = False,
    atacom: AtacomConfig = AtacomConfig(),
    meshcat=None,
    connect=None,
    scripted: dict | None = None,
    agent_state: bool = True,
) -> tuple[World, dict]:
    """The world with an agent chain per robot; returns (world, {side: AgentChain}).

    ``scripted`` maps a side to a scripted robot: a system with a ``command`` output
    (``[q_des; dq_des]``), ``Reset(context)`` and ``initial_q`` (e.g. FigureEightOpponent). It
    drives that side's interpolator, starts each episode and serve at ``initial_q`` at rest, and
    the side gets no chain.

    ``layers`` maps a side to one of LAYERS (default ``"command"``). ``connect(builder, world,
    chains)``, if given, runs before the diagram is built: it may add systems (a skill, an agent)
    that drive chains' agent inputs, and returns the sides it drove; their inputs are not exported.

    ``agent_state=False`` leaves out every chain's puck filter and ObservationBuilder and their
    outputs (``puck_estimate``, ``agent_state``, ``agent_state_raw``, ``challenge_observation``):
    the world and the noisy observations are the same, one filter update a step cheaper per robot.
    """
    layers = layers or {}
    builder = DiagramBuilder()
    world = MakeWorld(scenario, meshcat=meshcat, builder=builder)
    scripted = scripted or {}
    unknown = set(layers) - set(world.robots)
    if unknown:
        raise ValueError(f"layers name sides without a robot: {sorted(unknown)}")
    if set(scripted) - set(world.robots) or set(scripted) & set(layers):
        raise ValueError(
            f"scripted sides {sorted(scripted)} must be sides of the world {world.sides} and have no layer"
        )
    for side, system in scripted.items():
        builder.AddSystem(system)
        builder.Connect(system.GetOutputPort("command"), world.robot(side).interpolator.get_input_port())
        world.reset_configurations[side] = system.initial_q
    chains = {
        side: AddAgentChain(
            builder,
            world,
            side,
            noise,
            kalman,
            layers.get(side, "command"),
            diff_ik,
            use_commanded_joints,
            atacom,
            agent_state,
        )
        for side in world.robots
        if side not in scripted
    }
    driven = set(connect(builder, world, chains) or ()) if connect is not None else set()
    for side, chain in chains.items():
        if side in driven:
            pass
        elif chain.layer is None:
            builder.ExportInput(chain.noise.GetInputPort("command"), chain.input_name)
        else:
            builder.ExportInput(chain.layer.get_input_port(0), chain.input_name)
        builder.ExportOutput(chain.noisy_observation, f"{side}_noisy_observation")
        if chain.filter is not None:
            builder.ExportOutput(chain.filter.GetOutputPort("estimate"), f"{side}_puck_estimate")
            for port in ("agent_state", "agent_state_raw", "challenge_observation"):
                builder.ExportOutput(chain.observation.GetOutputPort(port), f"{side}_{port}")
        builder.ExportInput(chain.monitor.GetInputPort("agent_step_time"), f"{side}_agent_step_time")
        builder.ExportOutput(chain.monitor.GetOutputPort("violations"), f"{side}_violations")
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
            robot = world.robot(side)
            chain.noise.Reset(chain.noise.GetMyMutableContextFromRoot(context), seed, robot.hold_home_command)
            if chain.filter is not None:
                chain.filter.Reset(chain.filter.GetMyMutableContextFromRoot(context))
            chain.monitor.Reset(chain.monitor.GetMyMutableContextFromRoot(context))
            if chain.layer is not None:
                chain.layer.Reset(chain.layer.GetMyMutableContextFromRoot(context))
                if isinstance(chain.layer, DiffIkConstraintLayer):
                    rest = chain.layer.kinematics.ee_position(robot.q_home)[:2]  # hold the home ee
                else:
                    rest = np.zeros(robot.num_joints)  # no action
                if diagram.HasInputPort(chain.input_name):
                    diagram.GetInputPort(chain.input_name).FixValue(context, rest)
            mismatch = chain.noise.SampleModelMismatch(seed, nominal)
        if mismatch is not None:
            world.SetPuckPhysics(context, **mismatch)
        for system in scripted.values():
            system.Reset(system.GetMyMutableContextFromRoot(context))

    def reset_robot(context, side, q):
        # A serve: the robot is sent home and the puck placed anew, so the filter starts over too.
        if side in scripted:
            system = scripted[side]
            system.Reset(system.GetMyMutableContextFromRoot(context))
            return
        chain = chains[side]
        if chain.filter is not None:
            chain.filter.Reset(chain.filter.GetMyMutableContextFromRoot(context))
        n = len(q)
        chain.noise.SetHeldCommand(chain.noise.GetMyMutableContextFromRoot(context), np.concatenate([q, np.zeros(n)]))
        if chain.layer is not None:
            chain.layer.Reset(chain.layer.GetMyMutableContextFromRoot(context), q)

    world.reset_hooks.append(reset_chains)
    world.robot_reset_hooks.append(reset_robot)
    return world, chains
