"""Behaviour is bit-identical to the recorded reference (tests/speed_reference.py): a seeded
match, task episodes and env rollouts, every per-step state hashed."""

import json

import blas_kernel
import pytest
from speed_reference import REFERENCE, env_fingerprints, episode_fingerprints, match_fingerprint


@pytest.fixture(scope="module")
def reference():
    data = json.loads(REFERENCE.read_text())
    core = blas_kernel.core_name()
    if core != data["blas_core"]:
        why = (
            f"the reference was recorded with OpenBLAS's {data['blas_core']} kernel and this run has {core}, "
            "whose sums differ in the last bits"
        )
        if blas_kernel.PRESET_CORE not in (None, blas_kernel.PINNED_CORE):
            pytest.skip(
                f"{why}; the environment sets OPENBLAS_CORETYPE={blas_kernel.PRESET_CORE}, which overrides the pin"
            )
        if blas_kernel.can_pin():  # the pin should have held: numpy was loaded before it
            pytest.fail(f"{why}; tests/blas_kernel.py must be imported before numpy")
        pytest.skip(f"{why}; this machine cannot run it (rerecord here with python tests/speed_reference.py)")
    return data


def test_match_is_bit_identical_to_the_reference(reference):
    assert match_fingerprint() == reference["match"]


def test_task_episodes_are_bit_identical_to_the_reference(reference):
    assert episode_fingerprints() == reference["episodes"]


def test_env_rollouts_are_bit_identical_to_the_reference(reference):
    assert env_fingerprints() == reference["envs"]
