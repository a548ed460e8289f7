"""The challenge baseline's parts (SPEC section 10): tracker, triggers, targets, plans, the anchored QP."""

import numpy as np
import pytest

from airhockey.diagrams.baseline_agent import BaselineAgent, BaselineAgentConfig
from airhockey.diagrams.robots import robot_spec
from airhockey.systems.anchored_qp import AnchoredQp, AnchoredQpConfig, spline_velocities
from airhockey.systems.baseline_puck_tracker import BaselinePuckTracker, PuckModel, TrackerModel
from airhockey.systems.baseline_tactics import (
    BaselineConfig,
    Tactic,
    TacticMachine,
    TacticMemory,
    can_smash,
    count_puck,
    defend_target,
    prepare_target,
    puck_stuck,
    ready_time,
    should_defend,
    smash_target,
)
from airhockey.systems.bezier_plan import BezierPlan, MalletBox

R_PUCK, R_MALLET = 0.03165, 0.04815
C = BaselineConfig()
DT = 0.02


# ------------------------------------------------------------------------------- tracker


def test_the_tracker_model_slides_with_its_damping_between_bounces():
    model = PuckModel()
    x = np.array([1.2, 0.1, -1.0, 0.5, 0.3, 2.0])
    x_next, F, Q = model.step(x)
    expected = [1.2 - 0.02, 0.1 + 0.01, -1.0 * (1 - 0.02 * 0.2125), 0.5 * (1 - 0.02 * 0.2562), 0.3 + 0.04, 2.0]
    np.testing.assert_allclose(x_next, expected, atol=1e-12)
    np.testing.assert_allclose(Q, np.diag(TrackerModel().process_variance))


@pytest.mark.parametrize("spin", [-10.0, 0.0, 10.0])
def test_the_tracker_model_maps_a_rim_bounce_in_the_rims_frame(spin):
    model = PuckModel()
    y_rim = 0.519 - R_PUCK
    # Half a step from the long rim at y = -y_rim, moving down and along +x.
    x = np.array([1.2, -y_rim + 0.01, 1.0, -1.0, 0.0, spin])
    x_next, _, Q = model.step(x)
    v_t, v_n, w = 1.0, -1.0, spin
    slip = 1.0 if v_t + w * R_PUCK >= 0 else -1.0
    m = TrackerModel()
    assert x_next[3] == pytest.approx(-m.rim_normal * v_n)
    assert x_next[2] == pytest.approx(m.rim_tangential * v_t + m.spin_to_tangential * w)
    assert x_next[5] == pytest.approx(m.spin[0] * v_t + m.spin[1] * slip * v_n + m.spin[2] * w)
    # The step is split at the crossing: half a step in, half out at the new velocity.
    assert x_next[1] == pytest.approx(-y_rim + 0.5 * 0.02 * x_next[3])
    assert Q[3, 3] > 0.05  # the bounce's velocity uncertainty


def test_the_tracker_model_stops_a_puck_that_scores_and_the_prediction_stops_at_the_line():
    model = PuckModel()
    scoring = np.array([2.45, 0.0, 2.0, 0.0, 0.0, 0.0])  # in the far goal mouth, reaching its line
    np.testing.assert_array_equal(model.step(scoring)[0], scoring)
    approaching = np.array([1.5, 0.1, -2.0, 0.0, 0.0, 0.0])
    state, t = model.predict(approaching, 1.0, stop_line=0.8)
    assert 0.8 <= state[0] < 0.8 + 2.0 * 0.02 and t == pytest.approx(round(t / 0.02) * 0.02)
    assert t == pytest.approx(0.34, abs=0.021)  # 0.7 m at about 2 m/s
    resting = np.array([1.0, 0.0, 0.0, 0.0, 0.0, 0.0])
    state, t = model.predict(resting, 0.6)
    np.testing.assert_array_equal(state, resting) and t == 0.6


