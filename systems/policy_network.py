"""PolicyNetwork: a trained skill policy, loaded from a checkpoint file (torch), evaluated with numpy.

The file is ``torch.save`` of a dict:
``{"format": "airhockey-policy-v1", "obs_dim": int, "act_dim": int, "hidden": [int, ...],
"activation": "relu" | "tanh", "state_dict": {"layers.{i}.weight", "layers.{i}.bias", ...},
"config": {...}}``: an MLP whose output goes through tanh, the deterministic action of a SAC actor
(the training code exports it in this form). Torch is imported only when a file is loaded; the
forward pass runs in numpy, which is faster than torch for one small observation per step.
"""

from pathlib import Path

import numpy as np

FORMAT = "airhockey-policy-v1"
ACTIVATIONS = {"relu": lambda x: np.maximum(x, 0.0), "tanh": np.tanh}


class ArtifactError(ValueError):
    """A policy or theta file that cannot be used. The message names the file, what is wrong
    with it, what was expected, and how to get a good one."""


class MissingArtifactError(ArtifactError, FileNotFoundError):
    """An artifact file that is not there (also a FileNotFoundError, as before the checks)."""


def artifact_error(path, problem: str, expected: str, kind=ArtifactError) -> ArtifactError:
    return kind(
        f"{path}: {problem}; expected {expected}. Get a good file with `git checkout -- {path}` "
        f"(the shipped one) or `airhockey ship RUN_DIR` (a finished training run)"
    )


POLICY_EXPECTED = (
    f"a torch.save file of an {FORMAT} dict (obs_dim, act_dim, hidden, activation, state_dict "
    f"with layers.i.weight / layers.i.bias chaining obs_dim -> hidden -> act_dim, config)"
)


class PolicyNetwork:
    def __init__(self, weights: list, biases: list, activation: str = "relu", config: dict | None = None):
        if activation not in ACTIVATIONS:
            raise ValueError(f"unknown activation {activation!r}; expected one of {sorted(ACTIVATIONS)}")
        if len(weights) != len(biases) or not weights:
            raise ValueError("a policy needs as many weight matrices as bias vectors, at least one")
        self.weights = [np.asarray(w, float) for w in weights]
        self.biases = [np.asarray(b, float) for b in biases]
        self.activation = activation
        self.config = dict(config or {})
        self.obs_dim = self.weights[0].shape[1]
        self.act_dim = self.weights[-1].shape[0]
        self.path = None  # the file it was loaded from, if any (for error messages)

    def __call__(self, observation) -> np.ndarray:
        x = np.asarray(observation, float)
        if x.shape != (self.obs_dim,):
            raise ValueError(f"policy expects an observation of {self.obs_dim} values, got shape {x.shape}")
        f = ACTIVATIONS[self.activation]
        for i, (w, b) in enumerate(zip(self.weights, self.biases)):
            x = w @ x + b
            if i < len(self.weights) - 1:
                x = f(x)
        return np.tanh(x)

    @classmethod
    def load(cls, path, obs_dim: int | None = None, act_dim: int | None = None) -> "PolicyNetwork":
        """The policy in ``path``, checked through: ArtifactError (naming the file, what was
        expected and how to get a good one) for a missing, unreadable, truncated, wrong-format or
        inconsistent file, or one whose sizes are not the given ``obs_dim`` / ``act_dim``."""
        path = Path(path)
        if not path.is_file():
            raise artifact_error(path, "no such policy file", POLICY_EXPECTED, MissingArtifactError)
        import torch

        try:
            data = torch.load(path, map_location="cpu", weights_only=True)
        except Exception as e:  # torch raises many kinds here (unpickling, zip, EOF): all mean a bad file
            # torch's own text is left out: for garbage it advises weights_only=False, which
            # would not help and would run whatever pickle the file holds
            raise artifact_error(
                path,
                f"cannot be read as a torch checkpoint (truncated, corrupt or not a "
                f"policy file; torch.load raised {type(e).__name__})",
                POLICY_EXPECTED,
            ) from None
        if not isinstance(data, dict) or data.get("format") != FORMAT:
            found = data.get("format") if isinstance(data, dict) else type(data).__name__
            raise artifact_error(path, f"is not an {FORMAT} policy file (format {found!r})", POLICY_EXPECTED)
        weights, biases, activation, config = _checked_layers(path, data)
        policy = cls(weights, biases, activation, config)
        policy.path = path
        for name, want, got in (("obs_dim", obs_dim, policy.obs_dim), ("act_dim", act_dim, policy.act_dim)):
            if want is not None and got != want:
                raise artifact_error(path, f"its {name} is {got}, this use needs {want}", POLICY_EXPECTED)
        return policy

    def save(self, path) -> None:
        import torch

        state = {}
        for i, (w, b) in enumerate(zip(self.weights, self.biases)):
            state[f"layers.{i}.weight"] = torch.tensor(w, dtype=torch.float32)
            state[f"layers.{i}.bias"] = torch.tensor(b, dtype=torch.float32)
        torch.save(
            {
                "format": FORMAT,
                "obs_dim": self.obs_dim,
                "act_dim": self.act_dim,
                "hidden": [w.shape[0] for w in self.weights[:-1]],
                "activation": self.activation,
                "state_dict": state,
                "config": self.config,
            },
            Path(path),
        )


def _checked_layers(path, data: dict):
    """(weights, biases, activation, config) of a policy file's dict, every key, shape and value
    checked (ArtifactError naming the first problem)."""
    missing = [k for k in ("obs_dim", "act_dim", "hidden", "state_dict") if k not in data]
    if missing:
        raise artifact_error(path, f"lacks {missing}", POLICY_EXPECTED)
    hidden, state = data["hidden"], data["state_dict"]
    if not (isinstance(hidden, (list, tuple)) and all(isinstance(h, int) and h > 0 for h in hidden)):
        raise artifact_error(path, f"'hidden' is {hidden!r}, not a list of positive layer sizes", POLICY_EXPECTED)
    activation = data.get("activation", "relu")
    if activation not in ACTIVATIONS:
        raise artifact_error(path, f"unknown activation {activation!r}", f"one of {sorted(ACTIVATIONS)}")
    config = data.get("config") or {}
    if not isinstance(config, dict):
        raise artifact_error(path, f"'config' is a {type(config).__name__}, not a dict", POLICY_EXPECTED)
    sizes = [data["obs_dim"], *hidden, data["act_dim"]]
    weights, biases = [], []
    for i in range(len(sizes) - 1):
        for key, shape in ((f"layers.{i}.weight", (sizes[i + 1], sizes[i])), (f"layers.{i}.bias", (sizes[i + 1],))):
            tensor = state.get(key) if isinstance(state, dict) else None
            if tensor is None or not hasattr(tensor, "numpy"):
                raise artifact_error(path, f"its state_dict has no tensor {key!r}", POLICY_EXPECTED)
            value = tensor.detach().cpu().numpy().astype(float)
            if value.shape != shape:
                raise artifact_error(
                    path, f"{key} has shape {value.shape}, its sizes {sizes} need {shape}", POLICY_EXPECTED
                )
            if not np.all(np.isfinite(value)):
                raise artifact_error(path, f"{key} has non-finite values", POLICY_EXPECTED)
            (weights if key.endswith("weight") else biases).append(value)
    return weights, biases, activation, config
