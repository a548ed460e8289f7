"""MakeWorld: the air-hockey world as one Drake diagram (DESIGN.md, "world").

::

    command[r] -> CommandInterpolator[r] --tracking_feed--> JointTracking -> MultibodyPlant (1 kHz)
                  (50 Hz: cubic, limiter,    (Multiplexer)  (1 kHz PD)      table, puck, robots
                   inverse-dynamics feed-forward)
    PuckImpacts (rim, post and mallet law) -> PortSwitch (gated) -> plant generalized forces
    velocity_filter[r] (1 kHz EMA, C++ LinearSystem), observation[r], Referee (50 Hz)

Exported ports, for each robot side ``home`` / ``away`` present in the scenario:

- input ``<side>_command``: ``[q_des; dq_des]`` (2 n), the joint state wanted at the end of the step;
- output ``<side>_observation``: the challenge layout of SPEC section 5 in that robot's frame: 20
  values for an iiwa, 12 for the planar arm; in a two-robot world an iiwa's observation has the
  other robot's ee position (x, y, z, in the observer's frame) appended (23 values);
- output ``<side>_state``: the robot's true ``[q; v]``;

and ``puck_state`` (``[x, y, yaw, x_dot, y_dot, yaw_rate]`` in the table frame T), ``referee`` (the
Referee's status vector, layout ``systems.referee.STATUS_FIELDS``), ``score``,
``contact_counts`` (rim bounces, mallet hits) and ``mallet_hits`` (per robot, in the order of the
scenario's robots).

Gravity is disabled for the robots' model instances (equivalent to perfect gravity compensation),
so the tracking controller has no gravity term; with ``gravity_compensation: challenge`` the iiwa's
mallet alone feels it. Resets (the referee's serves, robots back to home)
are applied to the Context between control steps by :class:`World`, the way a Drake user resets a
simulation; the Referee requests them and waits until they are done.
"""

import dataclasses

import numpy as np
from pydrake.geometry import SceneGraph
from pydrake.math import RigidTransform, RollPitchYaw, RotationMatrix
from pydrake.multibody.parsing import Parser
from pydrake.multibody.plant import AddMultibodyPlant, MultibodyPlant, MultibodyPlantConfig
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import Context, Diagram, DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource, LinearSystem, Multiplexer, PortSwitch

from ..systems.challenge_observation import ChallengeObservation
from ..systems.command_interpolator import CommandInterpolator
from ..systems.joint_tracking import JointTracking
from ..systems.puck_impacts import MalletSpec, PuckImpacts
from ..systems.referee import Referee
from ..systems.robot_frame import RobotFrame
from ..systems.robot_kinematics import RobotKinematics
from ..systems.robot_specs import IIWA_MALLET_WELD_PITCH, RobotSpec, model_path, robot_spec
from .scenario import RobotConfig, Scenario

# A mallet strikes the puck only while its ee is at most this far above the desired ee height (the
# evaluator's ee height tolerance, 0.02 m, plus a margin); a lifted arm carries it over the puck.
MALLET_STRIKE_TOLERANCE = 0.03
VELOCITY_EMA_GAIN = 0.274  # dq_obs <- 0.274 dq + 0.726 dq_obs at every physics step (SPEC section 4)


@dataclasses.dataclass
class RobotHandles:
    """Everything the world knows about one robot."""

    side: str
    spec: RobotSpec
    config: RobotConfig
    frame: RobotFrame
    model_instance: object
    q_indices: np.ndarray  # into the plant's positions
    v_indices: np.ndarray  # into the plant's velocities
    q_min: np.ndarray
    q_max: np.ndarray
    v_max: np.ndarray
    tau_max: np.ndarray
    kp: np.ndarray
    kd: np.ndarray
    interpolator: CommandInterpolator
    velocity_filter: LinearSystem
    observation: ChallengeObservation

    @property
    def num_joints(self) -> int:
        return self.spec.num_joints

    @property
    def q_home(self) -> np.ndarray:
        return self.spec.q_home.copy()

    @property
    def hold_home_command(self) -> np.ndarray:
        return np.concatenate([self.spec.q_home, np.zeros(self.num_joints)])


