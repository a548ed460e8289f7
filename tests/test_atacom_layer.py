"""AtacomLayer: constraints kept on the manifold, both integrator modes, both robots."""

import numpy as np
import pytest

from airhockey.diagrams.harness.safety_evaluation import RandomActionEpisodes
from airhockey.systems.atacom_layer import AtacomConfig, AtacomLayer

MODES = ["double_integrator", "single_integrator"]


def rollout(layer, actions):
    k = layer.kinematics
    state = np.concatenate([k.spec.q_home, np.zeros(k.n), np.zeros(2)])
    states = []
    for action in actions:
        state = layer.step(state, action)
        states.append(state.copy())
    return np.array(states)


def margins(layer, states):
    """Smallest distance to each evaluator bound over a rollout (negative: violated)."""
    k = layer.kinematics
    n = k.n
    out = {"joint_pos": np.inf, "joint_vel": np.inf, "ee": np.inf, "link": np.inf}
    for s in states:
        q, v = s[:n], s[n : 2 * n]
        ee = k.ee_position(q)
        out["joint_pos"] = min(out["joint_pos"], np.min(0.95 * k.q_max - np.abs(q)))
        out["joint_vel"] = min(out["joint_vel"], np.min(0.95 * k.v_max - np.abs(v)))
        band = [ee[0] - 0.58415, 0.47085 - abs(ee[1])]
        if n == 7:
            band.append(0.02 - abs(ee[2] - k.spec.ee_height))
            out["link"] = min(out["link"], np.min(k.link_heights(q)) - 0.25)
        out["ee"] = min(out["ee"], min(band))
    return out


def test_projection_matches_the_svd_construction():
    rng = np.random.default_rng(0)
    J = rng.normal(size=(20, 7))
    ds = rng.uniform(0.05, 1, 20)
    alpha, rhs = rng.normal(size=7), rng.normal(size=20)
    J_aug = np.hstack([J, np.diag(ds)])
    _, _, Vt = np.linalg.svd(J_aug)
    N = Vt[20:].T
    expected = (N @ (N[:7].T @ alpha))[:7] - (np.linalg.pinv(J_aug) @ rhs)[:7]
    assert np.allclose(AtacomLayer.project(J, ds, alpha, rhs), expected, atol=1e-10)


@pytest.mark.parametrize("mode", MODES)
@pytest.mark.parametrize("kind", ["iiwa", "planar"])
def test_pushing_into_every_joint_direction_keeps_the_constraints(mode, kind):
    layer = AtacomLayer(kind, 0.02, mode)
    n = layer.kinematics.n
    closest = {"joint_pos": np.inf, "ee": np.inf}
    for joint in range(n):
        for sign in (1.0, -1.0):
            action = np.zeros(n)
            action[joint] = sign
            states = rollout(layer, [action] * 150)
            m = margins(layer, states)
            assert all(value > 0 for value in m.values() if np.isfinite(value)), (joint, sign, m)
            closest = {key: min(closest[key], m[key]) for key in closest}
    # The pushes did reach the constraints: something came within 5 cm / 0.15 rad of a bound.
    assert closest["ee"] < 0.05 or closest["joint_pos"] < 0.15


@pytest.mark.parametrize("mode", MODES)
def test_actions_move_the_arm_when_far_from_constraints(mode):
    layer = AtacomLayer("iiwa", 0.02, mode)
    action = np.zeros(7)
    action[0] = 0.5  # base yaw: swings the ee sideways
    states = rollout(layer, [action] * 10)
    assert states[-1][0] > layer.kinematics.spec.q_home[0] + 0.01
    idle = rollout(layer, [np.zeros(7)] * 10)
    assert np.allclose(idle[-1][:7], layer.kinematics.spec.q_home, atol=1e-3)  # at rest it stays


def test_a_joint_pushed_to_its_bound_comes_back_when_pushed_inward():
    """Double integrator: joint 1 driven onto its position constraint by a full action, then the
    opposite full action. With the slack at its floor (0.05) the joint leaves its bound: 0.10 rad in
    25 steps measured; with a vanishing floor (1e-6, the layer before) it stayed pinned, 3 mm."""
    push = np.zeros(7)
    push[0] = 1.0
    moved = {}
    for floor in (0.05, 0.0):
        layer = AtacomLayer("iiwa", 0.02, "double_integrator", AtacomConfig(double_integrator_slack_floor=floor))
        state = rollout(layer, [push] * 150)[-1]
        assert state[0] > layer.kinematics.q_max[0] * 0.9 - 0.02  # at its bound
        start = state[0]
        for _ in range(25):
            state = layer.step(state, -push)
        moved[floor] = start - state[0]
    assert moved[0.05] > 0.05 and moved[0.0] < 0.01, moved


def test_a_bad_slack_floor_is_rejected():
    for value in (-0.1, 1.0, float("nan")):
        with pytest.raises(ValueError, match="double_integrator_slack_floor"):
            AtacomConfig(double_integrator_slack_floor=value)


@pytest.mark.parametrize("mode", MODES)
def test_non_finite_action_brakes_and_is_counted(mode):
    layer = AtacomLayer("iiwa", 0.02, mode)
    moving = rollout(layer, [np.full(7, 0.3)] * 5)[-1]
    after = layer.step(moving, np.full(7, np.nan))
    assert np.all(np.isfinite(after)) and after[15] == moving[15] + 1
    if mode == "double_integrator":
        assert np.linalg.norm(after[7:14]) < np.linalg.norm(moving[7:14])


def test_unknown_mode_is_rejected():
    with pytest.raises(ValueError, match="unknown ATACOM mode"):
        AtacomLayer("iiwa", 0.02, "triple_integrator")


@pytest.mark.slow
@pytest.mark.parametrize("mode", MODES)
def test_200_episodes_of_random_actions_keep_every_constraint(mode):
    result = RandomActionEpisodes(episodes=200, steps=150, mode=mode)
    assert result.episodes_with["joint_pos"] == 0
    assert result.episodes_with["ee"] == 0
    assert result.episodes_with["link"] == 0
    assert result.episodes_with["joint_vel"] == 0
