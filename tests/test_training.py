"""Gym envs over the diagram, the curriculum, SAC (smoke, checkpoint and resume), PGPE."""

import dataclasses
import json
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

import airhockey.training  # noqa: F401  (registers the envs)
from airhockey.training.curriculum import CurriculumConfig, level_at, level_start
from airhockey.training.envs import AirHockeySkillEnv, EnvConfig, hit_triangle_reward

ENVS = ["AirHockeyDefend-v0", "AirHockeyCounterAttack-v0", "AirHockeyHome-v0", "AirHockeyHit-v0", "AirHockeyPrepare-v0"]


@pytest.mark.slow
@pytest.mark.parametrize("name", ENVS)
def test_envs_pass_the_gymnasium_and_sb3_checkers(name):
    from gymnasium.utils.env_checker import check_env
    from stable_baselines3.common.env_checker import check_env as sb3_check_env

    env = gym.make(name, robot="iiwa")
    check_env(env.unwrapped, skip_render_check=True)
    sb3_check_env(env.unwrapped)
    obs, info = env.reset(seed=0)
    assert env.observation_space.contains(obs)
    assert set(info) >= {"success", "violations", "curriculum_level"}


def test_reset_is_reproducible_and_cheap():
    env = AirHockeySkillEnv(EnvConfig(task="defend"))
    actions = [env.action_space.sample() for _ in range(20)]

    def rollout(seed):
        obs, _ = env.reset(seed=seed)
        out = [obs]
        for a in actions:
            obs, *_ = env.step(a)
            out.append(obs)
        return np.array(out)

    first = rollout(5)
    assert np.array_equal(first, rollout(5))
    assert not np.array_equal(first, rollout(6))


def test_a_goal_against_terminates_with_the_penalty():
    env = AirHockeySkillEnv(EnvConfig(task="defend", noise=False))
    env.reset(seed=0)
    # A puck straight into our goal, far from the mallet's reach along y = 0.1 ... move the arm away.
    env._world.SetPuckState(env._sim.context, [-0.6, 0.0, 0, -3.0, 0.0, 0])
    total, terminated = 0.0, False
    for _ in range(30):
        _, r, terminated, truncated, info = env.step(np.zeros(7))
        total += r
        if terminated or truncated:
            break
    status = env._world.referee_status(env._sim.context)
    if status["goals_away"] > 0:
        assert terminated and total <= -100 + 1e-9 + 10.0 and not info["success"]


def test_curriculum_schedule_has_the_seed_shape_at_any_length():
    for total in (8000, 80):
        c = CurriculumConfig(total_epochs=total)
        f = lambda frac: level_at(c, frac * total)
        assert f(0.0) == 0.0 and f(0.3) == 0.0
        assert f(3500 / 8000) == pytest.approx(0.5)
        assert f(5000 / 8000) == 1.0
        assert f(6500 / 8000) == pytest.approx(1.5)
        assert f(1.0) == 2.0
    rng = np.random.default_rng(0)
    easy = np.array([level_start(CurriculumConfig(), 0.0, rng) for _ in range(200)])
    hard = np.array([level_start(CurriculumConfig(), 2.0, rng) for _ in range(200)])
    assert easy[:, 0].min() >= 0.7 and np.hypot(easy[:, 3], easy[:, 4]).max() <= 3.0
    assert hard[:, 0].min() < 0.7 and np.hypot(hard[:, 3], hard[:, 4]).max() > 3.0
    with pytest.raises(ValueError):
        CurriculumConfig(total_epochs=0)


def test_hit_triangle_reward():
    puck = np.array([1.2, 0.0])
    assert hit_triangle_reward(puck, np.array([1.0, 0.0]), 10.0) == pytest.approx(11.0)
    assert hit_triangle_reward(puck, np.array([0.0, 1.0]), 10.0) < 0


