"""The gym envs against bad and hostile actions: non-finite ones are refused, out-of-box ones are
clipped, and whatever finite actions come, observations and rewards stay finite."""

import gymnasium as gym
import numpy as np
import pytest

import airhockey.training  # noqa: F401  (registers the envs)
from airhockey.training.envs import AirHockeySkillEnv

TASKS = {
    "AirHockeyDefend-v0": "defend",
    "AirHockeyCounterAttack-v0": "counter_attack",
    "AirHockeyHome-v0": "home",
    "AirHockeyHit-v0": "hit",
    "AirHockeyPrepare-v0": "prepare",
}


@pytest.mark.parametrize("name", ["AirHockeyDefend-v0", "AirHockeyHit-v0"])
@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf])
def test_a_non_finite_action_is_rejected_naming_the_env_and_the_entries(name, bad):
    env = gym.make(name, robot="iiwa")
    env.reset(seed=0)
    action = np.zeros(env.action_space.shape, np.float32)
    action[1] = bad
    with pytest.raises(ValueError, match=rf"{name}: action has non-finite entries \[1\] = {bad}"):
        env.step(action)
    every = np.full(env.action_space.shape, bad, np.float32)
    with pytest.raises(ValueError, match=rf"\[0\] = {bad}, \[1\] = {bad}"):
        env.step(every)
    env.step(np.zeros(env.action_space.shape, np.float32))  # the env is still usable


def test_an_env_built_directly_names_its_task_and_a_wrong_shape_is_still_rejected():
    env = AirHockeySkillEnv(task="home", horizon=5)
    env.reset(seed=0)
    with pytest.raises(ValueError, match=r"AirHockeySkillEnv\(task='home'.*non-finite entries \[6\] = nan"):
        env.step(np.r_[np.zeros(6), np.nan])
    with pytest.raises(ValueError, match=r"must have shape \(7,\), got \(3,\)"):
        env.step(np.zeros(3))


@pytest.mark.slow
@pytest.mark.parametrize("task", ["defend", "hit"])
def test_a_finite_action_outside_the_box_is_clipped_into_it(task):
    def rollout(scale):
        env = AirHockeySkillEnv(task=task, horizon=20)
        env.reset(seed=3)
        pattern = np.random.default_rng(0).choice([-1.0, 1.0], size=(20,) + env.action_space.shape)
        out = [env.step(scale * a)[:2] for a in pattern]
        return np.array([np.r_[o, r] for o, r in out])

    assert np.array_equal(rollout(1.0), rollout(1e6))
    assert not np.array_equal(rollout(1.0), rollout(0.5))


def _hostile_actions(kind: str, rng, shape, steps: int) -> np.ndarray:
    """Action sequences a buggy or adversarial learner might send, all finite."""
    if kind == "random":
        return rng.uniform(-1.0, 1.0, size=(steps,) + shape)
    if kind == "bang_bang":  # random corners of the box
        return rng.choice([-1.0, 1.0], size=(steps,) + shape)
    if kind == "huge":  # far outside the box, clipped
        return rng.choice([-1.0, 1.0], size=(steps,) + shape) * 10.0 ** rng.uniform(3, 300, size=(steps,) + shape)
    if kind == "chatter":  # full reversal every step: the hardest on the layers' braking
        sign = np.where(np.arange(steps) % 2 == 0, 1.0, -1.0)[:, None]
        return sign * np.ones((steps,) + shape)
    if kind == "tiny":  # denormal-sized values
        return rng.choice([-1.0, 1.0], size=(steps,) + shape) * 1e-310
    raise ValueError(kind)


KINDS = ("random", "bang_bang", "huge", "chatter", "tiny")


def _check_finite(task: str, episodes: int, horizon: int, seed: int) -> int:
    env = AirHockeySkillEnv(task=task, horizon=horizon)
    rng = np.random.default_rng(seed)
    steps = 0
    for episode in range(episodes):
        obs, _ = env.reset(seed=seed + episode)
        assert np.all(np.isfinite(obs))
        actions = _hostile_actions(KINDS[episode % len(KINDS)], rng, env.action_space.shape, horizon)
        for a in actions:
            obs, reward, terminated, truncated, _ = env.step(a)
            steps += 1
            assert np.all(np.isfinite(obs)) and np.isfinite(reward), (task, episode, steps)
            if terminated or truncated:
                break
    return steps


@pytest.mark.slow
@pytest.mark.parametrize("task", sorted(set(TASKS.values())))
def test_observations_and_rewards_stay_finite_under_hostile_actions(task):
    assert _check_finite(task, episodes=len(KINDS), horizon=40, seed=0) > len(KINDS)


@pytest.mark.slow
@pytest.mark.parametrize("task", sorted(set(TASKS.values())))
def test_observations_and_rewards_stay_finite_over_many_hostile_episodes(task):
    assert _check_finite(task, episodes=4 * len(KINDS), horizon=150, seed=100) > 4 * len(KINDS)
