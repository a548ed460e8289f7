"""Joint tracking through the command interface (SPEC section 4) and the mallet law in the world."""

import numpy as np
import pytest
from conftest import EeKinematics, advance_ms, ee_line_commands, make_sim, place_puck, step_control

from airhockey.systems.puck_impacts import ImpactLaw


def joint_cubic(q0, q1, duration, T):
    """[q; dq] commands at each control tick along a joint-space cubic with zero end velocities."""
    out = []
    n = int(round(duration / T))
    for k in range(1, n + 1):
        s = k / n
        q = q0 + (q1 - q0) * (3 * s * s - 2 * s**3)
        dq = (q1 - q0) * (6 * s - 6 * s * s) / duration
        out.append(np.concatenate([q, dq]))
    return out


TARGETS = {
    "planar": np.array([-0.6, 0.9, 1.6]),
    "iiwa": np.array([0.35, 0.15, -0.2, -1.45, 0.3, 0.65, 0.5]),
}


@pytest.mark.parametrize("scenario,side", [("planar", "home"), ("iiwa", "home"), ("iiwa_vs_iiwa", "away")])
def test_joint_cubic_is_tracked_to_5_mm(scenario, side):
    sim = make_sim(scenario)
    robot = sim.world.robot(side)
    kin = EeKinematics(sim.world, side)
    target = TARGETS[robot.spec.kind]
    commands = joint_cubic(robot.q_home, target, 1.0, sim.world.control_period)
    errors = []
    for command in commands:
        step_control(sim, {side: command})
        errors.append(
            np.linalg.norm(kin.position_R(command[: robot.num_joints]) - sim.world.ee_position(sim.context, side))
        )
    assert errors[-1] < 0.005, errors[-1]
    assert max(errors) < 0.01, max(errors)  # during the motion too


@pytest.mark.parametrize("scenario", ["planar", "iiwa"])
def test_joint_limits_hold_against_commands_beyond_them(scenario):
    sim = make_sim(scenario)
    robot = sim.world.robot("home")
    n = robot.num_joints
    beyond = np.concatenate([robot.q_max + 0.5, np.zeros(n)])
    worst = -np.inf
    for _ in range(200):  # 4 s: every joint reaches its limit region
        step_control(sim, {"home": beyond})
        q = sim.world.robot_state(sim.context, "home")[:n]
        worst = max(worst, np.max(q - robot.q_max))
        table = robot.interpolator.GetOutputPort("setpoints").Eval(robot.interpolator.GetMyContextFromRoot(sim.context))
        _, q_sp, v_sp, _ = robot.interpolator.unpack_table(table)
        assert np.all(q_sp <= robot.q_max + 1e-12)
        assert np.all(np.abs(v_sp) <= robot.v_max + 1e-12)
    assert worst <= 1e-3, worst
    q = sim.world.robot_state(sim.context, "home")[:n]
    assert np.all(q > robot.q_max - 0.05)  # it did go to the limits, not stop short


@pytest.mark.parametrize("scenario,speed", [("planar", 0.5), ("planar", 1.0), ("iiwa", 0.4), ("iiwa", 0.8)])
def test_mallet_through_resting_puck_gives_configured_speed_ratio(scenario, speed):
    sim = make_sim(scenario)
    world, robot = sim.world, sim.world.robot("home")
    kin = EeKinematics(world, "home")
    start = kin.position_R(robot.q_home)[:2]
    ramp = 0.15
    commands = ee_line_commands(world, "home", start, [speed, 0.0], ramp=ramp, duration=0.5)
    # The puck waits on the line, so that the mallet reaches it 0.1 s into the constant-speed phase.
    contact_x = start[0] + 0.5 * speed * ramp + 0.1 * speed
    puck_R = [contact_x + robot.spec.mallet_radius + 0.03165, start[1]]
    puck_T = robot.frame.point_to_table(puck_R)
    place_puck(sim, puck_T[0], puck_T[1])
    frame = world.plant.GetFrameByName(robot.spec.ee_frame, robot.model_instance)
    plant_context = world.plant.GetMyContextFromRoot(sim.context)
    log = []  # (mallet xy, mallet v, puck xy) before each step, puck v after it
    for command in commands:
        world.SetCommand(sim.context, "home", command)
        for _ in range(world.scenario.steps_per_control):
            mallet = frame.CalcPoseInWorld(plant_context).translation()[:2]
            mallet_v = frame.CalcSpatialVelocityInWorld(plant_context).translational()[:2]
            puck = world.puck_state(sim.context)[:2]
            advance_ms(sim)
            log.append((mallet, mallet_v, puck, world.puck_state(sim.context)[3:5]))
    k = next((i for i, entry in enumerate(log) if np.linalg.norm(entry[3]) > 1e-9), None)
    assert k is not None, "the mallet never reached the puck"
    mallet, mallet_v, puck, puck_v = log[k]
    assert abs(np.linalg.norm(mallet_v) - speed) < 0.15 * speed  # the arm drove at about that speed
    ratio = np.linalg.norm(puck_v) / np.linalg.norm(mallet_v)
    # At constant speed the law's look-ahead (v + a contact_time) adds nothing: 1 + e(speed).
    expected = 1.0 + ImpactLaw().mallet_e(np.linalg.norm(mallet_v))
    assert abs(ratio - expected) <= 0.03 * expected, (ratio, expected)
    # The puck leaves along the line of centres (the mallet's small lateral tracking error tilts it).
    normal = (puck - mallet) / np.linalg.norm(puck - mallet)
    assert abs(puck_v @ normal / (mallet_v @ normal) - expected) <= 0.01
    direction = puck_v / np.linalg.norm(puck_v)
    assert abs(normal[0] * direction[1] - normal[1] * direction[0]) < 0.03


def test_challenge_gravity_compensation_leaves_the_iiwa_sitting_low_as_measured():
    """SPEC 2: the challenge's controller leaves the mallet out of its gravity model, and its arm
    holds home 1.8 mm back and 2.5 mm low of the set-point (q2 +1.3, q4 -1.7, q6 +0.9 mrad)."""
    for mode in ("perfect", "challenge"):
        sim = make_sim("iiwa", f"gravity_compensation: {mode}")
        robot = sim.world.robot("home")
        kin = EeKinematics(sim.world, "home")
        hold = np.concatenate([robot.q_home, np.zeros(robot.num_joints)])
        for _ in range(100):  # 2 s: settled
            step_control(sim, {"home": hold})
        dq = 1000 * (sim.world.robot_state(sim.context, "home")[: robot.num_joints] - robot.q_home)
        offset = 1000 * (sim.world.ee_position(sim.context, "home") - kin.position_R(robot.q_home))
        if mode == "perfect":
            assert np.max(np.abs(offset)) < 0.01 and np.max(np.abs(dq)) < 0.01, (offset, dq)
        else:
            assert abs(offset[0] + 1.8) <= 0.5 and abs(offset[2] + 2.5) <= 0.5 and abs(offset[1]) < 0.1, offset
            assert np.allclose(dq[[1, 3, 5]], [1.3, -1.7, 0.9], atol=0.3), dq
            assert np.max(np.abs(dq[[0, 2, 4, 6]])) < 0.1, dq