def test_a_residual_env_sends_the_fallback_plus_the_scaled_action():
    """EnvConfig.residual: a zero action reproduces the rule-based fallback's episode exactly, and
    the action moves the command by residual times itself."""
    from airhockey.systems.policy_skill import residual_action

    env = AirHockeySkillEnv(EnvConfig(task="home", residual=0.3, horizon=40))
    env.reset(seed=3)
    sent = []
    original = env._map_action
    env._map_action = lambda a: sent.append((a, original(a))) or sent[-1][1]
    for _ in range(40):
        *_, truncated, info = env.step(np.zeros(7))
    assert truncated
    zero_sent = [value for _, value in sent]
    assert max(np.max(np.abs(v)) for v in zero_sent) > 0.05  # the fallback drives the arm
    # The same episode with a fixed action: the first command differs by exactly 0.3 * action.
    sent.clear()
    env.reset(seed=3)
    a = np.full(7, 0.5)
    env.step(a)
    assert np.allclose(sent[0][1], residual_action(zero_sent[0], a, 0.3))
    with pytest.raises(ValueError, match="joint-acceleration task"):
        EnvConfig(task="hit", residual=0.3)
    with pytest.raises(ValueError, match="residual must be"):
        EnvConfig(task="home", residual=-0.1)


def test_the_effort_term_charges_each_step_the_mean_square_of_the_agents_action():
    """RewardConfig.effort: the same episode with and without the term differs in reward by
    exactly effort * mean(a^2) on every step (the term moves nothing in the world), for the
    learned part of a residual env; a negative weight is rejected."""
    from airhockey.training.envs import RewardConfig

    rng = np.random.default_rng(4)
    actions = [rng.uniform(-1.0, 1.0, 7) for _ in range(12)]
    actions[3] = np.full(7, 3.0)  # outside the box: charged as clipped, like the action it sends
    runs = []
    for effort in (0.0, 2.0):
        env = AirHockeySkillEnv(EnvConfig(task="home", residual=0.3, horizon=12, rewards=RewardConfig(effort=effort)))
        env.reset(seed=5)
        runs.append([env.step(a)[1] for a in actions])
    charged = [2.0 * np.mean(np.clip(a, -1.0, 1.0) ** 2) for a in actions]
    assert np.allclose(np.subtract(runs[0], runs[1]), charged)
    assert min(charged) > 0.0
    with pytest.raises(ValueError, match="effort must be"):
        RewardConfig(effort=-1.0)


def test_a_fading_residual_env_scales_the_action_by_the_distance_from_home():
    """EnvConfig.residual_fade: the action's part is residual * min(1, max|q - q_home| / fade),
    with q the agent's joint state, as the skill does."""
    from airhockey.systems.policy_skill import residual_action, residual_fade

    env = AirHockeySkillEnv(EnvConfig(task="home", residual=0.3, residual_fade=3.0, horizon=10))
    env.reset(seed=3)
    q = env._raw_port.Eval(env._sim.context)[4:11]
    factor = residual_fade(q, env._q_home, 3.0)
    assert 0.0 < factor < 1.0  # the start lies inside the fade
    sent = []
    original = env._map_action
    env._map_action = lambda a: sent.append(original(a)) or sent[-1]
    env.step(np.zeros(7))
    env.reset(seed=3)
    env.step(np.full(7, 0.5))
    assert np.allclose(sent[1], residual_action(sent[0], np.full(7, 0.5), 0.3 * factor))
    with pytest.raises(ValueError, match="residual_fade must be"):
        EnvConfig(task="home", residual=0.3, residual_fade=float("nan"))


def test_the_home_env_puts_the_puck_anywhere_unless_asked_not_to():
    """EnvConfig.home_random_puck (default): seeded puck starts over both halves, clear of the
    centre line, at most 0.5 m/s; off, the puck waits on the opponent's half (the SPEC task)."""
    env = AirHockeySkillEnv(EnvConfig(task="home", horizon=5))
    starts = []
    for seed in range(12):
        env.reset(seed=seed)
        starts.append(env._world.puck_state(env._sim.context).copy())
    starts = np.array(starts)
    assert np.all(np.abs(starts[:, 0]) >= 0.2) and np.all(np.abs(starts[:, 0]) <= 0.9)
    assert np.any(starts[:, 0] < 0) and np.any(starts[:, 0] > 0)
    assert np.all(np.hypot(starts[:, 3], starts[:, 4]) <= 0.5 + 1e-9)
    env.reset(seed=4)
    assert np.allclose(env._world.puck_state(env._sim.context), starts[4])  # seeded
    waiting = AirHockeySkillEnv(EnvConfig(task="home", horizon=5, home_random_puck=False))
    waiting.reset(seed=4)
    assert np.allclose(waiting._world.puck_state(waiting._sim.context)[[0, 1, 3, 4]], [0.6, 0.0, 0.0, 0.0])