class World:
    """The built world diagram with handles to its parts, and the resets between control steps."""

    def __init__(
        self,
        *,
        scenario: Scenario,
        diagram: Diagram,
        plant: MultibodyPlant,
        scene_graph: SceneGraph,
        robots: dict,
        puck_instance,
        puck_impacts: PuckImpacts,
        referee: Referee,
        joint_tracking: JointTracking,
        meshcat=None,
        visualizer=None,
    ):
        self.scenario = scenario
        self.diagram = diagram
        self.plant = plant
        self.scene_graph = scene_graph
        self.robots: dict[str, RobotHandles] = robots
        self.puck_instance = puck_instance
        self.puck_impacts = puck_impacts
        self.referee = referee
        self.joint_tracking = joint_tracking
        self.meshcat = meshcat
        self.visualizer = visualizer
        self.control_period = scenario.control_period
        self._puck_joint = plant.GetJointByName("puck_planar", puck_instance)
        # Readings go through the subsystems' own ports, so that they work on the root Context of
        # this world's diagram or of any diagram that embeds the world.
        self._puck_port = plant.get_state_output_port(puck_instance)
        # Commands are fixed on the exported ports when the world has its own diagram; an
        # embedding diagram connects the interpolators itself.
        self._command_ports = {}
        self.reset_hooks = []  # callables (root context, seed) run at the end of Reset
        # Where ApplyPendingReset puts a robot ({side: q}); a side not named goes to q_home.
        self.reset_configurations = {}
        self.robot_reset_hooks = []  # callables (root context, side, q) run by SetRobotState
        if diagram is not None:
            self.AttachDiagram(diagram)

    def AttachDiagram(self, diagram: Diagram) -> None:
        """Makes ``diagram`` (this world's own or one that embeds it and exports ``<side>_command``)
        the one that Reset, SetCommand and WorldSimulation work on."""
        self.diagram = diagram
        self._command_ports = {
            s: diagram.GetInputPort(f"{s}_command") for s in self.robots if diagram.HasInputPort(f"{s}_command")
        }

    @property
    def sides(self) -> list[str]:
        return list(self.robots)

    def robot(self, side: str) -> RobotHandles:
        try:
            return self.robots[side]
        except KeyError:
            raise ValueError(f"no robot on side {side!r}; this world has {self.sides}") from None

    # ---------------------------------------------------------------- resets

    def Reset(self, context: Context, seed: int) -> None:
        """Puts the world at time 0: robots at home, scores cleared, the first serve placed."""
        context.SetTime(0.0)
        self.referee.Reset(self.referee.GetMyMutableContextFromRoot(context), seed)
        self.ApplyPendingReset(context)
        for hook in self.reset_hooks:
            hook(context, seed)

    def ApplyPendingReset(self, context: Context):
        """Applies the referee's pending serve, if any, and sends the robots home (SPEC section 8).

        Returns the serve's puck state, or None when nothing was pending.
        """
        referee_context = self.referee.GetMyMutableContextFromRoot(context)
        serve = self.referee.pending_serve(referee_context)
        if serve is None:
            return None
        self.SetPuckState(context, serve)
        for side in self.robots:
            self.SetRobotState(context, side, self.reset_configurations.get(side, self.robots[side].q_home))
        self.referee.AcknowledgeReset(referee_context)
        return serve

    def SetPuckState(self, context: Context, puck_state) -> None:
        """Places the puck: ``[x, y, yaw, x_dot, y_dot, yaw_rate]`` in T."""
        puck_state = np.asarray(puck_state, float)
        if puck_state.shape != (6,) or not np.all(np.isfinite(puck_state)):
            raise ValueError(f"puck state must be 6 finite numbers, got {puck_state!r}")
        plant_context = self.plant.GetMyMutableContextFromRoot(context)
        self.plant.SetPositionsAndVelocities(plant_context, self.puck_instance, puck_state)
        self.puck_impacts.ResetMemory(self.puck_impacts.GetMyMutableContextFromRoot(context), puck_state)

    def SetPuckPhysics(self, context: Context, **values) -> None:
        """Changes the impact law and the puck's damping in ``context`` (e.g. per-episode mismatch).

        Keys: PuckImpacts.PARAMETERS (the ImpactLaw fields, ``linear_damping``, ``yaw_damping``).
        The damping goes to both the plant's puck joint and the impact law, which must agree.
        """
        impacts_context = self.puck_impacts.GetMyMutableContextFromRoot(context)
        self.puck_impacts.SetParameters(impacts_context, **values)
        params = self.puck_impacts.GetParameters(impacts_context)
        plant_context = self.plant.GetMyMutableContextFromRoot(context)
        self._puck_joint.SetDampingVector(
            plant_context, [params["linear_damping"], params["linear_damping"], params["yaw_damping"]]
        )

    def puck_physics(self, context: Context) -> dict:
        return self.puck_impacts.GetParameters(self.puck_impacts.GetMyContextFromRoot(context))

    def SetRobotState(self, context: Context, side: str, q, v=None) -> None:
        """Sets a robot's joints and makes it hold ``q``: plant state, interpolator and EMA."""
        robot = self.robot(side)
        q = np.asarray(q, float)
        v = np.zeros(robot.num_joints) if v is None else np.asarray(v, float)
        plant_context = self.plant.GetMyMutableContextFromRoot(context)
        self.plant.SetPositions(plant_context, robot.model_instance, q)
        self.plant.SetVelocities(plant_context, robot.model_instance, v)
        robot.interpolator.SetHoldingState(
            robot.interpolator.GetMyMutableContextFromRoot(context), q, context.get_time()
        )
        robot.velocity_filter.GetMyMutableContextFromRoot(context).SetDiscreteState(v)
        for hook in self.robot_reset_hooks:
            hook(context, side, q)

    # ---------------------------------------------------------------- commands and readings

    def HasCommandPort(self, side: str) -> bool:
        return side in self._command_ports

    def SetCommand(self, context: Context, side: str, command) -> None:
        """Fixes ``<side>_command`` to ``[q_des; dq_des]``; rejects a wrong shape or NaN/inf."""
        robot = self.robot(side)
        command = np.asarray(command, float)
        n = robot.num_joints
        if command.shape == (2, n):
            command = command.reshape(-1)
        if command.shape != (2 * n,):
            raise ValueError(
                f"{side} command must have shape (2, {n}) or ({2 * n},) for a {robot.spec.kind}, got {command.shape}"
            )
        if not np.all(np.isfinite(command)):
            raise ValueError(f"{side} command has non-finite entries: {command}")
        if side not in self._command_ports:
            raise ValueError(
                "this world is embedded in a diagram that has not been attached "
                "(World.AttachDiagram); that diagram drives its commands"
            )
        self._command_ports[side].FixValue(context, command)

    def observation(self, context: Context, side: str) -> np.ndarray:
        """The challenge-layout observation of the robot on ``side`` (its own frame)."""
        system = self.robot(side).observation
        return system.get_output_port().Eval(system.GetMyContextFromRoot(context))

    def robot_state(self, context: Context, side: str) -> np.ndarray:
        robot = self.robot(side)
        return self.plant.get_state_output_port(robot.model_instance).Eval(self.plant.GetMyContextFromRoot(context))

    def puck_state(self, context: Context) -> np.ndarray:
        """``[x, y, yaw, x_dot, y_dot, yaw_rate]`` in the table frame T."""
        return self._puck_port.Eval(self.plant.GetMyContextFromRoot(context))

    def referee_status(self, context: Context) -> dict:
        return self.referee.status(self.referee.GetMyContextFromRoot(context))

    def contact_counts(self, context: Context) -> dict:
        """Rim bounces and mallet hits so far, and the mallet hits of each side's mallet
        (``mallet_hits_by_side``; PuckImpacts attributes a hit to the nearest mallet)."""
        impacts_context = self.puck_impacts.GetMyContextFromRoot(context)
        rim, mallet = self.puck_impacts.GetOutputPort("contact_counts").Eval(impacts_context)
        by_mallet = self.puck_impacts.GetOutputPort("mallet_hits").Eval(impacts_context)
        return {
            "rim_bounces": int(rim),
            "mallet_hits": int(mallet),
            "mallet_hits_by_side": {side: int(n) for side, n in zip(self.robots, by_mallet)},
        }

    def mallet_hit_count(self, context: Context) -> int:
        """The mallet hits so far (``contact_counts``' second entry), without the per-side split."""
        impacts_context = self.puck_impacts.GetMyContextFromRoot(context)
        return int(self.puck_impacts.GetOutputPort("contact_counts").Eval(impacts_context)[1])

    def ee_position(self, context: Context, side: str) -> np.ndarray:
        """The ee (universal joint centre / mallet disk centre) of a robot, in its robot frame."""
        robot = self.robot(side)
        plant_context = self.plant.GetMyContextFromRoot(context)
        frame = self.plant.GetFrameByName(robot.spec.ee_frame, robot.model_instance)
        p_T = frame.CalcPoseInWorld(plant_context).translation()
        return robot.frame.point_to_robot(p_T)


