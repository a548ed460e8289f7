"""The scripts in examples/ run as a user would run them, each in a few seconds."""

import json
import subprocess
import sys
from pathlib import Path

import pytest

EXAMPLES = Path(__file__).resolve().parent.parent / "examples"


def run_example(name: str, *args: str) -> str:
    result = subprocess.run([sys.executable, str(EXAMPLES / name), *args], capture_output=True, text=True, timeout=300)
    assert result.returncode == 0, result.stderr
    return result.stdout


def test_own_agent_drives_a_world_and_reads_the_score():
    out = run_example("own_agent_world.py", "--steps", "50")
    assert "simulated 1.00 s in 'planar'" in out
    assert "score home 0 away 0" in out


def test_own_agent_plays_a_match():
    out = run_example("match_own_agent.py", "--steps", "50", "--opponent", "hold")
    summary = json.loads(out.strip().splitlines()[-1])
    assert summary["steps"] == 50
    assert summary["score"] == {"home": 0, "away": 0}
    assert summary["winner"] == "draw"


def test_random_policy_rollout_through_gymnasium_make():
    out = run_example("gym_training.py", "--env", "AirHockeyDefend-v0", "--robot", "planar", "--steps", "30")
    assert "random policy: 30 steps on AirHockeyDefend-v0 (planar)" in out


@pytest.mark.slow
def test_smoke_sac_through_gymnasium_make():
    out = run_example("gym_training.py", "--sac", "--steps", "40")
    assert "SAC trained 40 steps on AirHockeyHome-v0 (planar)" in out
