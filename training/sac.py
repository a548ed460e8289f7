"""SAC (stable-baselines3) for the joint-acceleration skills: defend, counter-attack, home.

``TrainSac(config, run_dir)`` trains through the Gymnasium envs of ``training/envs.py`` in
subprocess workers (each builds its own diagram from the picklable EnvConfig), follows the
curriculum schedule by epoch (``episodes_per_epoch`` finished episodes make one), logs to CSV
(and TensorBoard when installed), shows a progress bar, and checkpoints the policy, the optimisers
and the replay buffer. ``resume=True`` continues a run from its checkpoint. The trained actor is
exported as a ``PolicyNetwork`` file (``policy.pt``) that the skills load.
"""

import dataclasses
import json
import pickle
import sys
import time
from pathlib import Path

import numpy as np
import yaml

from ..systems.counter_attack_skill import CounterAttackConfig
from ..systems.defend_skill import DefendConfig
from ..systems.policy_network import PolicyNetwork
from .config_yaml import load_config
from .curriculum import CurriculumConfig, LevelConfig, level_at
from .envs import AirHockeySkillEnv, EnvConfig

SAC_TASKS = ("defend", "counter_attack", "home")


@dataclasses.dataclass(frozen=True)
class LevelOverride:
    """Fields of a curriculum start level (``LevelConfig``) to override; None keeps the seed's."""

    x: list[float] | None = None  # [min, max]
    y: float | None = None
    speed: list[float] | None = None  # [min, max]
    heading: float | None = None

    def apply(self, level: LevelConfig) -> LevelConfig:
        fields = {f.name: getattr(self, f.name) for f in dataclasses.fields(self)}
        fields = {k: tuple(v) if isinstance(v, list) else v for k, v in fields.items() if v is not None}
        return dataclasses.replace(level, **fields)


@dataclasses.dataclass(frozen=True)
class CurriculumLevels:
    """Overrides of the easy and hard start levels; medium stays halfway."""

    easy: LevelOverride = dataclasses.field(default_factory=LevelOverride)
    hard: LevelOverride = dataclasses.field(default_factory=LevelOverride)


# The env fields the SAC schedule sets (from curriculum_epochs, curriculum_levels and the task);
# every other EnvConfig field is the run's to choose, under ``env:``.
SCHEDULED_ENV_FIELDS = ("curriculum", "curriculum_level")
ENV_FIELDS = tuple(f.name for f in dataclasses.fields(EnvConfig) if f.name not in SCHEDULED_ENV_FIELDS)


def _migrate_record(data: dict) -> dict:
    """Keys of older config files: the env's fields at the top level (before ``env:``), and
    ``ent_coef: auto`` / ``auto_<initial value>`` (SB3's strings)."""
    flat = [k for k in ENV_FIELDS if k in data]
    if flat:
        env = data.get("env") or {}
        if not isinstance(env, dict) or set(flat) & set(env):
            raise ValueError(f"{sorted(flat)} are env fields: give them under env, once")
        data["env"] = {**{k: data.pop(k) for k in flat}, **env}
    ent_coef = data.get("ent_coef")
    if isinstance(ent_coef, str):
        if ent_coef == "auto":
            data["ent_coef"] = None
        elif ent_coef.startswith("auto_"):
            data["ent_coef"] = None
            data.setdefault("ent_coef_init", float(ent_coef[len("auto_") :]))
    return data


