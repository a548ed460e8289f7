"""NoiseInjector: the evaluation disturbance model of SPEC section 9, for one robot."""

import dataclasses
import functools

import numpy as np
from pydrake.systems.framework import BasicVector, LeafSystem

from .seeding import check_seed


@dataclasses.dataclass(frozen=True)
class NoiseModel:
    """Every disturbance, each with its own off switch (0, or [0] for the delay); defaults: SPEC 9."""

    enabled: bool = True
    puck_xy_std: float = 0.005  # [m]
    puck_yaw_std: float = 0.008  # [rad]
    joint_std: float = 0.001  # [rad]
    dropout_probability: float = 0.02  # a dropout starts at each step with this probability
    dropout_steps: tuple = (1, 10)  # its length, uniform (inclusive)
    # Per episode: e_n + U[-spread, spread]. The world's e_n falls with the speed from
    # rim_restitution by rim_restitution_drop, so this shifts the whole curve (likewise the mallet's).
    rim_restitution_spread: float = 0.1
    puck_damping_spread: float = 0.5  # per episode: damping * (1 + U[-spread, spread])
    mallet_restitution_spread: float = 0.1  # per episode: e + U[-spread, spread]
    command_delay_steps: tuple = (0, 1)  # per episode, drawn uniformly from these
    puck_velocity: str = "finite_difference"  # or "true": what the puck velocity entries hold

    def __post_init__(self):
        for name in (
            "puck_xy_std",
            "puck_yaw_std",
            "joint_std",
            "rim_restitution_spread",
            "puck_damping_spread",
            "mallet_restitution_spread",
        ):
            value = getattr(self, name)
            if not (np.isfinite(value) and value >= 0):
                raise ValueError(f"noise.{name} must be finite and >= 0, got {value!r}")
        if not 0 <= self.dropout_probability <= 1:
            raise ValueError(f"noise.dropout_probability must be in [0, 1], got {self.dropout_probability!r}")
        lo, hi = self.dropout_steps
        if not (isinstance(lo, int) and isinstance(hi, int) and 1 <= lo <= hi):
            raise ValueError(f"noise.dropout_steps must be integers 1 <= low <= high, got {self.dropout_steps!r}")
        if not self.command_delay_steps or any(d not in (0, 1) for d in self.command_delay_steps):
            raise ValueError(
                f"noise.command_delay_steps must list delays of 0 or 1 step, got {self.command_delay_steps!r}"
            )
        if self.puck_damping_spread >= 1:
            raise ValueError("noise.puck_damping_spread must be < 1 (damping stays positive)")
        if self.puck_velocity not in ("finite_difference", "true"):
            raise ValueError(f"noise.puck_velocity must be 'finite_difference' or 'true', got {self.puck_velocity!r}")

    @classmethod
    def off(cls) -> "NoiseModel":
        return cls(enabled=False)


_BLOCK = 256  # dropout schedules are drawn in blocks of this many steps


@functools.lru_cache(maxsize=16)
def _dropout_block(seed: int, block: int, probability: float, lo: int, hi: int) -> np.ndarray:
    """Per step of the block: how long a dropout starting there lasts (0: none starts)."""
    rng = np.random.default_rng([seed, 1, block])
    starts = rng.random(_BLOCK) < probability
    lengths = rng.integers(lo, hi + 1, _BLOCK)
    return np.where(starts, lengths, 0)


