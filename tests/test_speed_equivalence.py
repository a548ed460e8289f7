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