def test_the_tracker_starts_at_the_first_measurement_and_follows_a_moving_puck():
    tracker = BaselinePuckTracker(7)
    context = tracker.CreateDefaultContext()
    port = tracker.GetInputPort("observation")
    model = PuckModel()
    truth = np.array([1.9, 0.0, -1.5, 0.4, 0.0, 0.0])
    for k in range(15):
        p = truth[:2]
        port.FixValue(context, np.concatenate([p, [0.0, 0, 0, 0], np.zeros(14)]))
        estimate = tracker.GetOutputPort("estimate").Eval(context)
        if k == 0:
            np.testing.assert_allclose(estimate[:4], [1.9, 0.0, 0.0, 0.0], atol=1e-3)
        context.SetDiscreteState(tracker.step(context.get_discrete_state().get_value(), [p[0], p[1], 0.0]))
        previous, truth = truth, model.step(truth)[0]
    np.testing.assert_allclose(estimate[2:4], previous[2:4], atol=0.05)


# ------------------------------------------------------------------------------- triggers


def memory(puck=(1.0, 0.1), v=(0.0, 0.0), static=0, approach=0, predicted_time=1.0):
    m = TacticMemory(
        estimate=np.array([*puck, *v, 0.0, 0.0]),
        predicted=np.array([*puck, *v, 0.0, 0.0]),
        predicted_time=predicted_time,
        buffer=np.zeros((0, 2, 7)),
    )
    m.static_count, m.approach_count = static, approach
    return m


def test_the_puck_counters_tell_static_approaching_and_transversal():
    m = memory()
    for _ in range(4):
        count_puck(m, np.array([1.0, 0.0, 0.1, 0.0]), C)
    assert m.static_count == 4 and can_smash(m, C)
    for _ in range(4):
        count_puck(m, np.array([1.2, 0.0, -2.0, 0.1]), C)
    assert m.static_count == 0 and m.approach_count == 4
    count_puck(m, np.array([1.2, 0.0, 0.1, 2.0]), C)  # across the table: not approaching
    assert m.approach_count == 0 and m.transversal_count == 1
    count_puck(m, np.array([0.7, 0.0, -2.0, 0.0]), C)  # inside the defence line: not counted
    assert m.approach_count == 0


def test_the_smash_and_prepare_triggers():
    assert can_smash(memory((1.0, 0.1), static=4), C)
    assert not can_smash(memory((1.0, 0.1), static=3), C)  # static for more than 3 steps
    assert not can_smash(memory((1.0, 0.42), static=4), C)  # by a long rim
    assert not can_smash(memory((1.35, 0.0), static=4), C)
    assert puck_stuck(memory((0.7, 0.0), static=4), C)  # short of the hit range
    assert puck_stuck(memory((1.1, 0.45), static=4), C)  # at a long rim
    assert not puck_stuck(memory((1.1, 0.2), static=4), C)
    assert not puck_stuck(memory((1.5, 0.45), static=4), C)


def test_the_defend_trigger_and_its_horizon_extension():
    m = memory((0.85, 0.2), (-2.0, 0.0), approach=4, predicted_time=0.3)
    assert should_defend(m, C, DT)
    assert not should_defend(memory((0.85, 0.2), (-2.0, 0.0), approach=3, predicted_time=0.3), C, DT)
    assert not should_defend(memory((0.85, 0.5), (-2.0, 0.0), approach=4, predicted_time=0.3), C, DT)
    assert not should_defend(memory((0.85, 0.2), (-2.0, 0.0), approach=4, predicted_time=0.08), C, DT)  # too late
    short = memory((1.4, 0.0), (-1.0, 0.0), approach=4, predicted_time=0.5)
    assert not should_defend(short, C, DT)
    assert short.predicted_time == pytest.approx(0.9)  # extended by (1.0 - 1.4) / -1.0


def test_a_new_tactic_waits_for_the_current_one_and_hands_back_to_ready():
    machine = TacticMachine("iiwa", DT)
    m = machine.initial_memory()
    m.estimate = np.array([1.0, 0.1, 0.0, 0.0, 0.0, 0.0])
    m.static_count = 5
    m.tactic, m.steps_in_tactic, m.finished = Tactic.READY, 3, False
    for _ in range(13):  # more than 15 steps in READY first
        machine.update_tactic(m)
        assert m.tactic == Tactic.READY
    machine.update_tactic(m)
    assert m.tactic == Tactic.SMASH and m.steps_in_tactic == 0 and m.new_tactic
    m.tactic, m.finished = Tactic.PREPARE, True
    m.fail_count = 0
    machine.update_tactic(m)  # the trigger failed (a smashable puck is not stuck) and it has finished
    assert m.tactic == Tactic.READY
    m.tactic, m.finished, m.fail_count = Tactic.DEFEND, False, 0
    m.steps_in_tactic = 16
    m.buffer = np.zeros((3, 2, 7))
    for _ in range(8):
        machine.update_tactic(m)
    assert m.tactic == Tactic.DEFEND  # commands left: it keeps them
    m.buffer = np.zeros((0, 2, 7))
    machine.update_tactic(m)
    assert m.tactic == Tactic.READY


