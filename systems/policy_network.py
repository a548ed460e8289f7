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
    def load(cls, path) -> "PolicyNetwork":
        path = Path(path)
        if not path.is_file():
            raise FileNotFoundError(f"no policy file at {path}")
        import torch

        data = torch.load(path, map_location="cpu", weights_only=True)
        if not isinstance(data, dict) or data.get("format") != FORMAT:
            raise ValueError(f"{path} is not an {FORMAT} policy file")
        state = data["state_dict"]
        count = len(data["hidden"]) + 1
        weights = [state[f"layers.{i}.weight"].numpy() for i in range(count)]
        biases = [state[f"layers.{i}.bias"].numpy() for i in range(count)]
        policy = cls(weights, biases, data.get("activation", "relu"), data.get("config"))
        if (policy.obs_dim, policy.act_dim) != (data["obs_dim"], data["act_dim"]):
            raise ValueError(f"{path}: layer shapes do not match obs_dim / act_dim")
        return policy

    def save(self, path) -> None:
        import torch

        state = {}
        for i, (w, b) in enumerate(zip(self.weights, self.biases)):
            state[f"layers.{i}.weight"] = torch.tensor(w, dtype=torch.float32)
            state[f"layers.{i}.bias"] = torch.tensor(b, dtype=torch.float32)
        torch.save({"format": FORMAT, "obs_dim": self.obs_dim, "act_dim": self.act_dim,
                    "hidden": [w.shape[0] for w in self.weights[:-1]], "activation": self.activation,
                    "state_dict": state, "config": self.config}, Path(path))