@dataclasses.dataclass(frozen=True)
class SacConfig:
    """A SAC run. Every field is documented; YAML keys must match (unknown keys are rejected)."""

    # The envs (training/envs.py, every field documented there): task (defend | counter_attack |
    # home), robot, noise, horizon, rewards (in YAML, the terms to change), home_starts, residual,
    # commanded_joints, hand_over, ... and the run's seed. Their curriculum is the schedule below.
    env: EnvConfig = EnvConfig()
    total_steps: int = 200_000  # environment steps over all workers
    n_envs: int = 2  # subprocess workers
    learning_rate: float = 3e-4
    buffer_size: int = 200_000
    batch_size: int = 256
    gamma: float = 0.99
    tau: float = 0.005
    learning_starts: int = 2_000
    train_freq: int = 1  # gradient steps happen every this many env steps (per worker)
    gradient_steps: int = 1
    hidden: list[int] = dataclasses.field(default_factory=lambda: [128, 128])
    # The entropy coefficient: a fixed value, or None: learned (SB3's "auto"), from ent_coef_init.
    ent_coef: float | None = None
    ent_coef_init: float = 1.0
    episodes_per_epoch: int = 30  # the seed's epoch: this many finished episodes
    curriculum_epochs: int = 200  # the schedule's length in epochs (the seed's 8000, scaled down)
    # Overrides of the easy / hard start levels, e.g. {hard: {speed: [1.0, 5.0]}}; medium stays
    # halfway. Empty: the seed's levels.
    curriculum_levels: CurriculumLevels = dataclasses.field(default_factory=CurriculumLevels)
    checkpoint_every: int = 20_000  # env steps
    torch_threads: int = 1  # torch's intra-op threads for the updates (small nets: 1 is fastest)
    # Residual runs start from the fallback: the actor's mean layer starts at zero and its log-std
    # bias at this value (exp(-2) = 0.14 of the action box before the residual scale); None keeps
    # SB3's initialisation.
    init_log_std: float | None = None

    def __post_init__(self):
        if not isinstance(self.env, EnvConfig):
            raise ValueError(f"env must be an EnvConfig, got {self.env!r}")
        if self.env.task not in SAC_TASKS:
            raise ValueError(f"SAC task must be one of {list(SAC_TASKS)}, got {self.env.task!r}")
        for name in SCHEDULED_ENV_FIELDS:
            if getattr(self.env, name) != getattr(EnvConfig(), name):
                raise ValueError(f"env.{name} is set by curriculum_epochs, curriculum_levels and the task")
        for name in (
            "total_steps",
            "n_envs",
            "buffer_size",
            "batch_size",
            "episodes_per_epoch",
            "curriculum_epochs",
            "torch_threads",
        ):
            if getattr(self, name) < 1:
                raise ValueError(f"{name} must be >= 1, got {getattr(self, name)}")
        if not isinstance(self.curriculum_levels, CurriculumLevels):
            raise ValueError(f"curriculum_levels must be a CurriculumLevels, got {self.curriculum_levels!r}")
        if self.ent_coef is not None and not self.ent_coef > 0.0:
            raise ValueError(f"ent_coef must be > 0 or None (learned), got {self.ent_coef}")
        if not self.ent_coef_init > 0.0:
            raise ValueError(f"ent_coef_init must be > 0, got {self.ent_coef_init}")

    def sb3_ent_coef(self):
        """``ent_coef`` as stable-baselines3 takes it: a float, or "auto" / "auto_<initial value>"."""
        if self.ent_coef is not None:
            return float(self.ent_coef)
        return "auto" if self.ent_coef_init == 1.0 else f"auto_{self.ent_coef_init}"

    def env_config(self) -> EnvConfig:
        levels = {
            name: getattr(self.curriculum_levels, name).apply(getattr(CurriculumConfig(), name))
            for name in ("easy", "hard")
        }
        curriculum = CurriculumConfig(total_epochs=self.curriculum_epochs, **levels)
        level = 0.0 if self.env.task in ("defend", "counter_attack") else 2.0
        return dataclasses.replace(self.env, curriculum=curriculum, curriculum_level=level)

    def to_yaml(self) -> str:
        """What ``from_yaml`` reads back to this config (the run folder's ``config.yaml``)."""
        data = dataclasses.asdict(self)
        for name in SCHEDULED_ENV_FIELDS:
            del data["env"][name]
        return yaml.safe_dump(data, sort_keys=False)

    @classmethod
    def from_yaml(cls, path) -> "SacConfig":
        """Loaded with ``yaml_load_typed``: unknown keys and values of the wrong type are rejected."""
        return load_config(cls, path, migrate=_migrate_record)

    @classmethod
    def smoke(cls, task: str = "defend", robot: str = "iiwa") -> "SacConfig":
        return cls(
            env=EnvConfig(task=task, robot=robot, horizon=50),
            total_steps=300,
            n_envs=1,
            learning_starts=100,
            batch_size=32,
            buffer_size=1000,
            hidden=[16, 16],
            episodes_per_epoch=2,
            curriculum_epochs=4,
            checkpoint_every=200,
        )


def _make_env(config: EnvConfig, rank: int):
    def build():
        from stable_baselines3.common.monitor import Monitor

        env = AirHockeySkillEnv(dataclasses.replace(config, seed=config.seed * 1000 + rank))
        return Monitor(env, info_keywords=("success",))

    return build


def policy_file_config(config: EnvConfig, total_steps: int) -> dict:
    """What an exported policy file records: its task, robot and steps, and for a residual policy
    its scale and the intercept fallback it was trained on (the skill keeps that one)."""
    out = {
        "task": config.task,
        "robot": config.robot,
        "total_steps": int(total_steps),
        "residual": float(config.residual),
    }
    if config.residual_fade > 0.0:
        out["residual_fade"] = float(config.residual_fade)
    if config.residual > 0.0 and config.task in ("defend", "counter_attack"):
        skill_config = DefendConfig() if config.task == "defend" else CounterAttackConfig()
        out["intercept"] = dataclasses.asdict(skill_config.intercept)
    return out