def test_a_task_agent_takes_only_its_own_trigger():
    machine = TacticMachine("iiwa", DT, BaselineAgentConfig.for_task("prepare").tactics)
    m = machine.initial_memory()
    m.estimate = np.array([1.0, 0.1, 0.0, 0.0, 0.0, 0.0])
    m.static_count, m.finished = 5, True
    machine.update_tactic(m)
    assert m.tactic == Tactic.READY  # a smashable puck is not a prepare task's
    assert BaselineAgentConfig.for_task("hit").tactics.allowed == ("smash", "defend", "prepare")
    with pytest.raises(ValueError, match="unknown tactics"):
        BaselineConfig(allowed=("smash", "repel"))


# ------------------------------------------------------------------------------- targets


def test_the_smash_target_lies_inside_the_puck_on_the_line_to_the_aim():
    puck = np.array([1.0, 0.2])
    p, v = smash_target(puck, R_MALLET, 1.2, C)
    d = np.array([2.49, 0.0]) - puck
    d /= np.linalg.norm(d)
    np.testing.assert_allclose(p, puck - R_MALLET * d)
    assert np.linalg.norm(p - puck) < R_MALLET + R_PUCK - R_PUCK + 1e-12  # the centres would overlap by r_puck
    np.testing.assert_allclose(v, 1.2 * d)


def test_the_defend_prepare_and_ready_targets():
    p, v = defend_target(np.array([0.82, -0.2]), R_MALLET, C)
    np.testing.assert_allclose(p, [0.82, -0.2 + R_MALLET])
    np.testing.assert_allclose(v, [0.0, -0.05])
    contact = R_MALLET + R_PUCK
    for puck, d in [((0.7, 0.3), (-1.0, 0.2)), ((1.2, -0.45), (-0.5, -1.0)), ((0.95, 0.45), (0.0, 1.0))]:
        d = np.array(d) / np.linalg.norm(d)
        p, v = prepare_target(np.array(puck), R_MALLET, R_PUCK, C)
        np.testing.assert_allclose(p, np.array(puck) - contact * d)
        np.testing.assert_allclose(v, 0.2 * d)
    assert ready_time(np.array([0.65, 0.0, 0.1645]), C, [0.65, 0.0, 0.1645]) == 1.0
    assert ready_time(np.array([1.25, 0.0, 0.1645]), C, [0.65, 0.0, 0.1645]) == pytest.approx(1.0)
    assert ready_time(np.array([1.25, 0.45, 0.1645]), C, [0.65, 0.0, 0.1645]) == pytest.approx(0.75 / 0.6)


# ------------------------------------------------------------------------------- plans

BOX = MalletBox(1.51 - 0.974 + R_MALLET, 1.51 - 0.1, 0.519 - R_MALLET)


@pytest.mark.parametrize(
    "v0,v3", [((0.0, 0.0), (0.0, 0.0)), ((0.5, 0.3), (0.0, 0.0)), ((0.0, 0.0), (1.2, 0.1)), ((-0.4, 0.6), (1.0, -0.2))]
)
def test_a_bezier_plan_meets_its_end_points_and_velocities(v0, v3):
    plan = BezierPlan(BOX, DT)
    p0, p3 = np.array([0.65, 0.0]), np.array([0.95, 0.2])
    plan.plan(p0, np.array(v0), p3, np.array(v3), 0.615)
    assert plan.t_final == pytest.approx(0.62)  # rounded to the step
    p, v, _ = plan.point(0.0)
    np.testing.assert_allclose(p, p0, atol=1e-9)
    np.testing.assert_allclose(v, v0, atol=1e-6)
    p, v, _ = plan.point(plan.t_final)
    np.testing.assert_allclose(p, p3, atol=1e-9)
    np.testing.assert_allclose(v, v3, atol=1e-6)
    # The velocity is the derivative of the position.
    t = 0.3
    numeric = (plan.point(t + 1e-6)[0] - plan.point(t - 1e-6)[0]) / 2e-6
    np.testing.assert_allclose(plan.point(t)[1], numeric, atol=1e-5)
    samples = plan.sample(5)
    assert samples.shape == (5, 6)
    np.testing.assert_allclose(samples[-1, :2], plan.point(0.1)[0])
    assert len(plan.sample()) == 31