def MakeWorld(scenario: Scenario, meshcat=None, *, builder: DiagramBuilder | None = None) -> World:
    """Builds the world diagram of ``scenario``.

    Args:
        scenario: a validated Scenario.
        meshcat: if given, a MeshcatVisualizer is added (publishing at the control rate).
        builder: add the world's systems to this DiagramBuilder instead of building a diagram of
            its own. Nothing is exported then: the caller connects the robots' ``interpolator``
            inputs and the outputs it needs, builds the diagram and may set ``World.diagram``.
    """
    scenario.validate()
    own_builder = builder is None
    builder = builder or DiagramBuilder()
    dt = scenario.time_step
    plant, scene_graph = AddMultibodyPlant(
        MultibodyPlantConfig(
            time_step=dt,
            discrete_contact_approximation=scenario.discrete_contact_approximation,
            # The world reads the state directly; sampled outputs would cost a copy every step.
            use_sampled_output_ports=False,
        ),
        builder,
    )
    plant.set_name("plant")

    (table,) = Parser(plant, "table").AddModels(str(model_path("table.sdf")))
    plant.WeldFrames(plant.world_frame(), plant.GetFrameByName("table", table))
    (puck,) = Parser(plant, "puck").AddModels(str(model_path("puck.sdf")))
    plant.WeldFrames(plant.world_frame(), plant.GetFrameByName("puck_base", puck))
    puck_joint = plant.GetJointByName("puck_planar", puck)
    puck_joint.set_default_damping_vector(
        [scenario.puck.linear_damping, scenario.puck.linear_damping, scenario.puck.yaw_damping]
    )

    added = []
    for config in scenario.robots:
        spec = robot_spec(config.kind)
        frame = RobotFrame(config.side)
        (instance,) = Parser(plant, config.side).AddModels(str(spec.model_file))
        X_TR = RigidTransform(RollPitchYaw(0, 0, frame.yaw), frame.base_in_table)
        plant.WeldFrames(plant.world_frame(), plant.GetFrameByName(spec.base_link, instance), X_TR)
        plant.set_gravity_enabled(instance, False)
        if spec.mallet_model_file is not None:
            (mallet,) = Parser(plant, f"{config.side}_mallet").AddModels(str(spec.mallet_model_file))
            plant.WeldFrames(
                plant.GetFrameByName(spec.ee_frame, instance),
                plant.GetFrameByName("mallet", mallet),
                RigidTransform(RotationMatrix.MakeYRotation(IIWA_MALLET_WELD_PITCH)),
            )
            # The challenge's controller models the arm's gravity but not the mallet's.
            plant.set_gravity_enabled(mallet, scenario.gravity_compensation == "challenge")
        kp = np.asarray(config.kp if config.kp is not None else spec.kp, float)
        kd = np.asarray(config.kd if config.kd is not None else spec.kd, float)
        joints = [plant.GetJointByName(name, instance) for name in spec.joint_names]
        for joint, gain in zip(joints, kd):
            # The D term of the tracking PD is integrated implicitly as joint damping.
            joint.set_default_damping(joint.default_damping() + gain)
        added.append((config, spec, frame, instance, joints, kp, kd))

    plant.Finalize()

    nq, nv = plant.num_positions(), plant.num_velocities()
    # Each robot's ee (body index, position in the body frame), for the other robot's observation.
    ee_points = {}
    for config, spec, frame, instance, *_ in added:
        ee_frame = plant.GetFrameByName(spec.ee_frame, instance)
        ee_points[config.side] = (int(ee_frame.body().index()), ee_frame.GetFixedPoseInBodyFrame().translation())
    robots = {}
    tracking_robots = []
    mallets = []
    for config, spec, frame, instance, joints, kp, kd in added:
        actuators = [plant.get_joint_actuator(idx) for idx in plant.GetJointActuatorIndices(instance)]
        by_joint = {a.joint().index(): a for a in actuators}
        ordered = [by_joint[j.index()] for j in joints]
        q_indices = np.array([j.position_start() for j in joints])
        v_indices = np.array([j.velocity_start() for j in joints])
        q_min = np.array([j.position_lower_limits()[0] for j in joints])
        q_max = np.array([j.position_upper_limits()[0] for j in joints])
        v_max = np.array([j.velocity_upper_limits()[0] for j in joints])
        tau_max = np.array([a.effort_limit() for a in ordered])
        n = spec.num_joints

        # A robot-only, gravity-free plant for the tracking feed-forward (the world's robots feel no
        # gravity either).
        dynamics_plant = RobotKinematics(spec.kind).plant
        interpolator = builder.AddSystem(
            CommandInterpolator(
                name=f"{config.side}_command_interpolator",
                q_min=q_min,
                q_max=q_max,
                v_max=v_max,
                q_initial=spec.q_home,
                control_period=scenario.control_period,
                time_step=dt,
                dynamics=(dynamics_plant, dynamics_plant.CreateDefaultContext()),
                kp=kp,
                kd=kd,
            )
        )
        if own_builder:
            builder.ExportInput(interpolator.get_input_port(), f"{config.side}_command")

        # dq_obs <- g dq + (1 - g) dq_obs, a C++ discrete LinearSystem fed the robot's [q; v].
        g = VELOCITY_EMA_GAIN
        B = np.hstack([np.zeros((n, n)), g * np.eye(n)])
        velocity_filter = builder.AddSystem(
            LinearSystem(A=(1 - g) * np.eye(n), B=B, C=np.eye(n), D=np.zeros((n, 2 * n)), time_period=dt)
        )
        velocity_filter.set_name(f"{config.side}_velocity_filter")
        builder.Connect(plant.get_state_output_port(instance), velocity_filter.get_input_port())

        # SPEC section 5 defines the two-robot layout (23) for the iiwa only; the planar arm keeps 12.
        others = [s for s in ee_points if s != config.side]
        opponent_ee = ee_points[others[0]] if others and spec.kind == "iiwa" else None
        observation = builder.AddSystem(ChallengeObservation(frame, n, opponent_ee))
        if opponent_ee is not None:
            builder.Connect(plant.get_body_poses_output_port(), observation.GetInputPort("body_poses"))
        builder.Connect(plant.get_state_output_port(puck), observation.GetInputPort("puck_state"))
        builder.Connect(plant.get_state_output_port(instance), observation.GetInputPort("robot_state"))
        builder.Connect(velocity_filter.get_output_port(), observation.GetInputPort("filtered_velocity"))
        if own_builder:
            builder.ExportOutput(observation.get_output_port(), f"{config.side}_observation")
            builder.ExportOutput(plant.get_state_output_port(instance), f"{config.side}_state")

        tracking_robots.append(
            dict(
                q_indices=q_indices,
                v_indices=v_indices,
                actuator_indices=np.array([int(a.input_start()) for a in ordered]),
                kp=kp,
                kd=kd,
                tau_max=tau_max,
            )
        )
        ee_frame = plant.GetFrameByName(spec.ee_frame, instance)
        mallets.append(
            MalletSpec(
                body_index=int(ee_frame.body().index()),
                p_BE=ee_frame.GetFixedPoseInBodyFrame().translation(),
                radius=spec.mallet_radius,
                friction=config.mallet_friction if config.mallet_friction is not None else spec.mallet_friction,
                max_strike_height=frame.point_to_table([0, 0, spec.ee_height + MALLET_STRIKE_TOLERANCE])[2],
            )
        )
        robots[config.side] = RobotHandles(
            side=config.side,
            spec=spec,
            config=config,
            frame=frame,
            model_instance=instance,
            q_indices=q_indices,
            v_indices=v_indices,
            q_min=q_min,
            q_max=q_max,
            v_max=v_max,
            tau_max=tau_max,
            kp=kp,
            kd=kd,
            interpolator=interpolator,
            velocity_filter=velocity_filter,
            observation=observation,
        )

    joint_tracking = builder.AddSystem(
        JointTracking(
            robots=tracking_robots,
            num_plant_positions=nq,
            num_plant_velocities=nv,
            num_actuators=plant.num_actuated_dofs(),
            steps=scenario.steps_per_control,
            time_step=dt,
        )
    )
    builder.Connect(plant.get_state_output_port(), joint_tracking.GetInputPort("plant_state"))
    # The feeds change at 50 Hz; the C++ Multiplexer's cached output is read at 1 kHz.
    feeds = builder.AddSystem(
        Multiplexer([robots[side].interpolator.GetOutputPort("tracking_feed").size() for side in robots])
    )
    feeds.set_name("tracking_feeds")
    for i, side in enumerate(robots):
        builder.Connect(robots[side].interpolator.GetOutputPort("tracking_feed"), feeds.get_input_port(i))
    builder.Connect(feeds.get_output_port(), joint_tracking.GetInputPort("tracking_feeds"))
    builder.Connect(joint_tracking.get_output_port(), plant.get_actuation_input_port())

    puck_body = plant.GetBodyByName("puck", puck)
    table = scenario.table.geometry()
    impacts = builder.AddSystem(
        PuckImpacts(
            table=table,
            law=scenario.puck.impact_law(),
            mallets=mallets,
            puck_mass=puck_body.default_mass(),
            puck_inertia=puck_body.default_rotational_inertia().get_moments()[2],
            linear_damping=scenario.puck.linear_damping,
            yaw_damping=scenario.puck.yaw_damping,
            puck_velocity_start=puck_joint.velocity_start(),
            num_plant_velocities=nv,
            time_step=dt,
            control_period=scenario.control_period,
            gate_contacts=scenario.puck.gate_contacts,
        )
    )
    builder.Connect(plant.get_state_output_port(puck), impacts.GetInputPort("puck_state"))
    builder.Connect(plant.get_body_poses_output_port(), impacts.GetInputPort("body_poses"))
    builder.Connect(plant.get_body_spatial_velocities_output_port(), impacts.GetInputPort("body_spatial_velocities"))
    # The gate picks a zero force when no contact is possible, so the Python law is not called.
    switch = builder.AddSystem(PortSwitch(nv))
    switch.set_name("impact_gate")
    idle = switch.DeclareInputPort("no_contact")
    active = switch.DeclareInputPort("impacts")
    impacts.idle_switch_input = idle.get_index()
    impacts.active_switch_input = active.get_index()
    zero = builder.AddSystem(ConstantVectorSource(np.zeros(nv)))
    zero.set_name("zero_force")
    builder.Connect(zero.get_output_port(), idle)
    builder.Connect(impacts.GetOutputPort("generalized_force"), active)
    builder.Connect(impacts.GetOutputPort("gate"), switch.get_port_selector_input_port())
    builder.Connect(switch.get_output_port(), plant.get_applied_generalized_force_input_port())
    if own_builder:
        builder.ExportOutput(impacts.GetOutputPort("contact_counts"), "contact_counts")
        builder.ExportOutput(impacts.GetOutputPort("mallet_hits"), "mallet_hits")

    referee = builder.AddSystem(Referee(scenario.referee.rules(table), scenario.control_period))
    builder.Connect(plant.get_state_output_port(puck), referee.get_input_port())
    if own_builder:
        builder.ExportOutput(referee.GetOutputPort("status"), "referee")
        builder.ExportOutput(referee.GetOutputPort("score"), "score")
        builder.ExportOutput(plant.get_state_output_port(puck), "puck_state")

    visualizer = None
    if meshcat is not None:
        from pydrake.geometry import MeshcatVisualizer, MeshcatVisualizerParams

        visualizer = MeshcatVisualizer.AddToBuilder(
            builder, scene_graph, meshcat, MeshcatVisualizerParams(publish_period=scenario.control_period)
        )

    diagram = None
    if own_builder:
        diagram = builder.Build()
        diagram.set_name(f"world_{scenario.name}")
    return World(
        scenario=scenario,
        diagram=diagram,
        plant=plant,
        scene_graph=scene_graph,
        robots=robots,
        puck_instance=puck,
        puck_impacts=impacts,
        referee=referee,
        joint_tracking=joint_tracking,
        meshcat=meshcat,
        visualizer=visualizer,
    )