def start_from_zero_mean(model, log_std: float) -> None:
    """The actor's deterministic action starts at 0 everywhere (a residual policy then starts as
    the fallback) with exploration noise exp(log_std) before the tanh."""
    import torch

    actor = model.policy.actor
    with torch.no_grad():
        actor.mu.weight.zero_()
        actor.mu.bias.zero_()
        actor.log_std.weight.zero_()
        actor.log_std.bias.fill_(float(log_std))


def next_update_checksum(model) -> float:
    """Runs one gradient step and returns the sum of the policy's parameters after it."""
    model.train(gradient_steps=1, batch_size=model.batch_size)
    return float(sum(p.detach().double().sum().item() for p in model.policy.parameters()))


def load_checkpoint(run_dir: Path, env=None):
    """The SAC model of a run's checkpoint with its replay buffer and random state restored."""
    import torch
    from stable_baselines3 import SAC

    run_dir = Path(run_dir)
    from stable_baselines3.common.logger import configure

    model = SAC.load(run_dir / "checkpoint.zip", env=env, device="cpu")
    model.set_logger(configure(None, []))
    model.load_replay_buffer(run_dir / "replay_buffer.pkl")
    with (run_dir / "trainer_state.pkl").open("rb") as f:
        saved = pickle.load(f)
    torch.set_rng_state(saved["torch_rng"])
    np.random.set_state(saved["numpy_rng"])
    return model, saved["trainer"]


def export_policy(model, path: Path, config: dict) -> Path:
    """Writes the SAC actor's deterministic policy as a PolicyNetwork file."""
    import torch

    actor = model.policy.actor
    linears = [m for m in actor.latent_pi if isinstance(m, torch.nn.Linear)] + [actor.mu]
    weights = [m.weight.detach().cpu().numpy() for m in linears]
    biases = [m.bias.detach().cpu().numpy() for m in linears]
    PolicyNetwork(weights, biases, "relu", config).save(path)
    return path