def test_bad_env_config_is_rejected():
    with pytest.raises(ValueError, match="unknown task"):
        EnvConfig(task="juggle")
    with pytest.raises(ValueError, match="curriculum_level"):
        EnvConfig(curriculum_level=3.0)
    env = AirHockeySkillEnv(EnvConfig(task="hit"))
    env.reset(seed=0)
    with pytest.raises(ValueError, match="shape"):
        env.step(np.zeros(7))


@pytest.mark.slow
def test_sac_smoke_checkpoint_and_resume(tmp_path):
    from airhockey.training.sac import PlotRun, SacConfig, TrainSac, load_checkpoint, next_update_checksum

    config = SacConfig.smoke("defend")
    summary = TrainSac(config, tmp_path / "run", show_progress=False)
    assert summary["env_steps"] == config.total_steps
    for name in ("checkpoint.zip", "replay_buffer.pkl", "progress.csv", "config.yaml", "policy.pt"):
        assert (tmp_path / "run" / name).is_file(), name
    # A resume from the checkpoint reproduces the update the uninterrupted model made next.
    expected = json.loads((tmp_path / "run" / "next_update.json").read_text())["checksum"]
    model, trainer = load_checkpoint(tmp_path / "run")
    assert model.replay_buffer.size() == config.total_steps
    assert next_update_checksum(model) == expected
    # ... and continuing the run adds the remaining steps.
    longer = dataclasses.replace(config, total_steps=config.total_steps + 100)
    resumed = TrainSac(longer, tmp_path / "run", resume=True, show_progress=False)
    assert resumed["env_steps"] == longer.total_steps
    assert PlotRun(tmp_path / "run").stat().st_size > 1000
    from airhockey.systems.policy_network import PolicyNetwork

    policy = PolicyNetwork.load(tmp_path / "run" / "policy.pt")
    assert policy.obs_dim == 23 and policy.act_dim == 7
    assert policy.config["residual"] == 0.0  # a full-action policy
    # Every checkpoint's actor is kept apart (smoke: every 200 steps, then the resumed run's 400).
    kept = sorted(p.name for p in (tmp_path / "run" / "checkpoints").iterdir())
    assert kept == ["policy_200.pt", "policy_400.pt"], kept
    assert PolicyNetwork.load(tmp_path / "run" / "checkpoints" / "policy_400.pt").config["total_steps"] == 400
    # Shipping: the policy goes where the skills look for it, with its record; a run folder
    # without its record is refused.
    from airhockey.training.artifacts import ShipRun

    (tmp_path / "run" / "summary.json").write_text(json.dumps(resumed))
    target = ShipRun(tmp_path / "run", {"success_rate": 0.5}, destination_root=tmp_path / "models")
    assert target == tmp_path / "models" / "policies" / "iiwa" / "defend.pt"
    assert PolicyNetwork.load(target).obs_dim == 23
    for name in ("config.yaml", "progress.csv", "learning_curve.png", "summary.json", "evaluation.json"):
        assert (target.parent / "defend_training" / name).is_file(), name
    (tmp_path / "run" / "learning_curve.png").unlink()
    with pytest.raises(ValueError, match="learning_curve.png"):
        ShipRun(tmp_path / "run", destination_root=tmp_path / "models")


def test_zero_mean_start_makes_a_residual_policy_start_as_the_fallback():
    import gymnasium as gym
    from stable_baselines3 import SAC

    from airhockey.training.sac import start_from_zero_mean

    model = SAC("MlpPolicy", gym.make("Pendulum-v1"), device="cpu", seed=0)
    start_from_zero_mean(model, -2.0)
    for obs in np.random.default_rng(0).uniform(-1, 1, (5, 3)).astype(np.float32):
        assert model.predict(obs, deterministic=True)[0] == pytest.approx([0.0])
    samples = np.array([model.predict(np.ones(3, np.float32), deterministic=False)[0] for _ in range(400)])
    assert 0.5 * np.exp(-2.0) < np.std(samples) / 2.0 < 2 * np.exp(-2.0)  # Pendulum's box is [-2, 2]


