"""DiffIkConstraintLayer: targets reached, constraints kept, bad input handled, for both robots."""

import numpy as np
import pytest

from airhockey.diagrams.harness.safety_evaluation import RandomTargetEpisodes
from airhockey.diagrams.skills import SKILLS_DIFF_IK
from airhockey.systems.diff_ik_constraint_layer import DiffIkConstraintLayer


def drive(layer, targets, steps_each=40):
    n = layer.kinematics.n
    state = np.concatenate([layer.kinematics.spec.q_home, np.zeros(n), np.zeros(3)])
    for target in targets:
        for _ in range(steps_each):
            state = layer.step(state, np.asarray(target, float))
    return state


@pytest.mark.parametrize(
    "kind,target", [("iiwa", (0.9, 0.3)), ("iiwa", (1.15, -0.35)), ("planar", (0.9, 0.2)), ("planar", (1.1, -0.3))]
)
def test_reaches_a_table_target_at_the_ee_height(kind, target):
    layer = DiffIkConstraintLayer(kind, 0.02)
    state = drive(layer, [target], steps_each=150)
    ee = layer.kinematics.ee_position(state[: layer.kinematics.n])
    assert np.allclose(ee[:2], target, atol=0.005)
    assert ee[2] == pytest.approx(layer.kinematics.spec.ee_height, abs=0.003)


def test_targets_off_the_table_are_clipped_into_the_box():
    layer = DiffIkConstraintLayer("iiwa", 0.02)
    for target in [(0.2, 0.0), (1.0, 0.9), (1.0, -0.9), (3.0, 0.0)]:
        goal = layer.clip_target(target)
        assert goal[0] >= 0.58415 and abs(goal[1]) <= 0.47085
        assert np.hypot(*goal) <= 1.25 + 1e-9
        state = drive(layer, [target], steps_each=60)
        ee = layer.kinematics.ee_position(state[:7])
        assert ee[0] >= 0.58415 and abs(ee[1]) <= 0.47085


def test_commands_respect_the_joint_limits_with_margin():
    layer = DiffIkConstraintLayer("iiwa", 0.02)
    k = layer.kinematics
    rng = np.random.default_rng(1)
    state = np.concatenate([k.spec.q_home, np.zeros(7), np.zeros(3)])
    for _ in range(30):
        target = rng.uniform([0.3, -0.8], [2.6, 0.8])
        for _ in range(10):
            previous = state
            state = layer.step(state, target)
            q, v = state[:7], state[7:14]
            assert np.all(np.abs(q) <= 0.9 * k.q_max + 1e-9)
            assert np.all(np.abs(v) <= 0.85 * k.v_max + 1e-9)
            assert np.all(np.abs(v - previous[7:14]) <= 0.9 * k.spec.acceleration_limits * 0.02 + 1e-9)


@pytest.mark.parametrize("bad", [np.nan, np.inf])
def test_non_finite_target_brakes_and_is_counted(bad):
    layer = DiffIkConstraintLayer("iiwa", 0.02)
    state = drive(layer, [(1.2, 0.3)], steps_each=5)  # moving
    speed = np.abs(state[7:14]).max()
    after = layer.step(state, np.array([bad, 0.2]))
    assert np.all(np.isfinite(after))
    assert after[14] == 3 and after[15] == state[15] + 1
    assert np.abs(after[7:14]).max() < speed  # slowing down, not a jump to a wrong command


@pytest.mark.slow
def test_200_episodes_of_random_targets_keep_every_constraint():
    result = RandomTargetEpisodes(episodes=200, steps=150)
    assert result.episodes_with["joint_pos"] == 0
    assert result.episodes_with["ee"] == 0
    assert result.episodes_with["link"] == 0
    assert result.episodes_with["joint_vel"] == 0


@pytest.mark.parametrize(
    "start,first,then,switch",
    [((0.739, 0.043), (0.397, 0.094), (0.568, -0.108), 4), ((0.788, -0.067), (0.52, 0.437), (0.579, -0.125), 7)],
)
def test_a_fast_turning_run_at_our_end_s_face_stops_on_it(start, first, then, switch):
    """The ee driven fast into the face near the base and turned along it on the way (a hit
    circling a puck in our corner) brakes in time: the commanded ee never crosses the evaluator's
    bound x = 0.58415. (Braking at the full ee acceleration cap, these runs cross it by 0.6-1.3 cm:
    turning and braking share the cap, and the joints do not always deliver it.)"""

    layer = DiffIkConstraintLayer("iiwa", 0.02, SKILLS_DIFF_IK)
    n = layer.kinematics.n
    state = drive(layer, [start], steps_each=60)
    xs = []
    for i in range(40):
        state = layer.step(state, np.asarray(first if i < switch else then, float))
        xs.append(layer.kinematics.ee_position(state[:n])[0])
    assert np.max(np.abs(np.diff(xs))) / 0.02 > 0.5  # it got there fast
    assert min(xs) >= 0.58415, min(xs)