def test_a_replanned_bezier_continues_from_where_the_plan_was():
    plan = BezierPlan(BOX, DT)
    plan.plan(np.array([0.65, 0.0]), np.zeros(2), np.array([1.0, 0.1]), np.array([1.2, 0.0]), 0.8)
    p_then, v_then, _ = plan.point(0.1)
    plan.replan(0.1, np.array([1.0, -0.1]), np.array([1.0, -0.3]), 0.6)
    p, v, _ = plan.point(0.0)
    np.testing.assert_allclose(p, p_then, atol=1e-9)
    np.testing.assert_allclose(v, v_then, atol=1e-6)
    p, v, _ = plan.point(plan.t_final)
    np.testing.assert_allclose(p, [1.0, -0.1], atol=1e-9)
    np.testing.assert_allclose(v, [1.0, -0.3], atol=1e-6)


def test_the_inner_control_points_stay_in_the_mallet_box():
    plan = BezierPlan(BOX, DT)
    plan.plan(np.array([1.3, 0.4]), np.array([1.0, 1.0]), np.array([1.35, -0.4]), np.array([2.0, -1.0]), 0.5)
    for point in plan.points:
        assert BOX.x_min - 1e-9 <= point[0] <= BOX.x_max + 1e-9 and abs(point[1]) <= BOX.y_max + 1e-9


# ------------------------------------------------------------------------------- the anchored QP


@pytest.fixture(scope="module")
def qp():
    return AnchoredQp("iiwa", DT)


def test_the_anchored_qp_moves_the_ee_to_the_point_inside_the_limits(qp):
    q = robot_spec("iiwa").q_home.copy()
    x = qp.kin.ee_position(q)
    x_des = x + np.array([0.01, -0.008, 0.0])
    ok, dq = qp.solve(q, x_des, np.zeros(7))
    assert ok
    np.testing.assert_allclose(qp.kin.ee_jacobian(q) @ dq, (x_des - x) / DT, atol=1e-3)
    assert np.all(np.abs(dq) <= 0.9 * qp.kin.v_max + 1e-6)
    ok, _ = qp.solve(q, x + np.array([0.06, 0.0, 0.0]), np.zeros(7))  # 3 m/s: beyond the joints
    assert not ok


def test_the_anchored_qp_pulls_toward_the_anchor_in_the_null_space(qp):
    q = robot_spec("iiwa").q_home.copy()
    anchor = q + np.array([0.3, 0.0, -0.3, 0.0, 0.2, 0.0, 0.4])
    ok, dq = qp.solve(q, qp.kin.ee_position(q), anchor - q)
    assert ok
    np.testing.assert_allclose(qp.kin.ee_jacobian(q) @ dq, 0.0, atol=1e-3)  # the ee stays
    assert dq @ qp.W @ (anchor - q) > 0.0
    least_squares = AnchoredQp("iiwa", DT, AnchoredQpConfig(quadratic_scale=1.0), qp.kin)
    _, dq_ls = least_squares.solve(q, qp.kin.ee_position(q), anchor - q)
    np.testing.assert_allclose(dq, 2.0 * dq_ls, atol=1e-3)  # the reference's halved quadratic term


