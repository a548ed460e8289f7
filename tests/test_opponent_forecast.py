"""OpponentForecast: the opponent's mallet forecast from how it moved; the hit skill's strike timing."""

import math

import numpy as np
import pytest

from airhockey.systems.hit_skill import HitConfig, HitSkill
from airhockey.systems.observation_builder import agent_state_layout
from airhockey.systems.opponent_forecast import OpponentForecast
from airhockey.systems.robot_frame import BASE_X

T = 0.02


def figure_eight(t):
    """The hit task's opponent (SPEC section 7) in our frame R: its own frame turned about the
    table centre."""
    th = math.pi / 2 + 3.0 * t
    return np.array([2 * BASE_X - (0.65 + 0.1 * math.sin(th) * math.cos(th)), -0.16 * math.cos(th), 0.1])


def fed(forecast, positions):
    state = forecast.CreateDefaultContext().get_discrete_state_vector().value().copy()
    for p in positions:
        state = forecast.updated(state, p)
    return state


def test_a_swaying_mallet_is_forecast_a_second_ahead_within_a_centimetre():
    f = OpponentForecast(T)
    state = fed(f, [figure_eight(k * T) for k in range(50)])
    out = f.forecast(state)
    H = f.horizon
    for steps in (10, 25, 50, 100):
        truth = figure_eight((49 + steps) * T)
        assert out[steps - 1] == pytest.approx(truth[0], abs=0.01)
        assert out[H + steps - 1] == pytest.approx(truth[1], abs=0.01)


@pytest.mark.parametrize("velocity", [(0.0, 0.0), (-0.3, 0.2)])
def test_a_mallet_at_rest_or_at_constant_velocity_is_forecast_on_its_line(velocity):
    f = OpponentForecast(T)
    start = np.array([2.3, -0.1, 0.1])
    v = np.array([*velocity, 0.0])
    state = fed(f, [start + k * T * v for k in range(40)])
    out = f.forecast(state)
    H = f.horizon
    for steps in (1, 30, 100):
        truth = start + (39 + steps) * T * v
        assert out[steps - 1] == pytest.approx(truth[0], abs=1e-4)
        assert out[H + steps - 1] == pytest.approx(truth[1], abs=1e-4)


def test_no_forecast_before_enough_samples_and_a_missing_sample_keeps_the_fit():
    f = OpponentForecast(T)
    state = fed(f, [figure_eight(k * T) for k in range(2 * f.lag + f.min_samples - 1)])
    assert np.all(np.isnan(f.forecast(state)))
    state = fed(f, [figure_eight(k * T) for k in range(40)])
    assert np.array_equal(f.updated(state, np.full(3, np.nan)), state)


def test_the_system_forecasts_from_the_current_observation_and_stores_it_at_the_update():
    f = OpponentForecast(T)
    context = f.CreateDefaultContext()
    positions = [figure_eight(k * T) for k in range(41)]
    port = f.GetInputPort("opponent_ee")
    for p in positions[:40]:
        port.FixValue(context, p)
        context.SetDiscreteState(f.EvalUniquePeriodicDiscreteUpdate(context))
    port.FixValue(context, positions[40])
    assert f.GetOutputPort("forecast").Eval(context) == pytest.approx(f.forecast(fed(f, positions)))
    f.Reset(context)
    assert np.all(np.isnan(f.GetOutputPort("forecast").Eval(context)))


def test_bad_forecast_settings_are_rejected():
    with pytest.raises(ValueError, match="horizon"):
        OpponentForecast(T, horizon=0)
    with pytest.raises(ValueError, match="lag"):
        OpponentForecast(T, lag=0)
    with pytest.raises(ValueError, match="forgetting"):
        OpponentForecast(T, forgetting=1.5)


def _hit_skill_with(forecast_positions):
    """A hit skill circling a puck at rest on the centre line, with the forecast of an opponent
    mallet at ``forecast_positions`` (H x 2) over the next steps."""
    skill = HitSkill(7, 0.04815, T, HitConfig(strike_timing=True))
    context = skill.CreateDefaultContext()
    layout = agent_state_layout(7)
    s = np.zeros(len(layout))
    s[0:2] = [0.9, 0.0]
    s[layout.index("ee_x")], s[layout.index("ee_y")] = 0.7, 0.0
    skill.GetInputPort("agent_state").FixValue(context, s)
    skill.GetInputPort("active_skill").FixValue(context, [float(skill.skill)])
    f = np.asarray(forecast_positions, float)
    skill.GetInputPort("opponent_forecast").FixValue(context, np.concatenate([f[:, 0], f[:, 1]]))
    skill.GetOutputPort("ee_target").Eval(context)  # reads the inputs
    return skill


def test_the_strike_waits_while_the_opponent_will_be_on_the_shot_s_path_and_a_later_one_passes():
    H = 100
    goal_x = BASE_X + 0.974
    puck = np.array([0.9, 0.0])
    still_in_the_way = np.tile([goal_x - 0.1, 0.0], (H, 1))
    # swaying across the centre line: in the way now, out of it a little later
    sway = np.array([[goal_x - 0.1, 0.16 * math.sin(3.0 * T * k)] for k in range(1, H + 1)])
    away = np.tile([goal_x - 0.1, 0.3], (H, 1))
    assert not _hit_skill_with(still_in_the_way).opponent_in_the_way(puck)  # no better time: strike
    assert not _hit_skill_with(away).opponent_in_the_way(puck)
    # the shot passes x = goal_x - 0.1 about 1 s after a strike now, when this sway is near 0.16 sin(3)
    crossing = [_hit_skill_with(np.roll(sway, shift, axis=0)).opponent_in_the_way(puck) for shift in range(0, 70, 5)]
    assert any(crossing) and not all(crossing)


def test_the_agent_with_strike_timing_feeds_the_opponent_s_ee_to_its_forecast_and_resets_it():
    import dataclasses

    from airhockey.diagrams.hierarchical_agent import HierarchicalAgent, HierarchicalAgentConfig
    from airhockey.diagrams.robots import robot_spec

    config = HierarchicalAgentConfig.for_task("hit")
    assert HierarchicalAgent("iiwa", T, config).systems.forecast is None  # off: no forecast system
    hit = dataclasses.replace(config.skills.hit, strike_timing=True)
    agent = HierarchicalAgent(
        "iiwa", T, dataclasses.replace(config, skills=dataclasses.replace(config.skills, hit=hit))
    )
    forecast = agent.systems.forecast
    spec = robot_spec("iiwa")
    output = lambda: forecast.GetOutputPort("forecast").Eval(forecast.GetMyContextFromRoot(agent.context))
    for k in range(30):
        observation = np.concatenate([[0.9 - BASE_X, 0.3, 0.0, 0.0, 0.0, 0.0], spec.q_home, np.zeros(7)])
        agent.draw_action(np.concatenate([observation, figure_eight(k * T)]))
    assert np.all(np.isfinite(output()))
    assert output()[forecast.horizon + 9] == pytest.approx(figure_eight(39 * T)[1], abs=0.01)
    agent.reset()
    assert np.all(np.isnan(output()))