@pytest.mark.parametrize("fraction", [0.0, 1.5, float("nan")])
def test_a_bad_box_braking_fraction_is_rejected(fraction):
    from airhockey.systems.diff_ik_constraint_layer import DiffIkConfig

    with pytest.raises(ValueError, match="box_braking_fraction"):
        DiffIkConfig(box_braking_fraction=fraction)


def test_targets_outside_are_moved_back_along_the_line_from_the_ee():
    """``clip_target_along``: an outside target becomes the point where the line from the ee to it
    leaves the allowed box / reach (so the ee keeps its heading), an inside one is kept, and with
    the ee within ``clip_along_min_run`` of that border the nearest allowed point is taken."""
    layer = DiffIkConstraintLayer("iiwa", 0.02)
    ee = np.array([1.0, 0.25])
    for target in [(1.6, 0.45), (1.2, 0.9), (0.3, 0.1), (1.0, -0.9)]:
        goal = layer.clip_target_along(ee, target)
        w, t = goal - ee, np.asarray(target) - ee
        assert abs(w[0] * t[1] - w[1] * t[0]) < 1e-9 and 0 < w @ t < t @ t  # on the segment ee -> target
        assert np.allclose(layer.clip_target(goal), goal, atol=1e-9)  # inside ...
        beyond = goal + 1e-3 * t / np.linalg.norm(t)
        assert not np.allclose(layer.clip_target(beyond), beyond, atol=1e-6)  # ... on the border
    assert np.array_equal(layer.clip_target_along(ee, (1.1, 0.3)), (1.1, 0.3))
    near_border = np.array([1.0, 0.44])  # 2 cm from the long-wall face
    assert np.allclose(layer.clip_target_along(near_border, (1.2, 0.9)), layer.clip_target((1.2, 0.9)))


@pytest.mark.parametrize("along", [True, False])
def test_an_outside_target_is_approached_along_the_line_from_the_ee(along):
    """Driving at a target past the reach or a long wall, the ee runs straight along its line to
    the target (within 3 mm until 5 cm from the border); the nearest-point clip
    (``clip_along_line=False``) turns it by 1.5 cm and 10 cm."""
    from airhockey.systems.diff_ik_constraint_layer import DiffIkConfig

    layer = DiffIkConstraintLayer("iiwa", 0.02, DiffIkConfig(clip_along_line=along))
    start = drive(layer, [(1.0, 0.25)], steps_each=150)
    deviations = []
    for target in [(1.6, 0.45), (1.2, 0.9)]:
        state = start.copy()
        ee0 = layer.kinematics.ee_position(state[:7])[:2]
        line = (np.asarray(target) - ee0) / np.linalg.norm(np.asarray(target) - ee0)
        border = DiffIkConstraintLayer("iiwa", 0.02, DiffIkConfig(clip_along_min_run=0.0)).clip_target_along(
            ee0, target
        )
        deviation = 0.0
        for _ in range(40):
            state = layer.step(state, np.asarray(target, float))
            e = layer.kinematics.ee_position(state[:7])[:2]
            if np.linalg.norm(border - e) < 0.05:
                break
            deviation = max(deviation, abs((e - ee0) @ np.array([-line[1], line[0]])))
        deviations.append(deviation)
    if along:
        assert max(deviations) < 0.003, deviations
    else:
        assert deviations[0] > 0.01 and deviations[1] > 0.05, deviations


def test_a_bad_clip_run_is_rejected():
    from airhockey.systems.diff_ik_constraint_layer import DiffIkConfig

    with pytest.raises(ValueError, match="clip_along_min_run"):
        DiffIkConfig(clip_along_min_run=-0.01)


