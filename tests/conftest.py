"""Shared helpers: worlds built from shipped scenarios, 1 ms stepping, and ee-path commands."""

import blas_kernel  # noqa: F401  (before numpy: one BLAS kernel on every machine)
import numpy as np

from airhockey.diagrams.scenario import load_scenario
from airhockey.diagrams.world import MakeWorld, WorldSimulation
from airhockey.systems.robot_kinematics import RobotKinematics


def make_sim(name: str = "planar", overrides: str | None = None, seed: int = 0) -> WorldSimulation:
    return WorldSimulation(MakeWorld(load_scenario(name, overrides)), seed=seed)


def place_puck(sim: WorldSimulation, x, y, vx=0.0, vy=0.0, yaw_rate=0.0) -> None:
    """Puts the puck at (x, y) in T with the given velocity, at the current time."""
    sim.world.SetPuckState(sim.context, [x, y, 0.0, vx, vy, yaw_rate])


def advance_ms(sim: WorldSimulation, n: int = 1) -> None:
    """Advances n physics steps, to an exact multiple of the step (no drift from adding floats)."""
    dt = sim.world.scenario.time_step
    sim.simulator.AdvanceTo((round(sim.time / dt) + n) * dt)


def step_control(sim: WorldSimulation, commands: dict | None = None) -> None:
    """Applies commands and advances exactly one control period (no referee resets)."""
    for side, command in (commands or {}).items():
        sim.world.SetCommand(sim.context, side, command)
    advance_ms(sim, sim.world.scenario.steps_per_control)


def record_puck_ms(sim: WorldSimulation, duration: float) -> tuple[np.ndarray, np.ndarray]:
    """Advances ``duration`` seconds in 1 ms steps; returns times and puck states (after each ms).

    The referee's resets are not applied while recording (it is the raw diagram).
    """
    n = int(round(duration / sim.world.scenario.time_step))
    times, states = [], []
    for _ in range(n):
        advance_ms(sim)
        times.append(sim.time)
        states.append(sim.world.puck_state(sim.context))
    return np.array(times), np.array(states)


class EeKinematics:
    """The ee position of one robot on the world's own plant (a private Context), in R.

    It checks the world's model and frames; agents' kinematics are ``RobotKinematics``.
    """

    def __init__(self, world, side: str):
        self.robot = world.robot(side)
        self.plant = world.plant
        self.context = self.plant.CreateDefaultContext()
        self.frame = self.plant.GetFrameByName(self.robot.spec.ee_frame, self.robot.model_instance)

    def position_R(self, q) -> np.ndarray:
        self.plant.SetPositions(self.context, self.robot.model_instance, q)
        p_T = self.frame.CalcPoseInWorld(self.context).translation()
        return self.robot.frame.point_to_robot(p_T)


def ee_line_commands(world, side: str, start_R, velocity_R, ramp: float, duration: float):
    """Joint commands [q; dq] at each control tick moving the ee in a straight line in (x, y).

    The ee accelerates linearly from rest at ``start_R`` to ``velocity_R`` over ``ramp`` seconds,
    then keeps that velocity until ``duration``, at the robot's desired ee height.
    """
    vel = np.asarray(velocity_R, float)
    start = np.asarray(start_R, float)

    def path(t):
        if t < ramp:
            return start + 0.5 * vel * t * t / ramp, vel * t / ramp
        return start + vel * (0.5 * ramp + (t - ramp)), vel

    return ee_path_commands(world, side, path, duration)


def ee_path_commands(world, side: str, path, duration: float):
    """Joint commands [q; dq] at each control tick that follow ``path(t) -> (p_R, v_R)`` in (x, y)
    at the robot's desired ee height. Joint positions come from Gauss-Newton steps with a
    null-space pull toward home (for redundant arms)."""
    robot = world.robot(side)
    kin = RobotKinematics(robot.spec.kind)  # base at the origin: results are in R
    T = world.control_period
    rows = slice(0, 2) if robot.num_joints < 7 else slice(0, 3)  # the planar arm's height is fixed
    q = robot.q_home.copy()
    commands = []
    for k in range(1, int(round(duration / T)) + 1):
        p_des, v_des = path(k * T)
        p_des = np.append(p_des, robot.spec.ee_height)[rows]
        v_des = np.append(v_des, 0.0)[rows]
        for _ in range(30):
            err = p_des - kin.ee_position(q)[rows]
            J = kin.ee_jacobian(q)[rows]
            Jp = J.T @ np.linalg.inv(J @ J.T + 1e-10 * np.eye(J.shape[0]))
            null = np.eye(robot.num_joints) - Jp @ J
            q = q + Jp @ err + 0.05 * null @ (robot.q_home - q)
            if np.linalg.norm(err) < 1e-10:
                break
        J = kin.ee_jacobian(q)[rows]
        Jp = J.T @ np.linalg.inv(J @ J.T + 1e-10 * np.eye(J.shape[0]))
        commands.append(np.concatenate([q, Jp @ v_des]))
    return commands


def play_the_game_agent(puck_state, config, steps: int, on_step=None):
    """(world, sim, chain) after the agent (``config``) played ``steps`` control steps from the
    puck state ``puck_state`` (T: x, y, yaw, vx, vy, yaw rate) in the single-iiwa world (noise
    off); ``on_step(world, sim, agent)`` after each."""
    from airhockey.diagrams.agent_chain import MakeNoisyWorld
    from airhockey.diagrams.harness.evaluation import StartTaskEpisode
    from airhockey.diagrams.harness.task_episodes import TaskStart
    from airhockey.diagrams.hierarchical_agent import HierarchicalAgent
    from airhockey.systems.noise_injector import NoiseModel

    world, chains = MakeNoisyWorld(load_scenario("iiwa"), NoiseModel.off())
    sim = WorldSimulation(world, seed=0)
    StartTaskEpisode(sim, chains["home"], TaskStart(np.asarray(puck_state, float)), 0)
    agent = HierarchicalAgent("iiwa", world.control_period, config)
    agent.reset()
    observation = world.diagram.GetOutputPort("home_noisy_observation")
    for _ in range(steps):
        sim.step({"home": agent.draw_action(observation.Eval(sim.context))})
        if on_step is not None:
            on_step(world, sim, agent)
    return world, sim, chains["home"]
