"""PGPE (Sehnke et al. 2008) for the parameters of the rule-based hit and prepare skills.

Symmetric sampling: each generation draws ``pairs`` perturbations eps ~ N(0, sigma^2) and
evaluates mu + eps and mu - eps on the same seeded episodes (common random numbers). With
r_T = (r+ - r-) / 2 and r_S = (r+ + r-) / 2 - b (b: mu's fitness on the same episodes),
normalised by the fitness spread of the samples (no update when they all score the same),

    mu    <- mu    + lr_mu    * sum(eps r_T) / pairs
    sigma <- sigma + lr_sigma * sum(((eps^2 - sigma^2) / sigma) r_S) / pairs   (the adaptive sigma)

The search vector is theta (unless ``PgpeConfig.tune_theta`` is off) and, optionally, other
float fields of the skill's config (``PgpeConfig.parameters``), each divided by its base (its
``PgpeConfig.start`` value, else its default; every entry starts at 1), so their very different
scales get one step size. The fitness is
scored on the evaluation harness's episodes of the skill's task, played by the task's whole
hierarchical agent (switcher, FSM, filter, layers) in the noisy world, with the agent step fixed
at 1 ms so that a score does not depend on the machine's load. The search starts from the
config's defaults (or ``start``), not from a shipped tuning (models/theta); each generation also
scores the config's defaults. A population is evaluated by a pluggable backend: a local process
pool (default) or Ray actors (``--ray`` for a local instance, ``--ray-address`` for a cluster); each
worker builds its world and agent once and reuses them. Seeds make a generation reproducible; on
Ray, a worker lost mid-generation is replaced and its job run again, with the same result.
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

from ..diagrams.agent_chain import MakeNoisyWorld
from ..diagrams.harness.evaluation import RunTaskEpisode, load_agent
from ..diagrams.harness.task_episodes import HORIZON, TaskEpisodes
from ..diagrams.scenario import load_scenario
from ..diagrams.world import WorldSimulation
from ..systems.hit_skill import DEFAULT_HIT_THETA, HitConfig
from ..systems.noise_injector import NoiseModel
from ..systems.prepare_skill import DEFAULT_PREPARE_THETA, PrepareConfig
from ..systems.skill import Skill
from ..systems.table_geometry import HIT_REGION_X, HIT_WIDTH
from .config_yaml import load_config
from .envs import hit_triangle_reward

DEFAULTS = {"hit": DEFAULT_HIT_THETA, "prepare": DEFAULT_PREPARE_THETA}


@dataclasses.dataclass(frozen=True)
class PgpeConfig:
    skill: str = "hit"  # hit | prepare
    robot: str = "iiwa"
    generations: int = 30
    pairs: int = 8  # symmetric pairs per generation (population 2 * pairs)
    episodes: int = 8  # seeded episodes per evaluation of one theta
    sigma_init: float = 0.3  # relative to the default theta
    sigma_min: float = 0.02
    sigma_max: float = 1.0
    # With the update normalised by the fitness spread, a small lr_mu hardly moves theta within
    # a run of a few generations; 1.0 moves it by a few percent a generation.
    lr_mu: float = 1.0
    lr_sigma: float = 0.1
    noise: bool = True
    horizon: int = HORIZON  # control steps per episode at most (the harness's 500; less: smoke runs)
    # Float fields of the skill's config tuned along with theta, each relative to its default
    # (e.g. the hit's strike_speed and mallet_restitution, which its aim models).
    parameters: list[str] = dataclasses.field(default_factory=list)
    # Where the search of a named parameter starts, when not at its default (e.g. a rule that is
    # off by default, its field None): {name: value}, each finite and non-zero, and the search runs
    # relative to it. The tracked default stays the skill config's own.
    start: dict[str, float] = dataclasses.field(default_factory=dict)
    # False: theta stays at its default and only ``parameters`` are searched (a run that tunes a
    # rule parameter whose effect theta's perturbations would bury in noise).
    tune_theta: bool = True
    # Each generation also scores the default (theta and parameters) on its episodes, so that the
    # learning curve shows mu against the default on the same starts (one more evaluation each).
    track_default: bool = True
    # Generation g's episodes are the harness's ``--seed seed * 1000 + g``: keep it off the seeds
    # the result is judged on (``airhockey evaluate`` defaults to 0-3).
    seed: int = 11

    def __post_init__(self):
        if self.skill not in DEFAULTS:
            raise ValueError(f"PGPE skill must be one of {sorted(DEFAULTS)}, got {self.skill!r}")
        for name in ("generations", "pairs", "episodes", "horizon"):
            if getattr(self, name) < 1:
                raise ValueError(f"{name} must be >= 1, got {getattr(self, name)}")
        if not 0 < self.sigma_min <= self.sigma_init <= self.sigma_max:
            raise ValueError("need 0 < sigma_min <= sigma_init <= sigma_max")
        if not isinstance(self.parameters, list):
            raise ValueError(f"parameters must be a list of field names, got {self.parameters!r}")
        if not isinstance(self.start, dict):
            raise ValueError(f"start must map parameter names to values, got {self.start!r}")
        tunable_parameters(self.skill, self.parameters, self.start)
        if not self.tune_theta and not self.parameters:
            raise ValueError("tune_theta is off and no parameters are named: nothing to search")

    @classmethod
    def smoke(cls, skill: str = "hit") -> "PgpeConfig":
        return cls(skill=skill, generations=1, pairs=1, episodes=1, horizon=60)

    @classmethod
    def from_yaml(cls, path) -> "PgpeConfig":
        """Loaded with ``yaml_load_typed``: unknown keys and values of the wrong type are rejected."""
        return load_config(cls, path)


# ---------------------------------------------------------------- fitness (runs in workers)

SKILL_CONFIGS = {"hit": HitConfig, "prepare": PrepareConfig}
# A perturbed value is kept at least this fraction of its base (start or default): the rule
# parameters are positive scales and rates, and the Gaussian tail would otherwise now and then
# flip a sign.
MIN_RELATIVE = 0.05


def tunable_parameters(skill: str, names, start: dict | None = None) -> dict:
    """The search's base values of the named extra parameters of ``skill``'s config, checked:
    each a float field (not ``theta``) whose base (its ``start`` value, else its default) is a
    finite non-zero float, since the search runs relative to it."""
    cls = SKILL_CONFIGS[skill]
    fields = {f.name: f for f in dataclasses.fields(cls)}
    defaults = cls()
    start = start or {}
    stray = set(start) - set(names)
    if stray:
        raise ValueError(f"PGPE start names {sorted(stray)}, which are not among the parameters {list(names)}")
    out = {}
    for name in names:
        if name == "theta" or name not in fields:
            raise ValueError(
                f"PGPE parameter {name!r} is not a tunable field of {cls.__name__} "
                f"(float fields: {sorted(n for n in fields if isinstance(getattr(defaults, n), float))})"
            )
        if name in out:
            raise ValueError(f"PGPE parameter {name!r} is listed twice")
        value = start.get(name, getattr(defaults, name))
        if isinstance(value, int) and not isinstance(value, bool) and name in start:
            value = float(value)
        if not isinstance(value, float) or not math.isfinite(value) or value == 0.0:
            what = f"its start {value!r}" if name in start else f"its default {value!r} (give a start)"
            raise ValueError(f"PGPE parameter {name!r}: {what} is not a finite non-zero float")
        out[name] = value
    return out


def skill_config(skill: str, theta, parameters: dict | None = None):
    """The skill's default config with ``theta`` and the given parameters (ValueError if invalid)."""
    return dataclasses.replace(
        SKILL_CONFIGS[skill](),
        theta=tuple(float(v) for v in theta),
        **{k: float(v) for k, v in (parameters or {}).items()},
    )