class NoiseInjector(LeafSystem):
    """Adds the evaluation disturbances between the world and one agent.

    - ``observation`` (the world's, challenge layout in R) -> ``noisy_observation``: Gaussian noise on
      the puck position and yaw and on the joint positions; puck-tracking dropouts during which the
      last seen puck entries are held. The puck velocity entries are the finite difference of the
      noisy positions (``puck_velocity: finite_difference``), as a tracker would give, or the true
      ones. dq (the world's filtered velocity) is passed through.
    - ``command`` -> ``delayed_command``: the agent's command, or the previous one with a one-step
      delay (drawn per episode).
    - :meth:`SampleModelMismatch` draws the episode's rim restitution, puck damping and mallet
      restitution, which the chain builder applies to the world at reset.

    Randomness: the seed is discrete state set by :meth:`Reset`; the draws of control step k come
    from ``numpy.random.default_rng([seed, 0, k])`` and the dropout schedule from per-block
    generators, so an observation is a pure function of the seed, the step and the world: the same
    seed replays the same noise. The held puck entries and the previous command are discrete state.

    .. pydrake_system::

        name: NoiseInjector
        input_ports:
        - observation
        - command
        output_ports:
        - noisy_observation
        - delayed_command
        - previous_command
    """

    # State layout: [seed, delay, step of the last update, last seen puck (6), previous command (2n)]
    def __init__(self, model: NoiseModel, num_joints: int, control_period: float, name: str = "noise_injector"):
        super().__init__()
        self.set_name(name)
        self._model = model
        self._n = n = num_joints
        self._T = control_period
        self._obs_port = self.DeclareVectorInputPort("observation", 6 + 2 * n)
        self._command_port = self.DeclareVectorInputPort("command", 2 * n)
        self._index = self.DeclareDiscreteState(9 + 2 * n)
        self.DeclarePeriodicDiscreteUpdateEvent(control_period, 0.0, self._Update)
        # The noisy observation does not depend on the command: an agent may close the loop
        # observation -> command through this system.
        self._noisy_port = self.DeclareVectorOutputPort(
            "noisy_observation",
            6 + 2 * n,
            self._CalcObservation,
            prerequisites_of_calc={self._obs_port.ticket(), self.xd_ticket(), self.time_ticket()},
        )
        self.DeclareVectorOutputPort("delayed_command", 2 * n, self._CalcCommand)
        self.DeclareVectorOutputPort(
            "previous_command", 2 * n, self._CalcPreviousCommand, prerequisites_of_calc={self.xd_ticket()}
        )

    @property
    def model(self) -> NoiseModel:
        return self._model

    # ---------------------------------------------------------------- episode control

    def Reset(self, context, seed: int, initial_command) -> int:
        """Starts an episode: seeds the noise, draws the command delay, sets the held command.

        Returns the command delay in steps.
        """
        seed = check_seed(seed)
        m = self._model
        delay = 0
        if m.enabled:
            rng = np.random.default_rng([int(seed), 2])
            delay = int(m.command_delay_steps[rng.integers(len(m.command_delay_steps))])
        x = np.zeros(9 + 2 * self._n)
        x[0], x[1], x[2] = seed, delay, -1
        x[3:9] = np.nan  # no puck seen yet
        x[9:] = np.asarray(initial_command, float)
        context.SetDiscreteState(self._index, x)
        return delay

    def SampleModelMismatch(self, seed: int, nominal: dict) -> dict:
        """The episode's puck physics: ``nominal`` (World.puck_physics) with the mismatch applied."""
        m = self._model
        if not m.enabled:
            return dict(nominal)
        rng = np.random.default_rng([int(seed), 3])
        u = rng.uniform(-1.0, 1.0, 3)
        out = dict(nominal)
        out["rim_restitution"] = float(np.clip(nominal["rim_restitution"] + m.rim_restitution_spread * u[0], 0, 1))
        factor = 1.0 + m.puck_damping_spread * u[1]
        out["linear_damping"] = nominal["linear_damping"] * factor
        out["yaw_damping"] = nominal["yaw_damping"] * factor
        out["mallet_restitution"] = float(
            np.clip(nominal["mallet_restitution"] + m.mallet_restitution_spread * u[2], 0, 1)
        )
        return out

    # ---------------------------------------------------------------- the model

    def _step(self, context) -> int:
        return int(round(context.get_time() / self._T))

    def in_dropout(self, seed: int, step: int) -> bool:
        m = self._model
        if not m.enabled or m.dropout_probability == 0:
            return False
        lo, hi = m.dropout_steps
        for start in range(step, step - hi, -1):
            if start < 0:
                break
            length = _dropout_block(seed, start // _BLOCK, m.dropout_probability, lo, hi)[start % _BLOCK]
            if length > step - start:
                return True
        return False

    def noisy(self, context) -> np.ndarray:
        clean = self._obs_port.Eval(context)
        m = self._model
        if not m.enabled:
            return clean.copy()
        x = context.get_discrete_state(self._index).get_value()
        seed, k, n = int(x[0]), self._step(context), self._n
        rng = np.random.default_rng([seed, 0, k])
        draws = rng.standard_normal(3 + n)
        out = clean.copy()
        last = x[3:9]
        if self.in_dropout(seed, k) and np.all(np.isfinite(last)):
            out[0:6] = last
        else:
            out[0:2] += m.puck_xy_std * draws[0:2]
            out[2] += m.puck_yaw_std * draws[2]
            if m.puck_velocity == "finite_difference":
                if np.all(np.isfinite(last)):
                    out[3:5] = (out[0:2] - last[0:2]) / self._T
                    out[5] = (out[2] - last[2]) / self._T
                else:
                    out[3:6] = 0.0  # first sighting: no velocity estimate yet
        out[6 : 6 + n] += m.joint_std * draws[3:]
        return out

    def _Update(self, context, discrete_state):
        x = context.get_discrete_state(self._index).get_value().copy()
        if self._model.enabled:
            # The entries the agent saw at this step: the output's cached value (the same function).
            x[3:9] = self._noisy_port.Eval(context)[0:6]
        x[2] = self._step(context)
        x[9:] = self._command_port.Eval(context)
        discrete_state.set_value(self._index, x)

    def _CalcObservation(self, context, output: BasicVector):
        output.SetFromVector(self.noisy(context))

    def SetHeldCommand(self, context, command) -> None:
        """Replaces the stored previous command (a reset of the robot to ``command``)."""
        x = context.get_discrete_state(self._index).get_value().copy()
        x[9:] = np.asarray(command, float)
        context.SetDiscreteState(self._index, x)

    def _CalcPreviousCommand(self, context, output: BasicVector):
        """The agent's command of the previous control step."""
        output.SetFromVector(context.get_discrete_state(self._index).get_value()[9:])

    def _CalcCommand(self, context, output: BasicVector):
        x = context.get_discrete_state(self._index).get_value()
        if x[1] >= 1:
            output.SetFromVector(x[9:])
        else:
            output.SetFromVector(self._command_port.Eval(context))