def TrainSac(config: SacConfig, run_dir: Path, *, resume: bool = False, show_progress: bool = True) -> dict:
    import torch
    from stable_baselines3 import SAC
    from stable_baselines3.common.callbacks import BaseCallback
    from stable_baselines3.common.logger import configure
    from stable_baselines3.common.vec_env import DummyVecEnv, SubprocVecEnv

    torch.set_num_threads(config.torch_threads)
    run_dir = Path(run_dir)
    (run_dir / "checkpoints").mkdir(parents=True, exist_ok=True)
    checkpoint = run_dir / "checkpoint.zip"
    buffer_file = run_dir / "replay_buffer.pkl"
    state_file = run_dir / "trainer_state.pkl"
    if resume and not checkpoint.is_file():
        raise ValueError(f"--resume: no checkpoint in {run_dir}")
    (run_dir / "config.yaml").write_text(config.to_yaml())
    env_config = config.env_config()
    makers = [_make_env(env_config, rank) for rank in range(config.n_envs)]
    venv = SubprocVecEnv(makers, start_method="spawn") if config.n_envs > 1 else DummyVecEnv(makers)
    formats = ["csv"]
    try:
        import tensorboard  # noqa: F401

        formats.append("tensorboard")
    except ImportError:
        pass
    logger = configure(str(run_dir), formats)
    trainer = {"episodes": 0, "successes": [], "start_wall": time.time(), "wall_before": 0.0}
    if resume:
        model, saved = load_checkpoint(run_dir, venv)
        trainer.update(saved)
        trainer["start_wall"] = time.time()
    else:
        model = SAC(
            "MlpPolicy",
            venv,
            learning_rate=config.learning_rate,
            buffer_size=config.buffer_size,
            batch_size=config.batch_size,
            gamma=config.gamma,
            tau=config.tau,
            learning_starts=config.learning_starts,
            train_freq=config.train_freq,
            gradient_steps=config.gradient_steps,
            ent_coef=config.sb3_ent_coef(),
            policy_kwargs={"net_arch": list(config.hidden)},
            seed=config.env.seed,
            device="cpu",
            verbose=0,
        )
        if config.init_log_std is not None:
            start_from_zero_mean(model, config.init_log_std)
    model.set_logger(logger)

    def save():
        model.save(checkpoint)
        model.save_replay_buffer(buffer_file)
        trainer_now = dict(trainer)
        trainer_now["wall_before"] = trainer["wall_before"] + time.time() - trainer["start_wall"]
        with state_file.open("wb") as f:
            pickle.dump(
                {"trainer": trainer_now, "torch_rng": torch.get_rng_state(), "numpy_rng": np.random.get_state()}, f
            )

    class Progress(BaseCallback):
        def _on_step(self) -> bool:
            for info in self.locals.get("infos", []):
                if "episode" in info:
                    trainer["episodes"] += 1
                    trainer["successes"].append(bool(info.get("success", False)))
            epoch = trainer["episodes"] / config.episodes_per_epoch
            level = level_at(env_config.curriculum, epoch)
            if env_config.task in ("defend", "counter_attack"):
                self.training_env.env_method("set_curriculum_level", level)
            recent = trainer["successes"][-100:]
            self.logger.record("curriculum/epoch", epoch)
            self.logger.record("curriculum/level", level)
            self.logger.record("rollout/success_rate_100", float(np.mean(recent)) if recent else 0.0)
            steps = self.model.num_timesteps
            if steps % config.checkpoint_every < venv.num_envs:
                save()
                # each checkpoint's actor too, so that a run's checkpoints can be evaluated apart
                export_policy(
                    self.model, run_dir / "checkpoints" / f"policy_{steps}.pt", policy_file_config(env_config, steps)
                )
            if show_progress and sys.stderr.isatty() and steps % 100 < venv.num_envs:
                frac = min(1.0, steps / config.total_steps)
                sys.stderr.write(
                    f"\rsac {env_config.task} [{'#' * int(30 * frac):<30}] {steps}/{config.total_steps} "
                    f"episodes {trainer['episodes']} level {level:.2f} success {np.mean(recent) if recent else 0:.2f}"
                )
                sys.stderr.flush()
            return True

    start = time.time()
    remaining = max(0, config.total_steps - model.num_timesteps)
    model.learn(total_timesteps=remaining, callback=Progress(), reset_num_timesteps=not resume, log_interval=1)
    wall = time.time() - start
    save()
    export_policy(model, run_dir / "policy.pt", policy_file_config(env_config, int(model.num_timesteps)))
    # The update that would come next, done on the uninterrupted model: a resume from the
    # checkpoint must reproduce it exactly (tests/test_training.py).
    (run_dir / "next_update.json").write_text(json.dumps({"checksum": next_update_checksum(model)}) + "\n")
    if show_progress and sys.stderr.isatty():
        sys.stderr.write("\n")
    venv.close()
    summary = {
        "task": env_config.task,
        "robot": env_config.robot,
        "env_steps": int(model.num_timesteps),
        "episodes": trainer["episodes"],
        "wall_time_s": wall,
        "env_steps_per_s": remaining / wall if wall else 0.0,
        "success_rate_last_100": float(np.mean(trainer["successes"][-100:])) if trainer["successes"] else 0.0,
        "run_dir": str(run_dir),
    }
    (run_dir / "summary.json").write_text(json.dumps(summary, indent=1) + "\n")
    return summary


def PlotRun(run_dir: Path, out: Path | None = None) -> Path:
    """A PNG learning curve from a run's ``progress.csv`` (episode reward and success)."""
    import csv

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    run_dir = Path(run_dir)
    csv_path = run_dir / "progress.csv"
    if not csv_path.is_file():
        raise ValueError(f"no progress.csv in {run_dir}")
    rows = list(csv.DictReader(csv_path.open()))
    if not rows:
        raise ValueError(f"{csv_path} has no rows yet")

    def column(name):
        xs, ys = [], []
        for row in rows:
            if row.get(name) not in (None, "") and row.get("time/total_timesteps") not in (None, ""):
                xs.append(float(row["time/total_timesteps"]))
                ys.append(float(row[name]))
        return xs, ys

    # The curriculum level is drawn too: training success falls as the starts get harder.
    fig, axes = plt.subplots(1, 3, figsize=(14, 3.5))
    for ax, name, label in (
        (axes[0], "rollout/ep_rew_mean", "mean episode reward"),
        (axes[1], "rollout/success_rate_100", "success (last 100 episodes)"),
        (axes[2], "curriculum/level", "curriculum level (0 easy, 2 hard)"),
    ):
        xs, ys = column(name)
        ax.plot(xs, ys)
        ax.set_xlabel("env steps")
        ax.set_ylabel(label)
    fig.tight_layout()
    out = Path(out) if out else run_dir / "learning_curve.png"
    fig.savefig(out, dpi=110)
    plt.close(fig)
    return out