@dataclasses.dataclass
class FitnessRig:
    """One worker's world and agent, built once: the evaluation harness's noisy world with the
    task's hierarchical agent, so that PGPE scores what ``airhockey evaluate`` scores."""

    simulation: object  # WorldSimulation
    chain: object  # the home side's AgentChain
    agent: object  # HierarchicalAgent for the task
    skill: object  # the agent's HitSkill or PrepareSkill, whose config each evaluation sets


_RIGS = {}


def _rig(skill: str, robot: str, noise: bool) -> FitnessRig:
    key = (skill, robot, noise)
    if key not in _RIGS:
        world, chains = MakeNoisyWorld(load_scenario(robot), NoiseModel() if noise else NoiseModel.off())
        agent = load_agent("hierarchical", robot, world.control_period, task=skill)
        _RIGS[key] = FitnessRig(
            WorldSimulation(world), chains["home"], agent, agent.systems.skills[Skill[skill.upper()]]
        )
    return _RIGS[key]


def episode_fitness(skill: str, rig: FitnessRig, gen: TaskEpisodes, k: int, horizon: int, seed: int) -> tuple:
    """Episode ``k`` of the task's harness episodes (world seed ``seed * 100_003 + k``, as in
    ``airhockey evaluate --seed seed``) with the agent step fixed at 1 ms; returns (fitness, steps).

    Hit: 100 for the task's success (a goal), else the seed's after-hit triangle reward 0.3 s
    after the contact (10 + |v| on target, minus the angle off it), -1 without contact. Prepare:
    10 for the task's success, -10 for a puck lost across the midline, the centre line or by a
    re-serve, else minus its distance from the success region at the end. ``horizon`` cuts the
    episode short of the harness's (smoke runs)."""
    world = rig.simulation.world
    start = gen.start(k)
    speed0 = math.hypot(*start.puck[3:5])
    seen = {"contact": None, "shot": None, "lost": False}

    def on_step(step, context):
        if step > horizon:
            raise _Horizon
        puck = world.puck_state(context)
        if skill == "hit":
            if seen["contact"] is None and math.hypot(puck[3], puck[4]) > 0.1 + speed0:
                seen["contact"] = step
            if seen["shot"] is None and seen["contact"] is not None and step - seen["contact"] >= 15:
                seen["shot"] = float(hit_triangle_reward(np.array([puck[0] + 1.51, puck[1]]), puck[3:5], 10.0))
        elif abs(puck[1]) < 0.01 or puck[0] > 0:
            seen["lost"] = True
        seen["puck"] = puck

    try:
        record = RunTaskEpisode(
            rig.simulation, rig.chain, rig.agent, gen, k, seed, fixed_step_time=1e-3, on_step=on_step
        )
        success, steps = record["success"], record["length"]
    except _Horizon:
        success, steps = False, horizon
    if skill == "hit":
        return (100.0 if success else (-1.0 if seen["shot"] is None else seen["shot"])), steps
    if success:
        return 10.0, steps
    puck = seen["puck"]
    x, y = puck[0], abs(puck[1])
    if seen["lost"] or steps < min(horizon, HORIZON):  # ended early: lost (midline, centre, re-serve)
        return -10.0, steps
    return -float(max(0.0, y - HIT_WIDTH) + max(0.0, HIT_REGION_X[0] - x) + max(0.0, x - HIT_REGION_X[1])), steps