def test_sac_config_yaml_rejects_unknown_keys(tmp_path):
    from airhockey.training.sac import SacConfig

    path = tmp_path / "c.yaml"
    path.write_text("env: {task: defend}\nlearnig_rate: 0.1\n")
    with pytest.raises(ValueError, match="learnig_rate"):
        SacConfig.from_yaml(path)
    with pytest.raises(ValueError, match="SAC task"):
        SacConfig(env=EnvConfig(task="hit"))
    for text, name in (
        ("curriculum_levels: {hard: {sped: [1.0, 5.0]}}", "sped"),
        ("curriculum_levels: {medium: {}}", "medium"),
        ("env: {task: defend, rewards: {succes_bonus: 1.0}}", "succes_bonus"),
        ("env: {task: defend, horizn: 100}", "horizn"),
        ("env: {curriculum_level: 1.0}", "env.curriculum_level is set by curriculum_epochs"),
        ("env: {curriculum: {total_epochs: 3}}", "env.curriculum is set by curriculum_epochs"),
        ("env: {curriculum: {first_switch: [0.1, 0.2]}}", "first_switch: a tuple field"),
        ("seed: 1\nenv: {seed: 2}", "env fields: give them under env, once"),
    ):
        path.write_text(f"{text}\n")
        with pytest.raises(ValueError, match=name):
            SacConfig.from_yaml(path)


@pytest.mark.parametrize(
    "text",
    [
        "total_steps: many",
        "total_steps: 1.5",
        "ent_coef: auto_0.2x",
        "hidden: [wide]",
        "hidden: wide",
        "curriculum_levels: {hard: {speed: fast}}",
        "seed: many",  # an env field given flat, as older records do
    ],
)
def test_sac_config_yaml_rejects_bad_types(tmp_path, text):
    from airhockey.training.sac import SacConfig

    path = tmp_path / "c.yaml"
    path.write_text(f"env: {{task: defend}}\n{text}\n")
    with pytest.raises(ValueError, match=str(path)):
        SacConfig.from_yaml(path)


def test_sac_config_yaml_is_typed_and_reads_older_records(tmp_path):
    from airhockey.training.envs import RewardConfig
    from airhockey.training.sac import SacConfig

    path = tmp_path / "c.yaml"
    path.write_text("env: {task: home, rewards: {effort: 2}}\nent_coef: 0.05\nhidden: [16, 16]\n")
    config = SacConfig.from_yaml(path)
    assert config.ent_coef == 0.05 and config.sb3_ent_coef() == 0.05 and config.hidden == [16, 16]
    assert config.env.rewards == RewardConfig(effort=2.0) and config.env_config().task == "home"
    for text in ("env: {noise: [true]}", "env: {rewards: {effort: lots}}"):
        path.write_text(text + "\n")
        with pytest.raises(ValueError, match=str(path)):
            SacConfig.from_yaml(path)
    # Records written before ``env:`` give the env's fields at the top level.
    path.write_text("task: home\nrewards: {effort: 2}\nseed: 3\nhidden: [16, 16]\n")
    assert SacConfig.from_yaml(path) == dataclasses.replace(
        config, env=EnvConfig(task="home", rewards=RewardConfig(effort=2.0), seed=3), ent_coef=None
    )
    assert SacConfig().sb3_ent_coef() == "auto"
    assert SacConfig(ent_coef_init=0.1).sb3_ent_coef() == "auto_0.1"
    # Run records written before the typed schema spell the learned coefficient as SB3 does.
    for old, init in (("auto", 1.0), ("auto_0.1", 0.1)):
        path.write_text(f"env: {{task: defend}}\nent_coef: {old}\n")
        config = SacConfig.from_yaml(path)
        assert config.ent_coef is None and config.ent_coef_init == init and config.sb3_ent_coef() == old
    # What a run writes (config.yaml in its folder) loads back to the same config.
    import yaml

    config = SacConfig.from_yaml(Path(__file__).parents[1] / "training/configs/sac_defend_iiwa.yaml")
    path.write_text(config.to_yaml())
    assert SacConfig.from_yaml(path) == config
    assert yaml.safe_load(config.to_yaml())["env"]["hand_over"] is True


