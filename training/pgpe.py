"""PGPE (Sehnke et al. 2008) for the theta of the rule-based hit and prepare skills.

Symmetric sampling: each generation draws ``pairs`` perturbations eps ~ N(0, sigma^2) and
evaluates mu + eps and mu - eps on the same seeded episodes (common random numbers). With
r_T = (r+ - r-) / 2 and r_S = (r+ + r-) / 2 - b (b: the running mean fitness), normalised by the
fitness spread,

    mu    <- mu    + lr_mu    * sum(eps r_T) / pairs
    sigma <- sigma + lr_sigma * sum(((eps^2 - sigma^2) / sigma) r_S) / pairs   (the adaptive sigma)

The search runs on theta / theta_default (every entry starts at 1), so the four very different
scales of theta get one step size. A population is evaluated by a pluggable backend: a local
process pool (default) or Ray (``--ray`` for a local instance, ``--ray-address`` for a cluster);
each worker builds its skill rig once and reuses it. Seeds make a generation reproducible.
"""

import csv
import dataclasses
import json
import math
import sys
import time
from pathlib import Path

import numpy as np
import yaml

from ..diagrams.task_episodes import TaskEpisodes
from ..systems.hit_skill import DEFAULT_HIT_THETA
from ..systems.prepare_skill import DEFAULT_PREPARE_THETA
from .envs import hit_triangle_reward

DEFAULTS = {"hit": DEFAULT_HIT_THETA, "prepare": DEFAULT_PREPARE_THETA}


@dataclasses.dataclass
class PgpeConfig:
    skill: str = "hit"  # hit | prepare
    robot: str = "iiwa"
    generations: int = 30
    pairs: int = 8  # symmetric pairs per generation (population 2 * pairs)
    episodes: int = 8  # seeded episodes per evaluation of one theta
    sigma_init: float = 0.3  # relative to the default theta
    sigma_min: float = 0.02
    sigma_max: float = 1.0
    # With the update normalised by the fitness spread, lr_mu 0.2 moved theta by about 1 % a
    # generation (a 6-generation prepare run: under 4 % in all); 1.0 moves it 2-5 %.
    lr_mu: float = 1.0
    lr_sigma: float = 0.1
    noise: bool = True
    horizon: int = 250  # control steps per episode
    seed: int = 0

    def __post_init__(self):
        if self.skill not in DEFAULTS:
            raise ValueError(f"PGPE skill must be one of {sorted(DEFAULTS)}, got {self.skill!r}")
        for name in ("generations", "pairs", "episodes", "horizon"):
            if getattr(self, name) < 1:
                raise ValueError(f"{name} must be >= 1, got {getattr(self, name)}")
        if not 0 < self.sigma_min <= self.sigma_init <= self.sigma_max:
            raise ValueError("need 0 < sigma_min <= sigma_init <= sigma_max")

    @classmethod
    def smoke(cls, skill: str = "hit") -> "PgpeConfig":
        return cls(skill=skill, generations=1, pairs=1, episodes=1, horizon=60)

    @classmethod
    def from_yaml(cls, path) -> "PgpeConfig":
        data = yaml.safe_load(Path(path).read_text()) or {}
        unknown = set(data) - {f.name for f in dataclasses.fields(cls)}
        if unknown:
            raise ValueError(f"{path}: unknown keys {sorted(unknown)}")
        return cls(**data)


# ---------------------------------------------------------------- fitness (runs in workers)

_RIGS = {}


def _rig(skill: str, robot: str, noise: bool):
    key = (skill, robot, noise)
    if key not in _RIGS:
        from ..diagrams.scenario import load_scenario
        from ..diagrams.skill_rig import MakeSkillRig
        from ..systems.noise_injector import NoiseModel

        _RIGS[key] = MakeSkillRig(load_scenario(robot), skill, noise=NoiseModel() if noise else NoiseModel.off())
    return _RIGS[key]


