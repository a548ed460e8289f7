"""EvaluatePuckFilter: the PuckKalmanFilter against the true puck, over seeded random serves."""

import collections
import dataclasses

import numpy as np

from ...systems.noise_injector import NoiseModel
from ...systems.puck_kalman_filter import KalmanConfig
from ..agent_chain import MakeNoisyWorld
from ..scenario import load_scenario
from ..simulate import scenario_with_serve_speed
from ..world import WorldSimulation


@dataclasses.dataclass
class FilterErrors:
    """RMS errors (norms of the 2-D error vectors) over the evaluated steps."""

    position_rms: float  # [m], of the error's norm (both axes)
    position_rms_per_axis: float  # [m], over x and y separately (the norm's RMS / sqrt(2))
    velocity_rms: float  # [m/s]
    finite_difference_velocity_rms: float  # raw differences of the noisy positions [m/s]
    measurement_position_rms: float  # the noisy positions themselves [m]
    velocity_rms_after_bounce: dict  # steps after a bounce (0: the step of the bounce) -> RMS
    velocity_rms_steady: float  # steps more than 3 after any bounce
    steps: int
    bounces: int

    def to_dict(self) -> dict:
        return dataclasses.asdict(self)


def EvaluatePuckFilter(
    *,
    episodes: int = 200,
    steps: int = 75,
    seed: int = 0,
    noise: NoiseModel = NoiseModel(),
    kalman: KalmanConfig = KalmanConfig(),
    serve_speed=(1.0, 3.0),
) -> FilterErrors:
    """Serves the puck ``episodes`` times (seeds seed, seed+1, ...) in the ``iiwa`` scenario with the
    home robot holding home, and compares the home filter's estimate with the truth every step.

    Not evaluated: the steps before the filter has taken 5 measurements (it starts from rest), and
    the steps within 10 control steps of the puck being near the mallet (within 8 cm of contact),
    whose hits the filter does not model. Episodes end at the first referee call.
    """
    scenario = scenario_with_serve_speed(load_scenario("iiwa"), serve_speed)
    world, chains = MakeNoisyWorld(scenario, noise=noise, kalman=kalman)
    sim = WorldSimulation(world, seed=seed)
    chain = chains["home"]
    frame = world.robot("home").frame
    estimate_port = world.diagram.GetOutputPort("home_puck_estimate")
    observation_port = world.diagram.GetOutputPort("home_noisy_observation")
    reach = world.scenario.table.puck_radius + world.robot("home").spec.mallet_radius + 0.08
    pos, vel, fd, meas, steady = [], [], [], [], []
    by_offset = collections.defaultdict(list)
    bounces = 0
    for episode in range(episodes):
        sim.reset(seed + episode)
        previous_z = previous_truth = None
        last_bounce = last_near_mallet = -(10**6)
        for k in range(steps):
            _, serve = sim.step()
            if serve is not None:
                break
            truth = frame.puck_to_robot(world.puck_state(sim.context))
            estimate = estimate_port.Eval(sim.context)
            z = observation_port.Eval(sim.context)
            if previous_truth is not None and np.any(np.sign(truth[3:5]) != np.sign(previous_truth[3:5])):
                last_bounce = k
                bounces += 1
            if np.linalg.norm(world.ee_position(sim.context, "home")[:2] - truth[:2]) < reach:
                last_near_mallet = k
            updates = chain.filter.stats(chain.filter.GetMyContextFromRoot(sim.context))["updates"]
            if updates >= 5 and k - last_near_mallet > 10:
                pos.append(np.linalg.norm(estimate[:2] - truth[:2]))
                v_error = np.linalg.norm(estimate[2:4] - truth[3:5])
                vel.append(v_error)
                meas.append(np.linalg.norm(z[:2] - truth[:2]))
                if previous_z is not None:
                    fd.append(np.linalg.norm((z[:2] - previous_z) / world.control_period - truth[3:5]))
                offset = k - last_bounce
                if offset <= 6:
                    by_offset[offset].append(v_error)
                if offset > 3:
                    steady.append(v_error)
            previous_z, previous_truth = z[:2].copy(), truth

    def rms(values):
        return float(np.sqrt(np.mean(np.square(values)))) if values else float("nan")

    return FilterErrors(
        position_rms=rms(pos),
        position_rms_per_axis=rms(pos) / np.sqrt(2.0),
        velocity_rms=rms(vel),
        finite_difference_velocity_rms=rms(fd),
        measurement_position_rms=rms(meas),
        velocity_rms_after_bounce={o: rms(v) for o, v in sorted(by_offset.items())},
        velocity_rms_steady=rms(steady),
        steps=len(pos),
        bounces=bounces,
    )