def test_a_stretched_arm_asked_to_turn_back_is_slowed_by_a_solve_not_by_the_joint_brake():
    """A state from a game: the hit skill's arm near its reach, moving out at 0.63 m/s, is given
    a target behind the ee. Neither the task nor a slow-down along the ee's line is within the
    joints' acceleration limits; the layer still finds a QP solution (the joint brake's own ee
    velocity), so no failed solve is counted, and the ee slows down."""

    layer = DiffIkConstraintLayer("iiwa", 0.02, SKILLS_DIFF_IK)
    k = layer.kinematics
    q = np.array([0.09352, 0.70596, 0.06469, -1.27034, 0.08457, 0.16489, 0.00097])
    v = np.array([-0.00568, 1.20718, -0.06611, 1.08498, -0.03366, -0.79295, -0.00049])
    state = layer.initial_state(q)
    state[7:14] = v
    v_ee = k.ee_jacobian(q) @ v
    assert v_ee[0] > 0.6 and k.ee_position(q)[0] > 1.18
    out = layer.step(state, np.array([1.1597, 0.1914]))
    assert out[14] == 1 and out[16] == 0  # the task had no solution; no failed solve
    assert np.linalg.norm(k.ee_jacobian(q) @ out[7:14]) < np.linalg.norm(v_ee)
    assert np.all(np.abs(out[7:14]) <= 0.85 * k.v_max + 1e-9)


def test_a_strike_direction_turns_the_arm_in_its_null_space_to_more_ee_speed_along_it():
    """Holding the ee still with a strike direction given, the posture pull raises the directional
    manipulability |d^T J|^2 while the ee stays put; without one the posture stays at home."""
    from airhockey.systems.diff_ik_constraint_layer import DiffIkConfig

    layer = DiffIkConstraintLayer("iiwa", 0.02, DiffIkConfig(strike_posture_gain=6.0))
    k = layer.kinematics
    state0 = layer.initial_state(k.spec.q_home)
    target = k.ee_position(k.spec.q_home)[:2]
    d = np.array([0.8, -0.6])

    def manipulability(q):
        f = np.array([d[0], d[1], 0.0]) @ k.ee_jacobian(q)
        return float(f @ f)

    pulled, held = state0.copy(), state0.copy()
    for _ in range(50):
        pulled = layer.step(pulled, target, direction=d)
        held = layer.step(held, target)
    q_pulled, q_held = pulled[:7], held[:7]
    assert manipulability(q_pulled) > 1.1 * manipulability(k.spec.q_home)
    assert np.linalg.norm(k.ee_position(q_pulled)[:2] - target) < 0.01
    assert np.allclose(q_held, k.spec.q_home, atol=1e-3)
    assert np.all(np.abs(pulled[7:14]) <= 0.85 * k.v_max + 1e-9)


def test_a_bad_strike_posture_gain_is_rejected():
    from airhockey.systems.diff_ik_constraint_layer import DiffIkConfig

    with pytest.raises(ValueError, match="strike_posture_gain"):
        DiffIkConfig(strike_posture_gain=-1.0)


@pytest.mark.parametrize("kind", ["iiwa", "planar"])
def test_the_layers_and_the_monitor_keep_spec_section_6_s_ee_box_from_the_table_and_the_mallet(kind):
    from airhockey.diagrams.robots import robot_spec
    from airhockey.systems.atacom_layer import AtacomLayer
    from airhockey.systems.constraint_monitor import ConstraintBounds
    from airhockey.systems.robot_frame import ee_box
    from airhockey.systems.table_geometry import TableGeometry

    box = ee_box(TableGeometry(), robot_spec(kind).mallet_radius)
    assert box == (0.58415, 0.47085)  # SPEC section 6, exactly (the monitor compares against it)
    assert (ConstraintBounds().ee_x_min, ConstraintBounds().ee_y_abs_max) == box
    layer = DiffIkConstraintLayer(kind, 0.02)
    assert layer._x_min - layer._c.table_margin == pytest.approx(box[0], abs=1e-12)
    assert layer._y_max + layer._c.table_margin == pytest.approx(box[1], abs=1e-12)
    atacom = AtacomLayer(kind, 0.02)
    assert atacom._x_min - atacom._c.ee_margin == pytest.approx(box[0], abs=1e-12)
    assert atacom._y_max + atacom._c.ee_margin == pytest.approx(box[1], abs=1e-12)
    # a wider table widens the layer's box with it
    wide = DiffIkConstraintLayer(kind, 0.02, table=TableGeometry(half_width=0.6))
    assert wide._y_max + wide._c.table_margin == pytest.approx(0.6 - robot_spec(kind).mallet_radius)


