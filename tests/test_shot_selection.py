"""Shot selection: the puck's path through the rim law, bank aims, margins against a mallet, and
the hit skill's choice as an output port."""

import math

import numpy as np
import pytest

from airhockey.systems.hit_skill import HitConfig, HitSkill
from airhockey.systems.observation_builder import agent_state_layout
from airhockey.systems.puck_impacts import ImpactLaw
from airhockey.systems.robot_frame import BASE_X
from airhockey.systems.shot_selection import (
    BANK_LEFT,
    BANK_RIGHT,
    DIRECT,
    DIRECT_LEFT,
    DIRECT_RIGHT,
    SHOTS,
    ShotConfig,
    aim_point,
    bank_aim,
    choose_shot,
    evaluate_shots,
    shot_margin,
    trace_shot,
)
from airhockey.systems.table_geometry import TableGeometry

TABLE = TableGeometry()
LINE = BASE_X + TABLE.half_length
WALL = TABLE.half_width - TABLE.puck_radius


def test_a_direct_shot_crosses_the_goal_line_on_its_straight_line_at_the_damped_time():
    start, v = np.array([0.8, -0.2]), np.array([1.2, 0.1])
    segments, (y, t, speed) = trace_shot(start, v, damping_rate=0.5)
    assert len(segments) == 1
    u = (LINE - start[0]) / v[0]  # path length in units of v0
    assert y == pytest.approx(start[1] + v[1] * u)
    assert t == pytest.approx(-math.log(1.0 - 0.5 * u) / 0.5)
    assert speed == pytest.approx(np.linalg.norm(v) * math.exp(-0.5 * t))


def test_a_slide_that_stops_short_of_the_goal_line_has_no_crossing():
    _, crossing = trace_shot([0.8, 0.0], [0.5, 0.0], damping_rate=0.5)  # travels at most 1 m
    assert crossing is None


def test_a_bounce_follows_the_rim_law():
    law = ImpactLaw()
    start, v = np.array([0.8, 0.2]), np.array([1.5, 0.6])
    segments, crossing = trace_shot(start, v, law=law, damping_rate=0.0, max_bounces=1)
    assert len(segments) == 2 and crossing is not None
    (_, _, _, t_bounce), (p1, v1, _, _) = segments
    assert p1[1] == pytest.approx(WALL)
    v_n, v_t, _ = law.rim_bounce(-v[1], v[0], 0.0, TABLE.puck_radius)
    assert v1 == pytest.approx([v_t, -v_n])
    assert v1[1] == pytest.approx(-law.rim_e(math.hypot(*v)) * v[1])  # the normal part is reversed and reduced
    # a second bounce is not allowed: a steeper shot that needs it has no crossing
    _, steep = trace_shot(start, [0.4, 1.5], law=law, damping_rate=0.0, max_bounces=1)
    assert steep is None


@pytest.mark.parametrize("side", [1.0, -1.0])
def test_a_bank_aim_sends_the_puck_off_the_rim_into_the_middle_of_the_goal(side):
    puck = np.array([0.85, -0.1 * side])
    aim = bank_aim(puck, side, 0.0, 1.6)
    assert aim is not None and aim[1] == pytest.approx(side * WALL) and puck[0] < aim[0] < LINE
    d = aim - puck
    segments, (y, _, _) = trace_shot(puck, 1.6 * d / np.linalg.norm(d))
    assert len(segments) == 2
    assert abs(y) < 1e-3


def test_without_an_opponent_the_direct_shot_at_the_centre_is_taken():
    shot, aim, margin = choose_shot([0.8, 0.1], [np.nan, np.nan])
    assert shot == DIRECT and aim == pytest.approx([LINE, 0.0]) and margin == math.inf


def test_the_margin_is_negative_when_the_mallet_sits_on_the_path_and_positive_when_it_is_far():
    start = np.array([0.8, 0.0])
    segments, _ = trace_shot(start, [2.5, 0.0])
    slow = ShotConfig(opponent_speed=0.3)
    assert shot_margin(segments, [LINE - 0.1, 0.0], slow) < 0.0
    assert shot_margin(segments, [LINE - 0.1, 0.45], slow) > 0.0
    assert shot_margin(segments, [LINE - 0.1, 0.45], slow) > shot_margin(segments, [LINE - 0.1, 0.2], slow)
    assert shot_margin(segments, [LINE - 0.1, 0.45]) < shot_margin(segments, [LINE - 0.1, 0.45], slow)