@pytest.mark.parametrize(
    "text,match",
    [
        ("skill: hit\npairz: 2\n", "pairz"),
        ("skill: hit\npairs: two\n", "two"),
        ("skill: hit\nparameters: strike_run\n", "parameters"),
        ("skill: hit\nstart: {strike_run: far}\n", "far"),
    ],
)
def test_pgpe_config_yaml_rejects_unknown_keys_and_bad_types(tmp_path, text, match):
    from airhockey.training.pgpe import PgpeConfig

    path = tmp_path / "c.yaml"
    path.write_text(text)
    with pytest.raises(ValueError, match=match):
        PgpeConfig.from_yaml(path)


def test_curriculum_level_overrides_reach_the_env_starts(tmp_path):
    from airhockey.training.sac import SacConfig

    path = tmp_path / "c.yaml"
    path.write_text("env: {task: defend}\ncurriculum_levels: {hard: {speed: [1.0, 1.5]}}\n")
    curriculum = SacConfig.from_yaml(path).env_config().curriculum
    assert curriculum.hard.speed == (1.0, 1.5) and curriculum.easy == CurriculumConfig().easy
    rng = np.random.default_rng(0)
    speeds = [np.hypot(*level_start(curriculum, 2.0, rng)[3:5]) for _ in range(200)]
    assert 1.0 <= min(speeds) and max(speeds) <= 1.5


def test_pgpe_step_moves_mu_toward_the_better_side_and_adapts_sigma():
    from airhockey.training.pgpe import PgpeConfig, pgpe_step

    config = PgpeConfig(lr_mu=0.5, lr_sigma=0.5)
    mu, sigma = np.ones(4), np.full(4, 0.3)
    eps = np.array([[0.3, 0.0, 0.0, 0.0], [0.0, -0.3, 0.0, 0.0]])
    # f = theta0 - theta1: + along axis 0 and - along axis 1 are better
    r_plus = np.array([1.3, 1.3]) - 1.0
    r_minus = np.array([0.7, 0.7]) - 1.0
    new_mu, new_sigma = pgpe_step(mu, sigma, eps, r_plus, r_minus, baseline=0.0, config=config)
    assert new_mu[0] > 1.0 and new_mu[1] < 1.0 and new_mu[2] == new_mu[3] == 1.0
    assert np.all(new_sigma >= config.sigma_min) and np.all(new_sigma <= config.sigma_max)
    # samples that all score the same carry no information: nothing moves (sigma used to be
    # thrown to its clips, the spread normalisation dividing by 1e-8)
    same = np.zeros(2)
    still_mu, still_sigma = pgpe_step(mu, sigma, eps, same, same, baseline=-0.5, config=config)
    assert np.array_equal(still_mu, mu) and np.array_equal(still_sigma, sigma)
    # perturbations that score worse than mu on the same episodes shrink sigma along them
    _, shrunk = pgpe_step(
        mu, sigma, 2.0 * eps, np.array([-1.0, -1.0]), np.array([-0.9, -0.9]), baseline=0.0, config=config
    )
    assert shrunk[0] < sigma[0] and shrunk[1] < sigma[1]
    with pytest.raises(ValueError, match="PGPE skill"):
        PgpeConfig(skill="defend")


@pytest.mark.slow
def test_the_hit_fitness_counts_a_goal_scored_after_the_shot_reading():
    # A resting puck on the goal line is struck straight in; the goal comes over a second after
    # the contact, well after the 0.3 s triangle reading, and must still give the goal's 100.
    from airhockey.diagrams.harness.task_episodes import TaskEpisodes, TaskStart
    from airhockey.training.pgpe import _rig, episode_fitness

    class StraightShot(TaskEpisodes):
        def start(self, episode):
            return TaskStart(np.array([-0.35, 0.0, 0.0, 0.0, 0.0, 0.0]))

    rig = _rig("hit", "iiwa", False)
    assert episode_fitness("hit", rig, StraightShot("hit", "iiwa", 0), 0, 500, 0)[0] == 100.0
    assert episode_fitness("hit", rig, StraightShot("hit", "iiwa", 0), 0, 20, 0) == (-1.0, 20)  # no contact yet