def episode_fitness(skill: str, rig, gen: TaskEpisodes, k: int, horizon: int, episode_seed: int) -> float:
    """One episode's fitness. Hit: 100 for a goal, else the seed's after-hit triangle reward
    0.3 s after the contact (10 + |v| on target, minus the angle off it), -1 without contact.
    The episode runs on after that reading until the goal, the puck's return (x > 0 moving back),
    a re-serve or the horizon: a shot takes over a second to reach the goal, so stopping at the
    reading would leave the goal term out. Prepare: 10 in the success region at the end, -10 across
    the midline or out, else minus the distance from the region."""
    start = gen.start(k)
    rig.reset(episode_seed, puck_state=start.puck, q=start.q, v=start.v)
    world, sim = rig.world, rig.simulation
    serves = world.referee_status(sim.context)["serves"]
    contact_step, shot = None, None
    for step in range(1, horizon + 1):
        sim.step()
        status = world.referee_status(sim.context)
        puck = world.puck_state(sim.context)
        if skill == "hit":
            if status["goals_home"] > 0:
                return 100.0
            if contact_step is None and math.hypot(puck[3], puck[4]) > 0.1 + math.hypot(*start.puck[3:5]):
                contact_step = step
            if shot is None and contact_step is not None and step - contact_step >= 15:
                p_r = np.array([puck[0] + 1.51, puck[1]])
                shot = float(hit_triangle_reward(p_r, puck[3:5], 10.0))
            if status["serves"] > serves or (shot is not None and puck[0] > 0 and puck[3] < 0):
                break
        else:
            if abs(puck[1]) < 0.01 or puck[0] > 0 or status["serves"] > serves:
                return -10.0
    if skill == "hit":
        return -1.0 if shot is None else shot
    x, y = puck[0], abs(puck[1])
    if -0.8 < x <= -0.2 and y < 0.39105 and puck[3] < 0.1:
        return 10.0
    return -float(max(0.0, y - 0.39105) + max(0.0, -0.8 - x) + max(0.0, x + 0.2))


def evaluate_theta(job) -> float:
    """Worker entry: (skill, robot, noise, theta, episode seeds, horizon) -> mean fitness."""
    skill, robot, noise, theta, seed, episodes, horizon = job
    from ..systems.hit_skill import HitConfig
    from ..systems.prepare_skill import PrepareConfig

    rig = _rig(skill, robot, noise)
    rig.skill.config = (HitConfig(theta=tuple(theta)) if skill == "hit"
                        else dataclasses.replace(PrepareConfig(), theta=tuple(theta)))
    gen = TaskEpisodes(skill, robot, seed)
    return float(np.mean([episode_fitness(skill, rig, gen, k, horizon, seed * 7919 + k) for k in range(episodes)]))


# ---------------------------------------------------------------- backends

class LocalBackend:
    """A process pool on this machine (``workers`` processes; 1 runs in this process)."""

    def __init__(self, workers: int = 1):
        self.workers = workers
        self._pool = None
        if workers > 1:
            import multiprocessing

            self._pool = multiprocessing.get_context("spawn").Pool(workers)

    def map(self, jobs):
        return [evaluate_theta(j) for j in jobs] if self._pool is None else self._pool.map(evaluate_theta, jobs)

    def close(self):
        if self._pool is not None:
            self._pool.close()
            self._pool.join()


class RayBackend:
    """Ray tasks: a local instance (``address=None``) or a cluster (``address="ray://..."`` or "auto")."""

    def __init__(self, address: str | None = None, num_cpus: int | None = None):
        try:
            import ray
        except ImportError:
            raise ValueError("Ray is not installed: pip install 'ray>=2.9' (or the project's [ray] extra)") from None
        self._ray = ray
        if not ray.is_initialized():
            kwargs = {"address": address} if address else {"num_cpus": num_cpus, "include_dashboard": False}
            ray.init(ignore_reinit_error=True, log_to_driver=False, **kwargs)
        self._remote = ray.remote(evaluate_theta)

    def map(self, jobs):
        return self._ray.get([self._remote.remote(j) for j in jobs])

    def close(self):
        pass


# ---------------------------------------------------------------- the optimiser

