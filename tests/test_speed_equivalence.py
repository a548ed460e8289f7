"""Fast paths give bit-identical results to the straightforward code they replace."""

import math

import numpy as np

from airhockey.systems.baseline_puck_tracker import PuckModel


def _predict_reference(model, x, horizon, stop_line=0.0):
    """PuckModel.predict as first written: numpy states through ``advance``."""
    x = np.asarray(x, float).copy()
    elapsed = 0.0
    for _ in range(int(round(horizon / model.model.dt))):
        x_next = model.advance(x)
        if x_next[0] < stop_line:
            break
        if math.hypot(x[2], x[3]) < 1e-2 and math.hypot(x_next[2], x_next[3]) < 1e-2:
            return x, horizon
        elapsed += model.model.dt
        x = x_next
    return x, elapsed


def test_puck_prediction_is_bit_identical_to_the_numpy_loop():
    model = PuckModel()
    rng = np.random.default_rng(0)
    bounces = 0
    for _ in range(300):
        x = np.array(
            [
                rng.uniform(0.6, 2.4),
                rng.uniform(-0.45, 0.45),
                *rng.uniform(-3, 3, 2),
                rng.uniform(-np.pi, np.pi),
                rng.uniform(-20, 20),
            ]
        )
        if rng.random() < 0.1:
            x[2:4] = rng.uniform(-0.005, 0.005, 2)  # a puck at rest
        horizon, stop = rng.uniform(0.0, 1.5), rng.choice([0.0, 0.6])
        got, expected = model.predict(x, horizon, stop), _predict_reference(model, x, horizon, stop)
        assert isinstance(got[0], np.ndarray)
        assert got[0].tobytes() == expected[0].tobytes() and got[1] == expected[1]
        bounces += abs(got[0][3]) > 0 and np.sign(got[0][3]) != np.sign(x[3])
    assert bounces > 20  # rim bounces are in the comparison


def test_the_agent_stepped_without_the_simulator_gives_the_simulator_s_commands():
    """DiagramAgent evaluates a discrete-only diagram's periodic update directly; the commands are
    those of the same agent stepped by its Simulator, through a counter-attack, a hit and home
    (both safety layers), the arm taken to follow each command."""
    from airhockey.diagrams.hierarchical_agent import HierarchicalAgent
    from airhockey.systems.robot_specs import robot_spec
    from airhockey.systems.skill import Skill

    direct, simulated = HierarchicalAgent("iiwa"), HierarchicalAgent("iiwa")
    assert direct._direct_update
    simulated._direct_update = False
    spec = robot_spec("iiwa")
    rng = np.random.default_rng(3)
    puck, v = np.array([0.3, 0.1]), np.array([-1.5, 0.4])  # table frame, served toward us, slowing
    q, dq = spec.q_home.copy(), np.zeros(7)
    seen = set()
    for step in range(250):
        puck, v = puck + 0.02 * v, v * math.exp(-0.03)
        if abs(puck[1]) > 0.45:
            v[1] = -v[1]
        if puck[0] < -0.9:
            v[0] = abs(v[0])
        observation = np.concatenate([[puck[0] + 1.51, puck[1], 0.0, v[0], v[1], 0.0], q, dq])
        observation[6:13] += 0.001 * rng.standard_normal(7)
        command = direct.draw_action(observation)
        assert np.array_equal(command, simulated.draw_action(observation)), step
        q, dq = command[:7], command[7:]
        seen.add(direct.active_skill)
        assert direct.active_skill == simulated.active_skill
    assert {Skill.HOME, Skill.HIT, Skill.COUNTER_ATTACK} <= seen