@pytest.mark.slow
def test_the_pgpe_fitness_scores_the_harness_episodes():
    # PGPE tunes what `airhockey evaluate --no-opponent` measures (its rig is the single-robot
    # world): the same starts, world seeds and agent, so a goal in the fitness is a success in the
    # harness, episode by episode.
    from airhockey.diagrams.harness.evaluation import Evaluate
    from airhockey.diagrams.harness.task_episodes import TaskEpisodes
    from airhockey.diagrams.skills import apply_shipped_tuning
    from airhockey.systems.hit_skill import HitConfig
    from airhockey.systems.skill import Skill
    from airhockey.training.pgpe import _rig, episode_fitness

    harness = Evaluate("hit", episodes=4, seed=3, show_progress=False, opponent=False)
    rig = _rig("hit", "iiwa", True)
    # the config the harness's agent runs: the skill's defaults with the shipped tuning, if any
    rig.skill.config = apply_shipped_tuning(HitConfig(), "iiwa", Skill.HIT)
    gen = TaskEpisodes("hit", "iiwa", 3)
    goals = [k for k in range(4) if episode_fitness("hit", rig, gen, k, 500, 3)[0] == 100.0]
    assert goals == harness["successes"] and 0 < len(goals)


def test_pgpe_parameters_are_checked_and_an_invalid_sample_scores_the_floor():
    from airhockey.training.pgpe import DEFAULTS, PgpeConfig, evaluate_theta, tunable_parameters

    assert tunable_parameters("hit", ["strike_speed", "strike_lead"]) == {"strike_speed": 1.3, "strike_lead": 0.2}
    for names, message in (
        (["strike_sped"], "not a tunable field of HitConfig"),
        (["theta"], "not a tunable"),
        (["min_adjust_steps"], "not a finite non-zero float"),
        (["strike_lead", "strike_lead"], "listed twice"),
    ):
        with pytest.raises(ValueError, match=message):
            PgpeConfig(parameters=names)
    with pytest.raises(ValueError, match="not a tunable field of PrepareConfig"):
        PgpeConfig(skill="prepare", parameters=["strike_speed"])
    # a strike lead past the first meeting time is rejected by HitConfig: the floor, no episode run
    assert evaluate_theta(("hit", "iiwa", False, DEFAULTS["hit"], {"strike_lead": 0.5}, 0, 3, 500)) == (-1.0, 0)


def test_pgpe_can_keep_theta_at_its_default_and_search_named_parameters_only(tmp_path):
    from airhockey.training.pgpe import DEFAULTS, PgpeConfig, TrainPgpe

    with pytest.raises(ValueError, match="nothing to search"):
        PgpeConfig(tune_theta=False)
    config = dataclasses.replace(PgpeConfig.smoke("hit"), tune_theta=False, parameters=["wall_wait_y"], horizon=40)
    result = TrainPgpe(config, tmp_path / "run", show_progress=False)
    assert result["theta"] == list(DEFAULTS["hit"]) and result["tune_theta"] is False
    assert set(result["parameters"]) == {"wall_wait_y"} and result["parameters_default"] == {"wall_wait_y": 0.5}
    header = (tmp_path / "run" / "progress.csv").read_text().splitlines()[0].split(",")
    assert "wall_wait_y" in header and "sigma_wall_wait_y" in header and "theta0" not in header


@pytest.mark.slow
def test_pgpe_can_start_a_parameter_off_its_default_and_still_tracks_the_default(tmp_path):
    """A rule that is off by default (its field None) is searched from ``start``; the tracked
    default is the skill config's own, so the default's fitness is the one the default config
    scores on the same episodes."""
    import csv

    from airhockey.training.pgpe import DEFAULTS, PgpeConfig, TrainPgpe, evaluate_theta

    with pytest.raises(ValueError, match="give a start"):
        PgpeConfig(skill="prepare", parameters=["end_touch_gap"], tune_theta=False)
    with pytest.raises(ValueError, match="not among the parameters"):
        PgpeConfig(
            skill="prepare",
            parameters=["end_touch_gap"],
            start={"end_touch_gap": 0.03, "tilt_deg": 5.0},
            tune_theta=False,
        )
    with pytest.raises(ValueError, match="its start 0.0"):
        PgpeConfig(skill="prepare", parameters=["end_touch_gap"], start={"end_touch_gap": 0.0}, tune_theta=False)
    config = dataclasses.replace(
        PgpeConfig.smoke("prepare"),
        parameters=["end_touch_gap"],
        start={"end_touch_gap": 0.03},
        tune_theta=False,
        horizon=40,
    )
    result = TrainPgpe(config, tmp_path / "run", show_progress=False)
    assert result["parameters_default"] == {"end_touch_gap": None}
    assert result["parameters_start"] == {"end_touch_gap": 0.03}
    row = next(csv.DictReader((tmp_path / "run" / "progress.csv").open()))
    assert float(row["end_touch_gap"]) == 0.03  # generation 0 evaluates the start
    default = evaluate_theta(("prepare", "iiwa", True, DEFAULTS["prepare"], {}, config.seed * 1000, 1, 40))
    assert float(row["fitness_default"]) == pytest.approx(default[0])


