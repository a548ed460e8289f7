"""The match step's profile (airhockey bench --profile): regions, rates and the callbacks' timers."""

import pytest
from pydrake.systems.framework import LeafSystem

from airhockey.diagrams.profile import ProfileMatch, rate_label


def test_rate_labels():
    assert rate_label(0.001) == "1 kHz"
    assert rate_label(0.02) == "50 Hz"
    assert rate_label(None) == "on demand"


def test_profile_charges_every_callback_to_a_region_and_a_rate():
    declare = LeafSystem.DeclareVectorOutputPort
    profile = ProfileMatch(steps=30)
    assert LeafSystem.DeclareVectorOutputPort is declare  # the timers are gone after the run
    regions = profile["regions"]
    assert {"world step", "agent home (hierarchical)", "agent away (baseline)", "match loop"} <= set(regions)
    assert sum(r["ms_per_step"] for r in regions.values()) == pytest.approx(profile["ms_per_step"])
    tracking = [row for row in regions["world step"]["callbacks"] if row["system"].startswith("joint_tracking")]
    assert tracking and tracking[0]["calls_per_step"] == pytest.approx(20.0)  # the 1 kHz PD
    rates = {row["rate"] for r in regions.values() for row in r["callbacks"]}
    assert "50 Hz" in rates and "on demand" in rates
    assert {"1 kHz", "50 Hz"} <= set(profile["python_callbacks_ms_per_step_by_rate"])
    assert all(row["ms_per_step"] >= 0 for r in regions.values() for row in r["callbacks"])