class _Horizon(Exception):
    """Raised from the step callback to cut an episode at the fitness horizon."""


def evaluate_theta(job) -> tuple:
    """Worker entry: (skill, robot, noise, theta, parameters, episode seed, episodes, horizon) ->
    (mean fitness, control steps). A config its skill rejects (a value out of its valid range)
    scores the fitness floor (hit -1, prepare -10) without being run."""
    skill, robot, noise, theta, parameters, seed, episodes, horizon = job
    rig = _rig(skill, robot, noise)
    try:
        config = skill_config(skill, theta, parameters)
    except ValueError:
        return (-1.0 if skill == "hit" else -10.0), 0
    rig.skill.config = config
    gen = TaskEpisodes(skill, robot, seed)
    results = [episode_fitness(skill, rig, gen, k, horizon, seed) for k in range(episodes)]
    return float(np.mean([r[0] for r in results])), int(sum(r[1] for r in results))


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


class _FitnessActor:
    """One Ray worker: evaluates jobs in its own process, building its world and agent once."""

    def evaluate(self, job) -> tuple:
        return evaluate_theta(job)


class RayBackend:
    """Ray actors on a local instance (``address=None``) or a cluster (``address="ray://..."`` or
    "auto"): ``actors`` of them (default: one per CPU), one job each at a time.

    A worker lost in the middle of a generation (its process killed, its node gone) is replaced
    and its unfinished job runs again; every job is seeded (the agent step fixed), so the
    generation's result is the uninterrupted one. A job that has lost ``max_retries`` + 1 workers
    is an error (it is likely what kills them); an exception raised by the job itself is not
    retried. ``replaced`` counts the workers replaced. ``on_dispatch(backend, index, actor)``, if
    given, is called after each job is sent (tests use it to kill a worker mid-generation)."""

    def __init__(
        self,
        address: str | None = None,
        num_cpus: int | None = None,
        *,
        actors: int | None = None,
        max_retries: int = 3,
        on_dispatch=None,
    ):
        try:
            import ray
        except ImportError:
            raise ValueError("Ray is not installed: pip install 'ray>=2.9' (or the project's [ray] extra)") from None
        if actors is not None and actors < 1:
            raise ValueError(f"actors must be a positive integer, got {actors!r}")
        if max_retries < 0:
            raise ValueError(f"max_retries must be >= 0, got {max_retries!r}")
        self._ray = ray
        self._owns_ray = not ray.is_initialized()
        if self._owns_ray:
            kwargs = {"address": address} if address else {"num_cpus": num_cpus, "include_dashboard": False}
            ray.init(ignore_reinit_error=True, log_to_driver=False, **kwargs)
        # max_restarts=0: a dead actor is replaced here, where its lost job is known
        self._actor_class = ray.remote(num_cpus=1, max_restarts=0)(_FitnessActor)
        count = actors or max(1, int(ray.cluster_resources().get("CPU", 1)))
        self.actors = [self._actor_class.remote() for _ in range(count)]
        self.max_retries = max_retries
        self.replaced = 0
        self._on_dispatch = on_dispatch

    def map(self, jobs):
        from ray.exceptions import RayActorError

        ray = self._ray
        results = [None] * len(jobs)
        lost = [0] * len(jobs)
        queue = list(range(len(jobs)))
        idle = list(self.actors)
        in_flight = {}  # object ref -> (job index, actor)
        while queue or in_flight:
            while queue and idle:
                i, actor = queue.pop(0), idle.pop(0)
                in_flight[actor.evaluate.remote(jobs[i])] = (i, actor)
                if self._on_dispatch is not None:
                    self._on_dispatch(self, i, actor)
            (ref,), _ = ray.wait(list(in_flight), num_returns=1)
            i, actor = in_flight.pop(ref)
            try:
                results[i] = ray.get(ref)
                idle.append(actor)
            except RayActorError as e:
                lost[i] += 1
                if lost[i] > self.max_retries:
                    raise RuntimeError(f"PGPE job {i} lost {lost[i]} Ray workers (the last: {e}); giving up") from None
                queue.insert(0, i)  # run it again, first
                idle.append(self._replace(actor))
        return results

    def _replace(self, dead):
        fresh = self._actor_class.remote()
        self.actors[self.actors.index(dead)] = fresh
        self.replaced += 1
        return fresh

    def close(self):
        for actor in self.actors:
            try:
                self._ray.kill(actor)
            except Exception:  # already gone: nothing to release
                pass
        self.actors = []
        if self._owns_ray:
            self._ray.shutdown()


