"""The ConstraintMonitor reproduces each penalty rule of SPEC section 6 on hand-made trajectories."""

import numpy as np
import pytest
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder

from airhockey.diagrams.robots import robot_spec
from airhockey.systems.constraint_monitor import ConstraintMonitor, computation_penalty

IIWA = robot_spec("iiwa")
Q_HOME = IIWA.q_home
V_MAX = np.array([1.4835, 1.4835, 1.7453, 1.3090, 2.2689, 2.3562, 2.3562])
Q_MAX = np.array([2.96706, 2.0944, 2.96706, 2.0944, 2.96706, 2.0944, 3.05433])


def run(states, step_times=None, kind="iiwa"):
    """Feeds (q, dq) pairs, one per control step, through a monitor; returns its report."""
    builder = DiagramBuilder()
    monitor = builder.AddSystem(ConstraintMonitor(kind, 0.02))
    builder.ExportInput(monitor.GetInputPort("observation"), "observation")
    builder.ExportInput(monitor.GetInputPort("agent_step_time"), "agent_step_time")
    diagram = builder.Build()
    simulator = Simulator(diagram)
    context = simulator.get_mutable_context()
    step_times = step_times if step_times is not None else [0.001] * len(states)
    for k, ((q, dq), dt) in enumerate(zip(states, step_times)):
        diagram.GetInputPort("observation").FixValue(context, np.concatenate([np.zeros(6), q, dq]))
        diagram.GetInputPort("agent_step_time").FixValue(context, [dt])
        simulator.AdvanceTo((k + 1) * 0.02)
    return monitor.Report(monitor.GetMyContextFromRoot(context))


def hold(q, dq=None, steps=10):
    return [(np.asarray(q, float), np.zeros(7) if dq is None else np.asarray(dq, float))] * steps


def with_joint(index, value, base=Q_HOME):
    q = base.copy()
    q[index] = value
    return q


def test_home_is_clean():
    report = run(hold(Q_HOME))
    assert report.steps == 10
    assert not any(report.violated.values()) and report.penalty_points == 0


def test_joint_pos_costs_2_points_once_per_episode():
    # Joint 7 turns the tool about its own axis: the ee does not move, only the limit is crossed.
    states = hold(Q_HOME, steps=5) + hold(with_joint(6, 0.96 * Q_MAX[6]), steps=10) + hold(Q_HOME, steps=5)
    report = run(states)
    assert report.violation_steps == {"joint_pos": 10, "joint_vel": 0, "ee": 0, "link": 0}
    assert report.penalty_points == 2.0
    assert run(hold(with_joint(6, 0.94 * Q_MAX[6]))).penalty_points == 0  # inside 95 %


def test_joint_vel_costs_1_point():
    dq = np.zeros(7)
    dq[6] = -0.96 * V_MAX[6]
    report = run(hold(Q_HOME, dq, steps=3))
    assert report.violated == {"joint_pos": False, "joint_vel": True, "ee": False, "link": False}
    assert report.penalty_points == 1.0


def test_ee_outside_the_table_box_costs_3_points():
    # Base yaw of 0.9 rad swings the ee to (0.404, 0.509): x < 0.58415 and |y| > 0.47085.
    report = run(hold(with_joint(0, 0.9)))
    assert report.violated == {"joint_pos": False, "joint_vel": False, "ee": True, "link": False}
    assert report.penalty_points == 3.0
    assert run(hold(with_joint(0, 0.4))).penalty_points == 0  # ee at (0.599, 0.253)


def test_ee_height_band_is_checked():
    q = with_joint(5, Q_HOME[5] + 0.1)  # the wrist pitch lifts the ee out of the +-2 cm band
    report = run(hold(q))
    assert report.violated["ee"] and report.penalty_points == 3.0


def test_low_elbow_costs_3_points_for_link():
    # Shoulder pitched forward by 1.95 rad (inside 95 % of 2.0944): elbow at z = 0.36 + 0.42 cos(1.95).
    report = run(hold(with_joint(1, 1.95)))
    assert report.violated["link"] and not report.violated["joint_pos"]
    assert report.penalty_points == 3.0 + 3.0 * report.violated["ee"]


@pytest.mark.parametrize(
    "times,points",
    [
        ([0.001] * 10, 0.0),
        ([0.001] * 9 + [0.03], 0.5),
        ([0.001] * 9 + [0.15], 1.0),
        ([0.001] * 9 + [0.25], 2.0),
        ([0.021] * 10, 2.0),  # mean above 20 ms
    ],
)
def test_computation_time_rule(times, points):
    report = run(hold(Q_HOME), step_times=times)
    assert report.computation_penalty == points
    assert report.penalty_points == points


def test_computation_penalty_thresholds():
    assert computation_penalty(0.02, 0.001) == 0.0
    assert computation_penalty(0.0201, 0.001) == 0.5
    assert computation_penalty(0.1001, 0.001) == 1.0
    assert computation_penalty(0.05, 0.0201) == 2.0


def test_planar_arm_has_no_link_rule():
    spec = robot_spec("planar")
    report = run([(spec.q_home, np.zeros(3))] * 5, kind="planar")
    assert report.penalty_points == 0 and report.violation_steps["link"] == 0


def test_negative_step_time_is_rejected():
    with pytest.raises(Exception, match="agent_step_time must be a finite time"):
        run(hold(Q_HOME, steps=2), step_times=[0.001, -1.0])
