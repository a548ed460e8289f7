"""The match step's profile (airhockey bench --profile): regions, rates and the callbacks' timers."""

import numpy as np
import pytest
from pydrake.systems.framework import LeafSystem

from airhockey.diagrams.harness.profile import ProfileMatch, rate_label


def test_rate_labels():
    assert rate_label(0.001) == "1 kHz"
    assert rate_label(0.02) == "50 Hz"
    assert rate_label(None) == "on demand"


def test_profile_charges_every_callback_to_a_region_and_a_rate():
    declare = LeafSystem.DeclareVectorOutputPort
    profile = ProfileMatch(steps=30)
    assert LeafSystem.DeclareVectorOutputPort is declare  # the timers are gone after the run
    regions = profile["regions"]
    assert set(regions) == {"world step", "agent home (hierarchical)", "agent away (baseline)", "match loop"}
    assert sum(r["ms_per_step"] for r in regions.values()) == pytest.approx(profile["ms_per_step"])
    tracking = [row for row in regions["world step"]["callbacks"] if row["system"].startswith("joint_tracking")]
    assert tracking and tracking[0]["calls_per_step"] == pytest.approx(20.0)  # the 1 kHz PD
    rates = {row["rate"] for r in regions.values() for row in r["callbacks"]}
    assert "50 Hz" in rates and "on demand" in rates
    assert {"1 kHz", "50 Hz"} <= set(profile["python_callbacks_ms_per_step_by_rate"])
    assert all(row["ms_per_step"] >= 0 for r in regions.values() for row in r["callbacks"])


def test_target_table_says_met_or_by_how_much_it_is_missed():
    from airhockey.diagrams.harness.benchmark import TargetTable

    report = {
        "scenarios": {"iiwa_vs_iiwa": {"control_steps_per_s": 800.0}},
        "match_agents": {"control_steps_per_s": 400.0, "hierarchical_step_ms": {"median": 0.4, "p99": 3.0, "max": 5.0}},
        "gym_envs": {"AirHockeyDefend-v0": {"env_steps_per_s": 1200.0}},
        "evaluate": {"task": "defend", "episodes_per_s": 2.0},
    }
    rows = {row["figure"]: row for row in TargetTable(report)}
    match = rows["match control steps/s"]
    assert not match["met"] and match["missed_by"].startswith("25 %")  # 500 / 400
    assert match["vs_challenge"] == 400.0 / 71.0 and match["vs_world_alone"] == 0.5
    assert not rows["match / world alone (two iiwas)"]["met"]
    assert rows["hierarchical step median ms"]["met"] and rows["hierarchical step median ms"]["missed_by"] is None
    assert rows["hierarchical step p99 ms"]["missed_by"].startswith("50 %")  # 3 ms against 2
    assert rows["AirHockeyDefend-v0 env steps/s"]["met"]
    assert rows["evaluate defend episodes/s (1 worker)"]["missed_by"].startswith("100 %")


def test_agents_timed_in_turn_take_every_observation_and_must_agree_when_asked():
    from airhockey.diagrams.harness.benchmark import TimeInTurn

    class Agent:
        def __init__(self, gain):
            self.gain, self.resets, self.seen = gain, 0, []

        def reset(self):
            self.resets += 1

        def draw_action(self, observation):
            self.seen.append(observation[0])
            return self.gain * np.asarray(observation)

    observations = [np.array([1.0]), np.array([2.0]), None, np.array([3.0])]
    a, b = Agent(1.0), Agent(1.0)
    times = TimeInTurn({"a": a, "b": b}, observations, same_commands=True)
    assert [len(t) for t in times.values()] == [3, 3] and a.seen == b.seen == [1.0, 2.0, 3.0]
    assert a.resets == b.resets == 2  # at the start and at the serve
    with pytest.raises(ValueError, match="step 0"):
        TimeInTurn({"a": Agent(1.0), "b": Agent(2.0)}, observations[1:], same_commands=True)
    TimeInTurn({"a": Agent(1.0), "b": Agent(2.0)}, observations)  # timing alone: no check