class WorldSimulation:
    """A World with its Simulator and Context, stepped one control period at a time.

    Example::

        sim = WorldSimulation(MakeWorld(load_scenario("iiwa")), seed=0)
        for _ in range(500):
            sim.step({"home": sim.world.robot("home").hold_home_command})
    """

    def __init__(self, world: World, seed: int = 0):
        if world.diagram is None:
            raise ValueError("WorldSimulation needs a World with a diagram (MakeWorld, or AttachDiagram)")
        self.world = world
        self.simulator = Simulator(world.diagram)
        self.context = self.simulator.get_mutable_context()
        self._input_ports = {}  # by name, looked up once
        self.steps = 0
        self.reset(seed)

    def reset(self, seed: int) -> None:
        self.world.Reset(self.context, seed)
        for side, robot in self.world.robots.items():
            if self.world.HasCommandPort(side):
                self.world.SetCommand(self.context, side, robot.hold_home_command)
        self.simulator.Initialize()
        self.steps = 0

    @property
    def time(self) -> float:
        return self.context.get_time()

    def step(self, commands: dict | None = None, inputs: dict | None = None):
        """Applies ``commands`` ({side: [q_des; dq_des]}; a missing side keeps its last command) and
        ``inputs`` ({diagram input port name: value}, e.g. ``home_ee_target``), advances one
        control period, then applies any reset the referee asked for.

        Returns the simulator status (``reached_termination()`` tells whether the referee ended the
        episode) and the serve applied after the step, if any.
        """
        for side, command in (commands or {}).items():
            self.world.SetCommand(self.context, side, command)
        for name, value in (inputs or {}).items():
            value = np.asarray(value, float)
            port = self._input_ports.get(name)
            if port is None:
                port = self._input_ports[name] = self.world.diagram.GetInputPort(name)
            if value.shape != (port.size(),):
                raise ValueError(f"{name} takes {port.size()} values, got shape {value.shape}")
            port.FixValue(self.context, value)
        self.steps += 1
        status = self.simulator.AdvanceTo(self.steps * self.world.control_period)
        serve = self.world.ApplyPendingReset(self.context)
        return status, serve
