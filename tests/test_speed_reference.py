"""Behaviour is bit-identical to the recorded reference (tests/speed_reference.py): a seeded
match, task episodes and env rollouts, every per-step state hashed."""

import json

import pytest
from speed_reference import REFERENCE, env_fingerprints, episode_fingerprints, match_fingerprint


@pytest.fixture(scope="module")
def reference():
    return json.loads(REFERENCE.read_text())


def test_match_is_bit_identical_to_the_reference(reference):
    assert match_fingerprint() == reference["match"]


def test_task_episodes_are_bit_identical_to_the_reference(reference):
    assert episode_fingerprints() == reference["episodes"]


def test_env_rollouts_are_bit_identical_to_the_reference(reference):
    assert env_fingerprints() == reference["envs"]