# ---------------------------------------------------------------- the optimiser


def pgpe_step(mu, sigma, eps, r_plus, r_minus, baseline, config: PgpeConfig):
    """One PGPE update (symmetric sampling, adaptive sigma); returns (mu, sigma). ``baseline`` is
    mu's own fitness on the generation's episodes. A generation whose samples all score the same
    (a rule parameter that acts on a few starts, none of them in it) carries no gradient: mu and
    sigma stay as they are (the spread normalisation would otherwise divide by zero)."""
    r_all = np.concatenate([r_plus, r_minus])
    scale = float(r_all.max() - r_all.min())
    if scale <= 0.0:
        return mu, sigma
    r_t = (r_plus - r_minus) / 2.0 / scale
    r_s = ((r_plus + r_minus) / 2.0 - baseline) / scale
    mu = mu + config.lr_mu * (eps * r_t[:, None]).sum(0) / len(eps)
    grad_sigma = (((eps**2 - sigma**2) / sigma) * r_s[:, None]).sum(0) / len(eps)
    sigma = np.clip(sigma + config.lr_sigma * grad_sigma, config.sigma_min, config.sigma_max)
    return mu, sigma


def TrainPgpe(config: PgpeConfig, run_dir: Path, backend=None, show_progress: bool = True) -> dict:
    run_dir = Path(run_dir)
    run_dir.mkdir(parents=True, exist_ok=True)
    (run_dir / "config.yaml").write_text(yaml.safe_dump(dataclasses.asdict(config), sort_keys=False))
    extra = tunable_parameters(config.skill, config.parameters, config.start)
    defaults = {name: getattr(SKILL_CONFIGS[config.skill](), name) for name in extra}
    theta_default = np.asarray(DEFAULTS[config.skill], float)
    names = ([f"theta{i}" for i in range(4)] if config.tune_theta else []) + list(extra)
    base = np.concatenate([theta_default if config.tune_theta else [], list(extra.values())])
    split = 4 if config.tune_theta else 0  # the search vector: [theta (if tuned), parameters]
    d = len(base)
    mu = np.ones(d)
    sigma = np.full(d, config.sigma_init)
    backend = backend or LocalBackend(1)
    rows = []
    steps_total = evaluations = 0
    start = time.time()

    def values(relative):  # the config values of a search point
        return np.maximum(relative, MIN_RELATIVE) * base

    def theta_of(value):
        return value[:split] if config.tune_theta else theta_default

    def job(relative, episode_seed):
        value = values(relative)
        return (
            config.skill,
            config.robot,
            config.noise,
            tuple(theta_of(value).tolist()),
            dict(zip(extra, value[split:].tolist())),
            episode_seed,
            config.episodes,
            config.horizon,
        )

    def default_job(episode_seed):  # the skill config's own defaults (a start does not move them)
        return (
            config.skill,
            config.robot,
            config.noise,
            tuple(theta_default.tolist()),
            {},
            episode_seed,
            config.episodes,
            config.horizon,
        )

    with (run_dir / "progress.csv").open("w", newline="") as f:
        writer = csv.writer(f)
        writer.writerow(
            [
                "generation",
                "fitness_mu",
                "fitness_mean",
                "fitness_best",
                "fitness_default",
                "evaluations",
                "env_steps",
                "env_steps_per_s",
                "wall_s",
            ]
            + names
            + [f"sigma_{n}" for n in names]
        )
        for g in range(config.generations):
            t0 = time.time()
            rng = np.random.default_rng([config.seed, g])
            eps = rng.normal(size=(config.pairs, d)) * sigma
            episode_seed = config.seed * 1000 + g
            thetas = [mu] + [mu + e for e in eps] + [mu - e for e in eps]
            extra_jobs = [default_job(episode_seed)] if config.track_default else []
            results = backend.map([job(t, episode_seed) for t in thetas] + extra_jobs)
            steps = int(sum(r[1] for r in results))
            steps_total += steps
            evaluations += len(results)
            f_default = results[-1][0] if config.track_default else float("nan")
            fitness = np.array([r[0] for r in results[: len(thetas)]])
            f_mu, r_plus, r_minus = fitness[0], fitness[1 : 1 + config.pairs], fitness[1 + config.pairs :]
            # the row records the mu that was evaluated (fitness_mu); the update follows
            row = (
                [
                    g,
                    f_mu,
                    float(np.mean(fitness[1:])),
                    float(fitness.max()),
                    f_default,
                    len(results),
                    steps,
                    steps / max(time.time() - t0, 1e-9),
                    time.time() - start,
                ]
                + list(values(mu))
                + list(sigma)
            )
            # sigma's baseline is mu on the same episodes: a running mean over generations would
            # mix in how hard each generation's new episodes are
            mu, sigma = pgpe_step(mu, sigma, eps, r_plus, r_minus, f_mu, config)
            writer.writerow(row)
            f.flush()
            rows.append(row)
            if show_progress and sys.stderr.isatty():
                sys.stderr.write(
                    f"\rpgpe {config.skill} generation {g + 1}/{config.generations} fitness(mu) {f_mu:.2f} "
                    f"mean {np.mean(fitness[1:]):.2f} default {f_default:.2f}"
                )
                sys.stderr.flush()
    if show_progress and sys.stderr.isatty():
        sys.stderr.write("\n")
    backend.close()
    value = values(mu)
    wall = time.time() - start
    result = {
        "skill": config.skill,
        "robot": config.robot,
        "theta": theta_of(value).tolist(),
        "parameters": dict(zip(extra, value[split:].tolist())),
        "theta_default": theta_default.tolist(),
        "parameters_default": defaults,
        "parameters_start": extra,
        "tune_theta": config.tune_theta,
        "sigma": dict(zip(names, sigma.tolist())),
        "generations": config.generations,
        "evaluations": evaluations,
        "episodes": evaluations * config.episodes,
        "env_steps": steps_total,
        "env_steps_per_s": steps_total / max(wall, 1e-9),
        "wall_time_s": wall,
        "fitness_mu_first": rows[0][1],
        "fitness_mu_last": rows[-1][1],
    }
    (run_dir / "theta.json").write_text(json.dumps(result, indent=1) + "\n")
    (run_dir / "summary.json").write_text(json.dumps(result, indent=1) + "\n")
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

    def column(key):
        return [float(r.get(key) or "nan") for r in rows]

    # Each generation plays new episodes, so the fitness itself mostly shows how hard they were;
    # the lower panel shows mu against the default on the same episodes.
    fig, (ax, gap) = plt.subplots(2, 1, figsize=(6, 5.5), sharex=True, gridspec_kw={"height_ratios": [3, 2]})
    for key, label in (
        ("fitness_mu", "fitness of mu"),
        ("fitness_mean", "population mean"),
        ("fitness_best", "best"),
        ("fitness_default", "default, same episodes"),
    ):
        values = column(key)
        if not all(math.isnan(v) for v in values):
            ax.plot(g, values, label=label, linestyle="--" if key == "fitness_default" else "-")
    ax.set_ylabel("fitness")
    ax.legend()
    difference = [m - d for m, d in zip(column("fitness_mu"), column("fitness_default"))]
    gap.axhline(0.0, color="grey", linewidth=0.8)
    if not all(math.isnan(v) for v in difference):
        gap.bar(g, difference, color="tab:blue")
    gap.set_ylabel("mu - default")
    gap.set_xlabel("generation")
    fig.tight_layout()
    out = Path(out) if out else run_dir / "learning_curve.png"
    fig.savefig(out, dpi=110)
    plt.close(fig)
    return out
