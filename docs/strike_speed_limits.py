"""What limits a polar strike's ee speed (docs/game_tactics.md, "Faster strikes").

Plays one hit-task episode (single iiwa, noise off, the hit task's agent; ``--previous``: the
strike settings before the faster strike) and, at each step of the strike, prints the ee speed
reached, the least-norm cut of the DiffIK (the speed at which J+ V meets 0.95 x 0.85 of the
joint velocity limits), the largest speed the joints allow along the strike at that posture
(a linear program, every joint within 0.85 of its limit, the height held) and, for the first
strike step, the largest such speed over the null space at that ee point (a random search:
joints within 0.9 of their position limits, elbow and wrist above 0.40 m).

    python docs/strike_speed_limits.py [--seed 11] [--episode 0] [--previous]
"""

import argparse
import dataclasses

import numpy as np
from pydrake.solvers import MathematicalProgram, Solve

from airhockey.diagrams.agent_chain import MakeNoisyWorld
from airhockey.diagrams.harness.evaluation import StartTaskEpisode
from airhockey.diagrams.harness.task_episodes import TaskEpisodes
from airhockey.diagrams.hierarchical_agent import HierarchicalAgent, HierarchicalAgentConfig
from airhockey.diagrams.scenario import load_scenario
from airhockey.diagrams.world import WorldSimulation
from airhockey.systems.hit_skill import ACCELERATE, FINAL, STRIKE
from airhockey.systems.noise_injector import NoiseModel
from airhockey.systems.robot_frame import BASE_X
from airhockey.systems.robot_kinematics import RobotKinematics
from airhockey.systems.skill import Skill

FRACTION = 0.85  # the DiffIK's joint velocity bound


def lp_speed(k: RobotKinematics, q, d) -> float:
    """The largest ee speed along ``d`` (x, y) with |dq| <= FRACTION v_max and no height change."""
    J = k.ee_jacobian(q)[:3]
    prog = MathematicalProgram()
    dq = prog.NewContinuousVariables(k.n)
    s = prog.NewContinuousVariables(1)[0]
    for i in range(2):
        prog.AddLinearEqualityConstraint(J[i] @ dq - s * d[i] == 0)
    prog.AddLinearEqualityConstraint(J[2] @ dq == 0)
    prog.AddBoundingBoxConstraint(-FRACTION * k.v_max, FRACTION * k.v_max, dq)
    prog.AddLinearCost(-s)
    return float(Solve(prog).GetSolution(s))


def least_norm_cut(k: RobotKinematics, q, d, headroom: float) -> float:
    v = np.linalg.pinv(k.ee_jacobian(q)[:3]) @ np.array([d[0], d[1], 0.0])
    return 1.0 / float(np.max(np.abs(v) / (headroom * FRACTION * k.v_max)))


def best_null_space_speed(k: RobotKinematics, q0, d, iterations: int = 400, seed: int = 0) -> float:
    rng = np.random.default_rng(seed)
    p0 = k.ee_position(q0)
    best_q, best = q0.copy(), lp_speed(k, q0, d)
    for _ in range(iterations):
        J = k.ee_jacobian(best_q)[:3]
        q = best_q + (np.eye(k.n) - np.linalg.pinv(J) @ J) @ rng.normal(0.0, 0.08, k.n)
        for _ in range(5):
            q = q + np.linalg.pinv(k.ee_jacobian(q)[:3]) @ (p0 - k.ee_position(q))
        if (
            np.linalg.norm(k.ee_position(q) - p0) > 1e-4
            or np.any(q < 0.9 * k.q_min)
            or np.any(q > 0.9 * k.q_max)
            or np.any(k.link_heights(q) < 0.40)
        ):
            continue
        s = lp_speed(k, q, d)
        if s > best:
            best, best_q = s, q
    return best


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--seed", type=int, default=11)
    p.add_argument("--episode", type=int, default=0)
    p.add_argument("--previous", action="store_true", help="the strike settings before the faster strike")
    args = p.parse_args()
    config = HierarchicalAgentConfig.for_task("hit")
    if args.previous:
        config = dataclasses.replace(
            config,
            diff_ik=dataclasses.replace(
                config.diff_ik, speed_headroom=0.95, strike_posture_gain=6.0, strike_posture_step=0.2
            ),
            skills=dataclasses.replace(config.skills, hit=dataclasses.replace(config.skills.hit, max_run=None)),
        )
    world, chains = MakeNoisyWorld(load_scenario("iiwa"), NoiseModel.off())
    sim = WorldSimulation(world, seed=0)
    StartTaskEpisode(sim, chains["home"], TaskEpisodes("hit", "iiwa", args.seed).start(args.episode), args.episode)
    agent = HierarchicalAgent("iiwa", world.control_period, config)
    agent.reset()
    k = RobotKinematics("iiwa")
    observation = world.diagram.GetOutputPort("home_noisy_observation")
    hit = agent.systems.skills[Skill.HIT]
    previous_ee, first = world.ee_position(sim.context, "home"), True
    hits = world.mallet_hit_count(sim.context)
    print(f"{'step':>4} {'ee speed':>9} {'least-norm cut':>15} {'LP at posture':>14}")
    for step in range(300):
        sim.step({"home": agent.draw_action(observation.Eval(sim.context))})
        ee = world.ee_position(sim.context, "home")
        speed = float(np.hypot(*(ee - previous_ee)[:2])) / world.control_period
        previous_ee = ee
        phase = int(hit.memory(hit.GetMyContextFromRoot(agent.context))[0])
        if agent.active_skill == Skill.HIT and phase in (ACCELERATE, FINAL, STRIKE):
            q = world.robot_state(sim.context, "home")[: k.n]
            puck = world.puck_state(sim.context)[:2] + np.array([BASE_X, 0.0])
            d = (puck - ee[:2]) / np.linalg.norm(puck - ee[:2])
            print(
                f"{step:>4} {speed:>9.2f} {least_norm_cut(k, q, d, config.diff_ik.speed_headroom):>15.2f} "
                f"{lp_speed(k, q, d):>14.2f}"
            )
            if first:
                print(f"     best over the null space at this ee point: {best_null_space_speed(k, q, d):.2f} m/s")
                first = False
        if world.mallet_hit_count(sim.context) > hits:
            print(f"contact at step {step}")
            break


if __name__ == "__main__":
    main()