@pytest.mark.slow
def test_pgpe_generation_on_local_ray_matches_the_process_pool(tmp_path):
    from airhockey.training.pgpe import LocalBackend, PgpeConfig, RayBackend, TrainPgpe

    config = dataclasses.replace(PgpeConfig.smoke("hit"), pairs=2, episodes=1, horizon=40)
    local = TrainPgpe(config, tmp_path / "local", backend=LocalBackend(1), show_progress=False)
    ray_result = TrainPgpe(config, tmp_path / "ray", backend=RayBackend(num_cpus=2), show_progress=False)
    assert ray_result["theta"] == local["theta"]  # the seed fixes the generation
    assert (tmp_path / "ray" / "progress.csv").read_text().splitlines()[1].split(",")[1:4] == (
        tmp_path / "local" / "progress.csv"
    ).read_text().splitlines()[1].split(",")[1:4]


@pytest.mark.slow
@pytest.mark.parametrize("argv", [["train", "sac", "--smoke"], ["train", "pgpe", "--smoke"]])
def test_training_entry_points_run_in_smoke_mode(tmp_path, argv):
    import subprocess
    import sys

    run_dir = tmp_path / "run"
    result = subprocess.run(
        [sys.executable, "-m", "airhockey.diagrams.cli", *argv, "--run-dir", str(run_dir)],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert result.returncode == 0, result.stderr[-2000:]
    assert (run_dir / "learning_curve.png").is_file() and (run_dir / "config.yaml").is_file()
    plot = subprocess.run(
        [sys.executable, "-m", "airhockey.diagrams.cli", "plot", str(run_dir)], capture_output=True, text=True
    )
    assert plot.returncode == 0 and "wrote" in plot.stdout
    if argv[1] == "pgpe":  # a finished PGPE run ships as it is: theta.json with its record
        from airhockey.training.artifacts import ShipRun

        target = ShipRun(run_dir, destination_root=tmp_path / "models")
        assert target == tmp_path / "models" / "theta" / "iiwa" / "hit.json"
        assert (target.parent / "hit_training" / "summary.json").is_file()


@pytest.mark.slow
def test_harvested_configurations_feed_the_home_task(tmp_path):
    from airhockey.diagrams.harness.harvest import HarvestConfigurations, LoadHarvest, WriteHarvest
    from airhockey.diagrams.harness.task_episodes import TaskEpisodes

    data = HarvestConfigurations(episodes=1, steps=40, every=20, show_progress=False)
    assert data["q"].shape == (8, 7) and set(data["task"]) == {0, 1, 2, 3}
    path = WriteHarvest(data, tmp_path / "starts.npz")
    q, v = LoadHarvest(path)
    start = TaskEpisodes("home", home_starts=path).start(3)
    assert any(np.array_equal(start.q, row) for row in q)
    env = AirHockeySkillEnv(EnvConfig(task="home", home_starts=str(path)))
    env.reset(seed=0)
    with pytest.raises(ValueError, match="no harvested"):
        LoadHarvest(tmp_path / "missing.npz")


def test_the_time_limit_truncates_and_a_real_end_terminates():
    env = AirHockeySkillEnv(EnvConfig(task="defend", noise=False, horizon=5))
    env.reset(seed=0)
    flags = [env.step(np.zeros(7))[2:4] for _ in range(5)]
    assert flags[-1] == (False, True) and all(f == (False, False) for f in flags[:-1])
    env = AirHockeySkillEnv(EnvConfig(task="defend", noise=False, horizon=50))
    env.reset(seed=0)
    env._world.SetPuckState(env._sim.context, [-0.5, 0.2, 0, 0, 0, 0])  # a puck at rest on our half
    _, _, terminated, truncated, info = env.step(np.zeros(7))
    assert terminated and not truncated and info["success"]


def test_an_exported_residual_policy_names_the_fallback_it_was_trained_on():
    import dataclasses as dc

    from airhockey.systems.defend_skill import DefendConfig
    from airhockey.training.sac import SacConfig, policy_file_config

    residual = dc.replace(SacConfig.smoke("defend").env_config(), residual=0.3)
    config = policy_file_config(residual, 1000)
    assert config["residual"] == 0.3 and config["total_steps"] == 1000
    assert config["intercept"] == dc.asdict(DefendConfig().intercept)
    assert "intercept" not in policy_file_config(SacConfig.smoke("defend").env_config(), 1000)


def test_a_hand_over_env_ends_the_skills_episode_where_its_done_rule_fires():
    """EnvConfig.hand_over: the defend episode ends (terminated) at the first step where the
    skill's done rule fires after the puck was seen coming; the rest of the task was played by
    the return-home skill inside that step (the step count runs on past the agent's steps, the
    arm goes back toward home) and the episode is judged on the task's own end."""
    from airhockey.diagrams.harness.task_episodes import TaskEpisodes

    config = EnvConfig(task="defend", residual=0.3, hand_over=True, noise=False, horizon=500)
    env = AirHockeySkillEnv(config)
    plain = AirHockeySkillEnv(dataclasses.replace(config, hand_over=False))
    for seed in (2, 4):  # starts where the task goes on past the skill's done (seed 1 now ends there)
        env.reset(seed=seed)
        plain.reset(seed=seed)
        agent_steps, seen_coming, done_before = 0, False, False
        while True:
            raw = env._raw_port.Eval(env._sim.context)
            done_now = env._skill.finished(None, agent_steps, raw)  # the skill's own done rule
            done_before = done_before or (seen_coming and done_now)
            seen_coming = seen_coming or not done_now
            assert not done_before  # the episode would have ended at the previous step
            _, reward, terminated, truncated, info = env.step(np.zeros(7))
            agent_steps += 1
            if terminated or truncated:
                break
        assert terminated and not truncated
        assert info["steps"] > agent_steps  # the home skill played on
        world, context = env._world, env._sim.context
        status = world.referee_status(context)
        ended, success = TaskEpisodes("defend", "iiwa", 0).status(
            world.puck_state(context),
            goals_for=status["goals_home"],
            goals_against=status["goals_away"],
            reset=status["serves"] > env._serves,
            steps=info["steps"],
        )
        assert ended and info["success"] == success
        q = world.robot_state(context, "home")[:7]
        # The same start without the hand-over: the skill's action runs on to the task's end.
        plain_steps = 0
        while True:
            *_, terminated, truncated, plain_info = plain.step(np.zeros(7))
            plain_steps += 1
            if terminated or truncated:
                break
        assert plain_steps > agent_steps
        q_plain = plain._world.robot_state(plain._sim.context, "home")[:7]
        assert np.linalg.norm(q - env._q_home) < np.linalg.norm(q_plain - env._q_home)
    with pytest.raises(ValueError, match="hand_over needs"):
        EnvConfig(task="hit", hand_over=True)


def test_a_commanded_joints_env_observes_the_previous_command():
    """EnvConfig.commanded_joints: the observation's q is the agent's previous command (q_home at
    the start, free of the joint noise), as in the defend and hit tasks' agents."""
    measured = AirHockeySkillEnv(EnvConfig(task="defend", noise=True))
    commanded = AirHockeySkillEnv(EnvConfig(task="defend", noise=True, commanded_joints=True))
    measured.reset(seed=0)
    commanded.reset(seed=0)
    for _ in range(3):
        measured.step(np.zeros(7))
        commanded.step(np.zeros(7))
    q_measured = measured._raw_port.Eval(measured._sim.context)[4:11]
    q_commanded = commanded._raw_port.Eval(commanded._sim.context)[4:11]
    assert not np.allclose(q_measured, measured._q_home, atol=1e-6)  # noisy, delayed measurement
    assert np.allclose(q_commanded, commanded._q_home, atol=1e-9)  # the arm was held at home