def test_a_solved_hitting_posture_turns_the_arm_to_more_strike_speed_than_the_local_gradient():
    """With the strike's contact point given, the null space is pulled toward a hitting posture
    solved there (joint-speed ellipsoid along the strike) and the ee stays put; the posture is
    kept from step to step and forgotten when the strike ends."""
    from airhockey.systems.diff_ik_constraint_layer import DiffIkConfig
    from airhockey.systems.hitting_posture import strike_speed_measure

    gradient = DiffIkConstraintLayer("iiwa", 0.02, DiffIkConfig(strike_posture_gain=12.0, strike_posture_step=1.0))
    config = DiffIkConfig(
        strike_posture_gain=12.0, strike_posture_step=1.0, strike_posture_iterations={"iiwa": 2, "planar": 0}
    )
    solved = DiffIkConstraintLayer("iiwa", 0.02, config)
    k = solved.kinematics
    n = k.n
    target = k.ee_position(k.spec.q_home)[:2]
    d = np.array([1.0, 0.0])
    limits = 0.85 * k.v_max
    a, b = gradient.initial_state(k.spec.q_home), solved.initial_state(k.spec.q_home)
    assert len(b) == len(a) + 1 + n
    for _ in range(40):
        a = gradient.step(a, target, direction=d)
        b = solved.step(b, target, direction=d, point=target)
    assert b[2 * n + 3] == 1.0
    assert strike_speed_measure(k, b[:n], d, limits) > 1.15 * strike_speed_measure(k, a[:n], d, limits)
    assert np.linalg.norm(k.ee_position(b[:n])[:2] - target) < 0.01
    assert np.all(np.abs(b[n : 2 * n]) <= 0.85 * k.v_max + 1e-9)
    after = solved.step(b, target)  # no strike: the posture is forgotten
    assert np.all(after[2 * n + 3 :] == 0.0)
    assert solved.step(b, target, direction=d)[2 * n + 3] == 0.0  # a direction without a point: the gradient


def test_a_solved_hitting_posture_for_the_planar_arm_is_rejected():
    from airhockey.systems.diff_ik_constraint_layer import DiffIkConfig

    with pytest.raises(ValueError, match="planar arm"):
        DiffIkConfig(strike_posture_iterations={"iiwa": 2, "planar": 1})
    with pytest.raises(ValueError, match="strike_posture_iterations"):
        DiffIkConfig(strike_posture_iterations={"iiwa": -1, "planar": 0})


def test_a_step_s_speed_cap_holds_the_ee_to_it_and_nan_leaves_the_layer_s_own():
    """A long run to a far target: with a step cap (the hit skill's ``max_ee_speed``) the ee's
    speed stays near it; with NaN, or a cap above the layer's, it goes well past it."""
    layer = DiffIkConstraintLayer("iiwa", 0.02, SKILLS_DIFF_IK)
    k = layer.kinematics
    start = layer.initial_state(k.spec.q_home)
    ee0 = k.ee_position(k.spec.q_home)[:2]
    target = ee0 + np.array([0.5, 0.3])
    d = (target - ee0) / np.linalg.norm(target - ee0)

    def peak_speed(cap):
        state, peak = start.copy(), 0.0
        for _ in range(20):
            state = layer.step(state, target, direction=d, max_ee_speed=cap)
            peak = max(peak, float(np.linalg.norm(k.ee_jacobian(state[:7])[:2] @ state[7:14])))
        return peak

    capped = peak_speed(0.9)
    # the joints' ee speed J(q) dq of the command, where the cap acts on the QP's ee velocity
    assert 0.85 <= capped <= 0.9 * 1.1
    assert peak_speed(float("nan")) > 1.2 * capped
    assert peak_speed(None) == peak_speed(float("nan")) == peak_speed(5.0)


@pytest.mark.parametrize("cap", [0.0, -1.0])
def test_a_bad_step_speed_cap_is_rejected(cap):
    layer = DiffIkConstraintLayer("iiwa", 0.02)
    state = layer.initial_state(layer.kinematics.spec.q_home)
    with pytest.raises(ValueError, match="max_ee_speed"):
        layer.step(state, np.array([0.9, 0.0]), max_ee_speed=cap)