@pytest.mark.parametrize("mallet_y, expected", [(0.08, (DIRECT_RIGHT, BANK_RIGHT)), (-0.08, (DIRECT_LEFT, BANK_LEFT))])
def test_the_shot_goes_to_the_side_of_the_mouth_the_mallet_covers_least(mallet_y, expected):
    config = ShotConfig(shot_speed=2.5, offset_cost=0.0, bank_cost=0.0)
    shot, _, _ = choose_shot([0.9, 0.0], [LINE - 0.08, mallet_y], config=config)
    assert shot in expected


def test_every_shot_built_reaches_the_goal_mouth():
    config = ShotConfig(shot_speed=2.0)
    shots = evaluate_shots([0.9, -0.15], [LINE - 0.1, 0.0], config)
    assert {shot for shot, _, _ in shots} == set(range(len(SHOTS)))
    for shot, aim, _ in shots:
        d = aim - np.array([0.9, -0.15])
        _, (y, _, _) = trace_shot([0.9, -0.15], 2.0 * d / np.linalg.norm(d))
        assert abs(y) < TABLE.goal_half_width - TABLE.puck_radius
    assert aim_point(DIRECT_LEFT, [0.9, 0.0], config)[1] == pytest.approx(config.direct_offset)


def test_bad_shot_configs_are_rejected():
    with pytest.raises(ValueError, match="shot_speed"):
        ShotConfig(shot_speed=0.0)
    with pytest.raises(ValueError, match="opponent_reaction"):
        ShotConfig(opponent_reaction=-1.0)
    with pytest.raises(ValueError, match="shot_every"):
        HitConfig(shot_every=0)


def _state(skill, puck, ee):
    names = agent_state_layout(7)
    s = np.zeros(skill.view.size)
    s[0:2] = puck
    s[names.index("ee_x") : names.index("ee_x") + 2] = ee
    return s


def test_the_hit_skill_outputs_its_chosen_shot_and_aims_its_circle_at_it():
    """With the opponent's ee seen on the left of its goal, a fast strike's shot goes right, and
    the shot port tells which, with the aim point and margin; unconnected, it is the direct shot."""
    config = HitConfig(shots=ShotConfig(shot_speed=2.5, offset_cost=0.0, bank_cost=0.0, switch_cost=0.0))
    skill = HitSkill(7, 0.04815, 0.02, config)
    context = skill.CreateDefaultContext()
    skill.GetInputPort("agent_state").FixValue(context, _state(skill, [0.9, 0.0], [0.75, 0.0]))
    shot = skill.GetOutputPort("shot").Eval(context)
    assert int(shot[0]) == DIRECT and shot[1:3] == pytest.approx(config.goal) and shot[3] == math.inf
    direct_target = skill.GetOutputPort("ee_target").Eval(context).copy()
    skill.GetInputPort("opponent_ee").FixValue(context, [LINE - 0.08, 0.08, 0.1])
    shot = skill.GetOutputPort("shot").Eval(context)
    assert int(shot[0]) in (DIRECT_RIGHT, BANK_RIGHT) and shot[2] < 0.0 and math.isfinite(shot[3])
    # the circling target follows the new aim
    assert not np.allclose(skill.GetOutputPort("ee_target").Eval(context), direct_target)


def test_the_hit_skill_gives_the_layer_its_strike_direction_from_the_puck_to_the_aim():
    skill = HitSkill(7, 0.04815, 0.02, HitConfig())
    context = skill.CreateDefaultContext()
    puck = np.array([0.9, 0.2])
    skill.GetInputPort("agent_state").FixValue(context, _state(skill, puck, [0.75, 0.0]))
    direction = skill.GetOutputPort("strike_direction").Eval(context)
    expected = (np.asarray(HitConfig().goal) - puck) / np.linalg.norm(np.asarray(HitConfig().goal) - puck)
    assert direction == pytest.approx(expected)
    skill.GetInputPort("active_skill").FixValue(context, [0.0])  # another skill is active
    assert skill.GetOutputPort("strike_direction").Eval(context) == pytest.approx([0.0, 0.0])
