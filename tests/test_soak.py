"""The long game's watcher (diagrams/harness/soak.py): memory, solver failures and non-finite state."""

import pytest

from airhockey.diagrams.cli import main
from airhockey.diagrams.harness.soak import RSS_GROWTH_LIMIT_MB, RunSoak, resident_mb


@pytest.mark.slow
def test_a_short_soak_records_memory_solver_failures_and_state():
    result = RunSoak(steps=120, warmup=60, sample_every=30, show_progress=False)
    assert 10.0 < result["rss_mb"]["start"] <= result["rss_mb"]["max"]
    assert [step for step, _ in result["rss_samples"]] == [0, 30, 60, 90, 120]
    assert result["rss_growth_after_warmup_mb"] == result["rss_mb"]["end"] - result["rss_mb"]["at_warmup"]
    assert result["diff_ik_failed_steps"] == {"home": 0, "away": 0}
    assert result["non_finite_state"] is None and result["stopped"] is None
    assert result["passed"] is (result["rss_growth_after_warmup_mb"] < RSS_GROWTH_LIMIT_MB)
    assert resident_mb() > 10.0


def test_bad_soak_arguments_are_rejected(capsys):
    with pytest.raises(ValueError, match="warmup must be an integer in"):
        RunSoak(steps=100, warmup=100)
    assert main(["soak", "--steps", "0"]) == 2
    assert "steps must be a positive integer" in capsys.readouterr().err


@pytest.mark.slow
def test_six_thousand_steps_keep_memory_flat_the_solver_succeeding_and_the_state_finite():
    """The first 6000 steps of the tournament's game (the full 45 000: ``airhockey soak``)."""
    result = RunSoak(steps=6000, warmup=5000, show_progress=False)
    assert result["steps"] == 6000 and result["stopped"] is None
    assert result["non_finite_state"] is None
    assert result["diff_ik_failed_steps"] == {"home": 0, "away": 0}
    assert result["rss_growth_after_warmup_mb"] < RSS_GROWTH_LIMIT_MB
    assert all(e["count"] == 0 for e in result["agent_errors"].values())
