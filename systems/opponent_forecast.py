"""OpponentForecast: where the opponent's mallet will be over the next seconds, from how it has moved."""

import math

import numpy as np
from pydrake.systems.framework import BasicVector, LeafSystem

from .tickets import declare_value_cache, untimed

# The regression's prior: constant velocity (x_k = 2 x_(k-L) - x_(k-2L)).
_PRIOR = np.array([2.0, 0.0])


class OpponentForecast(LeafSystem):
    """Fits each axis of the opponent's ee (x, y in R) with the recurrence of a sway about a
    centre, x_k + x_(k-2L) = a x_(k-L) + c over ``lag`` = L control steps, by least squares with
    exponential forgetting, and runs it forward. The recurrence holds a mallet at rest or moving
    at constant velocity (a = 2, c = 0) and one swaying as a sinusoid (a = 2 cos(w L T)), such as
    the hit task's figure-8 opponent; a reacting opponent is fitted over the last second or so
    (``forgetting``). A free second-order fit (x_(k-2L)'s coefficient fitted too) forecast the
    figure-8 opponent 10-15 cm off a second ahead: with one coefficient less it is within 2 cm.
    The lag keeps the fit well posed: consecutive samples differ by little more than a tracked
    mallet's wobble.

    Input ``opponent_ee`` (3, in R; NaN: none seen, the fit is kept). Output ``forecast``
    (2 ``horizon`` values): x then y at 1 ... ``horizon`` control steps ahead, NaN until
    ``min_samples`` observations were fitted (after the first 2 L). A fit with |a| > 2 (a
    recurrence that would grow) forecasts by constant velocity instead. ``Reset`` forgets
    everything.

    .. pydrake_system::

        name: OpponentForecast
        input_ports:
        - opponent_ee
        output_ports:
        - forecast
    """

    def __init__(
        self,
        control_period: float,
        horizon: int = 100,
        lag: int = 5,
        forgetting: float = 0.98,
        min_samples: int = 5,
        ridge: float = 1e-6,
        name: str = "opponent_forecast",
    ):
        super().__init__()
        self.set_name(name)
        if not (isinstance(horizon, int) and horizon >= 1):
            raise ValueError(f"horizon must be an integer >= 1, got {horizon!r}")
        if not (isinstance(lag, int) and lag >= 1):
            raise ValueError(f"lag must be an integer >= 1, got {lag!r}")
        if not (math.isfinite(forgetting) and 0.0 < forgetting <= 1.0):
            raise ValueError(f"forgetting must lie in (0, 1], got {forgetting!r}")
        if not (math.isfinite(ridge) and ridge > 0):
            raise ValueError(f"ridge must be finite and > 0, got {ridge!r}")
        self.horizon, self.lag, self.forgetting, self.min_samples = horizon, lag, forgetting, min_samples
        self._block = 6 + 2 * lag
        self._ridge = ridge
        self._input = self.DeclareVectorInputPort("opponent_ee", 3)
        # Per axis: the normal equations' 2 x 2 sums and 2 right-hand sides, the last 2 L samples
        # (newest first); then the number of samples seen.
        self._index = self.DeclareDiscreteState(np.zeros(2 * self._block + 1))
        self.DeclarePeriodicDiscreteUpdateEvent(control_period, 0.0, self._Update)
        # The state with this step's observation, computed once for the update and the output.
        self._next_cache = declare_value_cache(self, "next_state", np.zeros(2 * self._block + 1), self._next_value)
        self.DeclareVectorOutputPort("forecast", 2 * horizon, self._CalcForecast, prerequisites_of_calc=untimed(self))

    def Reset(self, context) -> None:
        context.SetDiscreteState(self._index, np.zeros(2 * self._block + 1))

    def updated(self, state: np.ndarray, ee) -> np.ndarray:
        """The state after one observation ``ee`` (pure function; NaN leaves it as it is)."""
        if not np.all(np.isfinite(ee[:2])):
            return state
        out = state.copy()
        count = state[-1]
        lam, L, m = self.forgetting, self.lag, self._block
        for axis in range(2):
            block = out[m * axis : m * (axis + 1)]
            history = block[6:]
            if count >= 2 * L:
                z = np.array([history[L - 1], 1.0])
                block[:4] = lam * block[:4] + np.outer(z, z).ravel()
                block[4:6] = lam * block[4:6] + z * (ee[axis] + history[2 * L - 1])
            history[1:] = history[:-1].copy()
            history[0] = ee[axis]
        out[-1] = count + 1
        return out

    def coefficients(self, state: np.ndarray, axis: int) -> np.ndarray:
        """(a, c) of one axis: the ridge-regularised fit, pulled toward constant velocity, or
        constant velocity itself when the fit's recurrence would grow."""
        block = state[self._block * axis : self._block * (axis + 1)]
        S = block[:4].reshape(2, 2) + self._ridge * np.eye(2)
        theta = np.linalg.solve(S, block[4:6] + self._ridge * _PRIOR)
        if not (np.all(np.isfinite(theta)) and abs(theta[0]) <= 2.0):
            return _PRIOR.copy()
        return theta

    def forecast(self, state: np.ndarray) -> np.ndarray:
        """[x at 1..horizon steps ahead, y at 1..horizon] (NaN before ``min_samples``)."""
        h, L, m = self.horizon, self.lag, self._block
        if state[-1] < 2 * L + self.min_samples:
            return np.full(2 * h, np.nan)
        out = np.empty(2 * h)
        for axis in range(2):
            a, c = self.coefficients(state, axis)
            # oldest first: x_(k-2L+1) ... x_k, then the forecast appended
            series = np.concatenate([state[m * axis + 6 : m * (axis + 1)][::-1], np.empty(h)])
            for j in range(2 * L, 2 * L + h):
                series[j] = a * series[j - L] - series[j - 2 * L] + c
            out[axis * h : (axis + 1) * h] = series[2 * L :]
        return out

    def _next_value(self, context) -> np.ndarray:
        state = context.get_discrete_state(self._index).get_value()
        return np.array(self.updated(state, self._input.Eval(context)), dtype=float)

    def _Update(self, context, discrete_state):
        discrete_state.set_value(self._index, self._next_cache.Eval(context))

    def _CalcForecast(self, context, output: BasicVector):
        # the forecast continues from this step's observation, not the last stored one
        output.SetFromVector(self.forecast(self._next_cache.Eval(context)))