def pgpe_step(mu, sigma, eps, r_plus, r_minus, baseline, config: PgpeConfig):
    """One PGPE update (symmetric sampling, adaptive sigma); returns (mu, sigma)."""
    r_all = np.concatenate([r_plus, r_minus])
    scale = max(float(r_all.max() - r_all.min()), 1e-8)
    r_t = (r_plus - r_minus) / 2.0 / scale
    r_s = ((r_plus + r_minus) / 2.0 - baseline) / scale
    mu = mu + config.lr_mu * (eps * r_t[:, None]).sum(0) / len(eps)
    grad_sigma = (((eps ** 2 - sigma ** 2) / sigma) * r_s[:, None]).sum(0) / len(eps)
    sigma = np.clip(sigma + config.lr_sigma * grad_sigma, config.sigma_min, config.sigma_max)
    return mu, sigma


def TrainPgpe(config: PgpeConfig, run_dir: Path, backend=None, show_progress: bool = True) -> dict:
    run_dir = Path(run_dir)
    run_dir.mkdir(parents=True, exist_ok=True)
    (run_dir / "config.yaml").write_text(yaml.safe_dump(dataclasses.asdict(config), sort_keys=False))
    base = np.asarray(DEFAULTS[config.skill], float)
    d = len(base)
    mu = np.ones(d)
    sigma = np.full(d, config.sigma_init)
    backend = backend or LocalBackend(1)
    baseline = None
    rows = []
    start = time.time()
    with (run_dir / "progress.csv").open("w", newline="") as f:
        writer = csv.writer(f)
        writer.writerow(["generation", "fitness_mu", "fitness_mean", "fitness_best", "evaluations", "wall_s"]
                        + [f"theta{i}" for i in range(d)] + [f"sigma{i}" for i in range(d)])
        for g in range(config.generations):
            rng = np.random.default_rng([config.seed, g])
            eps = rng.normal(size=(config.pairs, d)) * sigma
            episode_seed = config.seed * 1000 + g
            thetas = [mu] + [mu + e for e in eps] + [mu - e for e in eps]
            jobs = [(config.skill, config.robot, config.noise, tuple((t * base).tolist()), episode_seed,
                     config.episodes, config.horizon) for t in thetas]
            fitness = np.array(backend.map(jobs))
            f_mu, r_plus, r_minus = fitness[0], fitness[1:1 + config.pairs], fitness[1 + config.pairs:]
            baseline = float(np.mean(fitness[1:])) if baseline is None else 0.8 * baseline + 0.2 * float(np.mean(fitness[1:]))
            mu, sigma = pgpe_step(mu, sigma, eps, r_plus, r_minus, baseline, config)
            row = [g, f_mu, float(np.mean(fitness[1:])), float(fitness.max()), len(jobs), time.time() - start] \
                + list(mu * base) + list(sigma)
            writer.writerow(row)
            f.flush()
            rows.append(row)
            if show_progress and sys.stderr.isatty():
                sys.stderr.write(f"\rpgpe {config.skill} generation {g + 1}/{config.generations} fitness(mu) {f_mu:.2f} "
                                 f"mean {np.mean(fitness[1:]):.2f}")
                sys.stderr.flush()
    if show_progress and sys.stderr.isatty():
        sys.stderr.write("\n")
    backend.close()
    theta = (mu * base).tolist()
    result = {"skill": config.skill, "theta": theta, "theta_default": base.tolist(), "sigma": sigma.tolist(),
              "generations": config.generations, "evaluations": len(rows) * (1 + 2 * config.pairs),
              "wall_time_s": time.time() - start, "fitness_mu_first": rows[0][1], "fitness_mu_last": rows[-1][1]}
    (run_dir / "theta.json").write_text(json.dumps(result, indent=1) + "\n")
    return result


def PlotPgpe(run_dir: Path, out: Path | None = None) -> Path:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    run_dir = Path(run_dir)
    rows = list(csv.DictReader((run_dir / "progress.csv").open()))
    if not rows:
        raise ValueError(f"{run_dir}/progress.csv has no rows")
    g = [int(r["generation"]) for r in rows]
    fig, ax = plt.subplots(figsize=(6, 3.5))
    for key, label in (("fitness_mu", "fitness of mu"), ("fitness_mean", "population mean"), ("fitness_best", "best")):
        ax.plot(g, [float(r[key]) for r in rows], label=label)
    ax.set_xlabel("generation")
    ax.set_ylabel("fitness")
    ax.legend()
    fig.tight_layout()
    out = Path(out) if out else run_dir / "learning_curve.png"
    fig.savefig(out, dpi=110)
    plt.close(fig)
    return out