def test_the_joint_plan_follows_the_ee_points_and_is_a_spline(qp):
    q0 = robot_spec("iiwa").q_home.copy()
    x0 = qp.kin.ee_position(q0)
    points = np.array([x0 + [0.001 * k**2, 0.002 * k, 0.0] for k in range(1, 6)])
    ok, commands = qp.trajectory(points, q0, np.zeros(7), q0)
    assert ok and commands.shape == (5, 2, 7)
    reached = np.array([qp.kin.ee_position(q) for q in commands[:, 0]])
    np.testing.assert_allclose(reached, points, atol=3e-3)
    # Slopes of the C2 spline with the start slope given and no curvature at the end.
    y = np.vstack([q0, commands[:, 0]])
    s = np.vstack([np.zeros(7), commands[:, 1]])
    h = DT
    second = lambda i, end: (
        (6 * (y[i + 1] - y[i]) / h**2 - (4 * s[i] + 2 * s[i + 1]) / h)
        if not end
        else (-6 * (y[i + 1] - y[i]) / h**2 + (2 * s[i] + 4 * s[i + 1]) / h)
    )
    for i in range(1, 5):
        np.testing.assert_allclose(second(i - 1, True), second(i, False), atol=1e-6)
    np.testing.assert_allclose(second(4, True), 0.0, atol=1e-6)
    np.testing.assert_allclose(spline_velocities(q0, np.zeros(7), commands[:, 0], DT), commands[:, 1])


def test_the_hitting_posture_keeps_the_hit_point_and_raises_the_directional_manipulability(qp):
    q_home = robot_spec("iiwa").q_home.copy()
    hit = np.array([1.0, 0.15, 0.1645])
    d = np.array([1.0, -0.1, 0.0])
    d /= np.linalg.norm(d)
    ok, q = qp.hitting_posture(hit, d, q_home)
    for _ in range(5):  # warm-started, as the smash does at each replan
        ok, q = qp.hitting_posture(hit, d, q)
    assert ok
    np.testing.assert_allclose(qp.kin.ee_position(q), hit, atol=2e-4)
    # A plain IK solution for the same point, for comparison: the posture does better along d.
    plain = AnchoredQp("iiwa", DT, AnchoredQpConfig(posture_iterations=40), qp.kin)
    _, q_plain = plain.hitting_posture(hit, np.zeros(3), q_home)
    assert qp.manipulability(q, d) > 1.05 * qp.manipulability(q_plain, d)
    mid, half = 0.5 * (qp.kin.q_max + qp.kin.q_min), 0.5 * (qp.kin.q_max - qp.kin.q_min)
    assert np.all(np.abs(q - mid) <= 0.95 * half + 1e-9)


# ------------------------------------------------------------------------------- the agent


def observation(puck=(1.0, 0.1), v=(0.0, 0.0), q=None, kind="iiwa"):
    spec = robot_spec(kind)
    q = spec.q_home if q is None else q
    return np.concatenate([[puck[0], puck[1], 0.0, v[0], v[1], 0.0], q, np.zeros(spec.num_joints)])


@pytest.mark.parametrize("kind", ["iiwa", "planar"])
def test_the_baseline_agent_is_deterministic_and_starts_over_on_reset(kind):
    rng = np.random.default_rng(0)
    observations = [
        observation((rng.uniform(0.8, 1.3), rng.uniform(-0.3, 0.3)), (-0.5, 0.0), kind=kind) for _ in range(25)
    ]
    a, b = BaselineAgent(kind), BaselineAgent(kind)
    first = [a.draw_action(o) for o in observations]
    assert all(np.array_equal(x, b.draw_action(o)) for x, o in zip(first, observations))
    a.reset()
    assert all(np.array_equal(x, a.draw_action(o)) for x, o in zip(first, observations))


def test_the_baseline_smashes_a_resting_puck_in_its_hit_range():
    agent = BaselineAgent("iiwa")
    obs = observation((1.0, 0.1))
    tactics = []
    for _ in range(25):
        command = agent.draw_action(obs)
        tactics.append(agent.active_tactic)
        obs = np.concatenate([obs[:6], command])  # the arm follows its commands
    assert tactics[0] == Tactic.READY and Tactic.SMASH in tactics
    assert agent.memory.hit_speed == pytest.approx(1.2) or agent.memory.hit_speed < 1.2  # backed off at most
    assert np.all(np.isfinite(command))


def test_the_trackers_fast_prediction_step_is_its_full_step():
    model = PuckModel()
    rng = np.random.default_rng(3)
    for _ in range(200):
        x = np.array(
            [
                rng.uniform(0.55, 2.47),
                rng.uniform(-0.5, 0.5),
                *rng.uniform(-3, 3, 2),
                rng.uniform(-3, 3),
                rng.uniform(-10, 10),
            ]
        )
        np.testing.assert_allclose(model.advance(x), model.step(x)[0], atol=1e-12)
