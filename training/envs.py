"""Gymnasium environments over the world diagram, one per skill (SPEC sections 7 and 11).

Each env is a thin adapter over ``MakeNoisyWorld``: the world, the noise, the filter and the
safety layer are the diagram's; the env places the task's initial state, feeds the action to the
layer's input, and computes the seed's reward from the diagram's outputs.

- ``AirHockeyDefend-v0``, ``AirHockeyCounterAttack-v0``, ``AirHockeyHome-v0``: actions in
  [-1, 1]^n, joint accelerations through the AtacomLayer (double integrator).
- ``AirHockeyHit-v0``, ``AirHockeyPrepare-v0``: actions in [-1, 1]^2, an ee target over the table
  (mapped onto x in R [0.58, 1.51 + 0.974], |y| <= 0.47) through the DiffIkConstraintLayer. PGPE
  tunes the rule-based skills' theta with whole episodes instead (``training/pgpe.py``).

A finite action outside the box is clipped into it; a non-finite one (NaN, inf) is a ValueError
naming the env and the entries, as is a wrong shape. A step whose reward or observation is not
finite raises instead of returning it (a replay buffer would keep it silently).

Observation: the ObservationBuilder's scaled agent state. ``terminated`` is a real terminal event
of the task (SPEC section 7: goal, the puck returning, stopping, leaving ...); the time limit is
``truncated``. ``info``: ``success``, ``violations`` (steps so far per type), ``curriculum_level``.
``reset(seed=...)`` re-seeds the world, the noise and the initial state; it does not rebuild the
diagram. Configs are picklable dataclasses, so vectorised training builds one diagram per worker.
"""

import dataclasses
import math

import gymnasium as gym
import numpy as np

from ..diagrams.agent_chain import MakeNoisyWorld
from ..diagrams.harness.task_episodes import HORIZON, TaskEpisodes
from ..diagrams.robots import robot_spec
from ..diagrams.scenario import load_scenario
from ..diagrams.skills import MakeSkill, SkillConfigs
from ..diagrams.world import WorldSimulation
from ..systems.noise_injector import NoiseModel
from ..systems.policy_skill import residual_action, residual_fade
from ..systems.robot_frame import BASE_X, EE_BOX_X_MIN, EE_BOX_Y_MAX
from ..systems.skill import Skill
from ..systems.table_geometry import TableGeometry
from .curriculum import CurriculumConfig, level_start

LAYER = {
    "defend": "atacom_double",
    "counter_attack": "atacom_double",
    "home": "atacom_double",
    "hit": "diff_ik",
    "prepare": "diff_ik",
}
VIOLATIONS = ("joint_pos", "joint_vel", "ee", "link")


@dataclasses.dataclass(frozen=True)
class RewardConfig:
    """The seed's reward terms (SPEC section 11); every weight is a parameter."""

    goal_against: float = -100.0  # the puck enters our goal
    interaction: float = 10.0  # first touch of the puck in the episode
    puck_speed: float = (
        1.0  # defend: -w |v_puck| per step after the touch; counter-attack: +w |v_puck| once moving away
    )
    goal_for: float = 1000.0  # counter-attack: a goal scored
    home_distance: float = 1.0  # home: -w ||q - q_home|| per step
    constraint: float = 1.0  # r_c = -w * (number of constraint types violated this step)
    success_bonus: float = 0.0  # added at the end of a successful episode
    # -w * mean(a^2) per agent step, a the agent's action in [-1, 1]^n (in a residual env, the
    # learned part only): a residual policy then pays for every correction, and keeps the
    # fallback's action wherever a correction does not earn more than it costs. Hand-over steps
    # played by Home are not charged.
    effort: float = 0.0
    # hit (ee-target env): the seed's hit reward
    hit_a: float = 100.0
    hit_b: float = 10.0
    hit_gamma: float = 0.99

    def __post_init__(self):
        if not (self.effort >= 0.0 and math.isfinite(self.effort)):
            raise ValueError(f"effort must be a finite number >= 0, got {self.effort}")


@dataclasses.dataclass(frozen=True)
class EnvConfig:
    """Everything an env needs, picklable."""

    task: str = "defend"
    robot: str = "iiwa"
    noise: bool = True
    horizon: int = HORIZON
    rewards: RewardConfig = RewardConfig()
    curriculum: CurriculumConfig = CurriculumConfig()
    curriculum_level: float = 2.0  # 0 easy, 1 medium, 2 hard (fractions blend); defend / counter-attack only
    home_starts: str | None = None  # home task: an `airhockey harvest` file of start configurations
    # Home task: the puck starts anywhere on the table away from the centre line (at rest or
    # sliding at up to 0.5 m/s) rather than waiting on the opponent's half, so that a home policy
    # learns to ignore it (inside the agent, home runs wherever the puck is).
    home_random_puck: bool = True
    # > 0: residual actions (defend / counter-attack / home): the action sent to the layer is the
    # skill's rule-based fallback plus this times the agent's action, clipped to [-1, 1]
    residual: float = 0.0
    # [rad] > 0: the residual part fades out within this of q_home (``residual_fade``); the skill
    # applies the same factor (the policy file records it)
    residual_fade: float = 0.0
    # The observation's q / dq are the agent's previous command instead of the measured joints
    # (ObservationBuilder.use_commanded_joints), as in the task agents that set
    # HierarchicalAgentConfig.commanded_joints (defend, hit): a policy then trains on the
    # observation it will see
    commanded_joints: bool = False
    # defend / counter-attack: when the skill's done rule fires, the env plays the rest of the
    # task with the return-home skill (its shipped policy) inside that step and ends the episode
    # there (terminated), as the agent's FSM hands over to Home; the outcome and the rewards of
    # those steps count. Off: the skill's action goes on until the task ends.
    hand_over: bool = False
    seed: int = 0

    def __post_init__(self):
        if self.task not in LAYER:
            raise ValueError(f"unknown task {self.task!r}; expected one of {sorted(LAYER)}")
        if self.robot not in ("iiwa", "planar"):
            raise ValueError(f"unknown robot {self.robot!r}; expected 'iiwa' or 'planar'")
        if self.horizon < 1:
            raise ValueError(f"horizon must be >= 1, got {self.horizon}")
        if not 0.0 <= self.curriculum_level <= 2.0:
            raise ValueError(f"curriculum_level must be in [0, 2], got {self.curriculum_level}")
        if not (self.residual >= 0.0 and math.isfinite(self.residual)):
            raise ValueError(f"residual must be a finite number >= 0, got {self.residual}")
        if self.residual > 0.0 and LAYER[self.task] != "atacom_double":
            raise ValueError(f"residual actions need a joint-acceleration task, not {self.task!r}")
        if self.hand_over and self.task not in ("defend", "counter_attack"):
            raise ValueError(f"hand_over needs a defend or counter_attack task, not {self.task!r}")
        if not (self.residual_fade >= 0.0 and math.isfinite(self.residual_fade)):
            raise ValueError(f"residual_fade must be a finite number >= 0, got {self.residual_fade}")


class AirHockeySkillEnv(gym.Env):
    metadata = {"render_modes": []}

    def __init__(self, config: EnvConfig | None = None, **overrides):
        config = dataclasses.replace(config or EnvConfig(), **overrides)
        self.config = config
        spec = robot_spec(config.robot)
        self._n = spec.num_joints
        self._q_home = spec.q_home
        layer = LAYER[config.task]
        self._world, chains = MakeNoisyWorld(
            load_scenario(config.robot),
            NoiseModel() if config.noise else NoiseModel.off(),
            layers={"home": layer},
            use_commanded_joints=config.commanded_joints,
        )
        self._chain = chains["home"]
        self._sim = WorldSimulation(self._world, seed=config.seed)
        self._episodes = TaskEpisodes(config.task, config.robot, config.seed)
        diagram = self._world.diagram
        self._state_port = diagram.GetOutputPort("home_agent_state")
        self._raw_port = diagram.GetOutputPort("home_agent_state_raw")
        self._violations_port = diagram.GetOutputPort("home_violations")
        self._input = self._chain.input_name
        size = self._state_port.size()
        self.observation_space = gym.spaces.Box(-1.0, 1.0, shape=(size,), dtype=np.float32)
        action_size = 2 if layer == "diff_ik" else self._n
        self.action_space = gym.spaces.Box(-1.0, 1.0, shape=(action_size,), dtype=np.float32)
        self._level = config.curriculum_level
        self._home_starts = config.home_starts
        self._episode = 0
        self._rng = np.random.default_rng(config.seed)
        self._fallback = (
            _fallback_skill(config.task, config.robot, self._world.control_period) if config.residual > 0.0 else None
        )
        if config.hand_over:
            self._skill = self._fallback or _fallback_skill(config.task, config.robot, self._world.control_period)
            # the agent's return-home skill, with its shipped policy
            self._home = MakeSkill(Skill.HOME, config.robot, self._world.control_period)
        self._x_range = (EE_BOX_X_MIN, BASE_X + TableGeometry().half_length)
        self._y_max = EE_BOX_Y_MAX

    # ---------------------------------------------------------------- curriculum

    @property
    def curriculum_level(self) -> float:
        return self._level

    def set_curriculum_level(self, level: float) -> None:
        if not 0.0 <= level <= 2.0:
            raise ValueError(f"curriculum level must be in [0, 2], got {level}")
        self._level = float(level)

    # ---------------------------------------------------------------- gym API

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        if seed is not None:
            self._rng = np.random.default_rng(seed)
            self._episode = 0
        episode_seed = int(self._rng.integers(0, 2**31 - 1))
        self._episode += 1
        task = self.config.task
        if task in ("defend", "counter_attack"):
            puck, q, v = (
                level_start(self.config.curriculum, self._level, np.random.default_rng(episode_seed)),
                None,
                None,
            )
        else:
            start = TaskEpisodes(task, self.config.robot, episode_seed, self._home_starts).start(0)
            puck, q, v = start.puck, start.q, start.v
            if task == "home" and self.config.home_random_puck:
                puck = random_resting_or_slow_puck(np.random.default_rng([episode_seed, 1]))
        sim, world = self._sim, self._world
        sim.reset(episode_seed)
        if q is not None:
            world.SetRobotState(sim.context, "home", q, v)
        world.SetPuckState(sim.context, puck)
        self._chain.filter.Reset(self._chain.filter.GetMyMutableContextFromRoot(sim.context))
        self._serves = world.referee_status(sim.context)["serves"]
        self._steps = 0
        self._touched = False
        self._hit = False
        self._last_violations = np.zeros(4)
        self._armed = False
        if self._fallback is not None:
            self._fallback_memory = self._fallback.start(self._raw_port.Eval(sim.context))
        return self._observation(), self._info(False)

    def step(self, action):
        action = np.asarray(action, float).reshape(-1)
        if action.shape != self.action_space.shape:
            raise ValueError(f"{self.env_name}: action must have shape {self.action_space.shape}, got {action.shape}")
        bad = np.flatnonzero(~np.isfinite(action))
        if bad.size:
            # Clipping would turn inf into a bang-bang action and NaN would reach the reward: a
            # learner's bug must not pass as a legal step into a replay buffer.
            raise ValueError(
                f"{self.env_name}: action has non-finite entries " + ", ".join(f"[{i}] = {action[i]}" for i in bad)
            )
        action = np.clip(action, -1.0, 1.0)  # finite actions outside the box are clipped (documented)
        reward, terminated, truncated, success = self._advance(self._map_action(action))
        reward -= self.config.rewards.effort * float(np.mean(action**2))
        if not (terminated or truncated) and self._handing_over():
            # The agent's FSM would now run Home (SPEC section 11: defend / counter-attack end on a
            # hit, the puck moving away or slowing down); the env plays the rest of the task with
            # the return-home skill, so that the outcome the skill is judged by is the agent's.
            # The skill's part of the episode is over: a terminal event for its MDP.
            raw = self._raw_port.Eval(self._sim.context)
            memory, steps = self._home.start(raw), 0
            while not (terminated or truncated):
                memory, steps, home_action = self._home.act(memory, steps, raw)
                r, terminated, truncated, success = self._advance(home_action)
                reward += r
                raw = self._raw_port.Eval(self._sim.context)
            terminated, truncated = True, False
        if (terminated or truncated) and success:
            reward += self.config.rewards.success_bonus
        observation = self._observation()
        if not (math.isfinite(reward) and np.all(np.isfinite(observation))):
            # Never hand a learner a NaN: stop here, where the step that made it is known.
            raise RuntimeError(
                f"{self.env_name}: step {self._steps} of episode {self._episode} gave a non-finite "
                f"reward ({reward}) or observation ({observation})"
            )
        return (
            observation,
            float(reward),
            terminated,
            truncated,
            self._info(success if terminated or truncated else False),
        )

    @property
    def env_name(self) -> str:
        """The registered id (``AirHockeyDefend-v0`` ...) when made by gymnasium, else the task's."""
        if self.spec is not None:
            return self.spec.id
        return f"AirHockeySkillEnv(task={self.config.task!r}, robot={self.config.robot!r})"

    def _advance(self, value) -> tuple:
        """One control step with ``value`` at the layer's input: (reward, terminated, truncated,
        success), the bonus left out."""
        self._sim.step(inputs={self._input: value})
        self._steps += 1
        world, context = self._world, self._sim.context
        status = world.referee_status(context)
        puck = world.puck_state(context)
        raw = self._raw_port.Eval(context)
        q = raw[4 : 4 + self._n]
        q_measured = world.robot_state(context, "home")[: self._n]
        status_args = dict(
            goals_for=status["goals_home"],
            goals_against=status["goals_away"],
            reset=status["serves"] > self._serves,
            q=q_measured,
        )
        # A real end of the task (goal, return, stop, out ...), whatever the time limit:
        terminated, success = self._episodes.status(puck, steps=0, **status_args)
        truncated = not terminated and self._steps >= self.config.horizon
        if truncated:  # tasks judged at the end of the episode (prepare) are judged here
            success = self._episodes.status(puck, steps=HORIZON, **status_args)[1]
        counts = self._violations_port.Eval(context)[:4]
        violated_now = float(np.sum(counts > self._last_violations))
        self._last_violations = counts.copy()
        reward = self._reward(puck, raw, q, status, violated_now)
        if self.config.task == "home":
            terminated = False
            truncated = self._steps >= self.config.horizon
            success = bool(np.max(np.abs(q_measured - self._q_home)) < 0.05)
        return reward, bool(terminated), bool(truncated), bool(success)

    def _handing_over(self) -> bool:
        if not self.config.hand_over:
            return False
        raw = self._raw_port.Eval(self._sim.context)
        done = self._skill.finished(None, self._steps, raw)
        # Armed once the filter has seen the puck coming (its first estimates are at rest, and
        # the agent's switcher starts the skill only on an approaching puck).
        self._armed = self._armed or not done
        return self._armed and done

    # ---------------------------------------------------------------- pieces

    def fallback_action(self) -> np.ndarray:
        """The rule-based fallback's action in the current state (residual envs only)."""
        if self._fallback is None:
            raise ValueError("fallback_action: this env has no residual fallback (EnvConfig.residual = 0)")
        return self._fallback_action_at(self._raw_port.Eval(self._sim.context))

    def _fallback_action_at(self, s) -> np.ndarray:
        self._fallback_memory, _, action = self._fallback.fallback(self._fallback_memory, self._steps, s)
        return action

    def _map_action(self, action):
        if self.action_space.shape[0] == 2:  # an ee target over the table box
            lo, hi = self._x_range
            return np.array([lo + 0.5 * (action[0] + 1.0) * (hi - lo), action[1] * self._y_max])
        if self._fallback is not None:
            s = self._raw_port.Eval(self._sim.context)  # one evaluation for the fallback and the fade
            scale = self.config.residual * residual_fade(
                self._fallback.view.q(s), self._q_home, self.config.residual_fade
            )
            return residual_action(self._fallback_action_at(s), action, scale)
        return action

    def _observation(self):
        return np.asarray(self._state_port.Eval(self._sim.context), np.float32)

    def _info(self, success: bool) -> dict:
        counts = self._violations_port.Eval(self._sim.context)
        return {
            "success": bool(success),
            "violations": {name: int(counts[i]) for i, name in enumerate(VIOLATIONS)},
            "curriculum_level": self._level,
            "steps": self._steps,
        }

    def _reward(self, puck, raw, q, status, violated_now) -> float:
        w = self.config.rewards
        task = self.config.task
        r = -w.constraint * violated_now
        contact = raw[-1] > 0.5
        first_touch = contact and not self._touched
        self._touched = self._touched or contact
        speed = math.hypot(puck[3], puck[4])
        if task in ("defend", "counter_attack"):
            if status["goals_away"] > 0:
                r += w.goal_against
            if first_touch:
                r += w.interaction
            if task == "defend" and self._touched:
                r -= w.puck_speed * speed
            if task == "counter_attack":
                if puck[3] > 0:
                    r += w.puck_speed * speed
                if status["goals_home"] > 0:
                    r += w.goal_for
            return r
        if task == "home":
            return r - w.home_distance * float(np.linalg.norm(q - self._q_home))
        if task == "hit":
            return r + self._hit_reward(puck, raw, status)
        # prepare: toward the success region, never across the midline
        x, y = puck[0], puck[1]
        if abs(y) < 0.01 or x > 0:
            return r - 10.0
        inside = -0.8 < x <= -0.2 and abs(y) < 0.39105
        return r + (1.0 if inside else -0.01 * (abs(y) - 0.39105 if abs(y) > 0.39105 else 0.0))

    def _hit_reward(self, puck, raw, status) -> float:
        """SPEC section 11's hit reward (robot frame R)."""
        w = self.config.rewards
        n = self._n
        ee, v_ee = raw[4 + 2 * n : 6 + 2 * n], raw[6 + 2 * n : 8 + 2 * n]
        p = raw[0:2]
        if status["goals_home"] > 0:
            return 1.0 / (1.0 - w.hit_gamma)
        if not self._hit:
            if raw[-1] > 0.5:
                self._hit = True
                alpha = math.atan2(v_ee[1], v_ee[0])
                return w.hit_a + w.hit_b * (1 - (2 * alpha / math.pi) ** 2) * np.linalg.norm(v_ee) / 1.5
            return -np.linalg.norm(ee - p) / (0.5 * math.hypot(1.948, 1.038))
        return hit_triangle_reward(p, raw[2:4], w.hit_b)


def hit_triangle_reward(puck, v, b: float) -> float:
    """After the hit: b + |v| inside the triangle (puck, goal posts), else minus the angle between
    the puck's velocity and the nearest border of that triangle (robot frame R)."""
    goal_x = BASE_X + TableGeometry().half_length
    left, right = np.array([goal_x, 0.125]), np.array([goal_x, -0.125])
    heading = math.atan2(v[1], v[0])
    a_left = math.atan2(left[1] - puck[1], left[0] - puck[0])
    a_right = math.atan2(right[1] - puck[1], right[0] - puck[0])
    if a_right <= heading <= a_left and np.linalg.norm(v) > 1e-6:
        return b + float(np.linalg.norm(v))
    return -min(abs(heading - a_left), abs(heading - a_right))


def random_resting_or_slow_puck(rng) -> np.ndarray:
    """A puck state in T: |x| in [0.2, 0.9] on either half (clear of the referee's stall zone),
    |y| <= 0.45, speed U[0, 0.5] in a uniform direction (too slow to reach a goal within a home
    episode unless struck), yaw rate U[-2, 2]."""
    x = rng.uniform(0.2, 0.9) * rng.choice([-1.0, 1.0])
    y = rng.uniform(-0.45, 0.45)
    speed, heading = rng.uniform(0.0, 0.5), rng.uniform(-math.pi, math.pi)
    return np.array([x, y, 0.0, speed * math.cos(heading), speed * math.sin(heading), rng.uniform(-2.0, 2.0)])


def _fallback_skill(task: str, robot: str, control_period: float):
    """The skill whose rule-based fallback a residual env adds the agent's action to: the agent's
    own (``MakeSkill``, default configs) with no policy (the skill's ``act`` does the same sum with
    a residual policy)."""
    return MakeSkill(Skill[task.upper()], robot, control_period, SkillConfigs(policies={task: None}))


def register_envs() -> None:
    """Registers the five envs with gymnasium (idempotent)."""
    for name, task in (
        ("AirHockeyDefend-v0", "defend"),
        ("AirHockeyCounterAttack-v0", "counter_attack"),
        ("AirHockeyHome-v0", "home"),
        ("AirHockeyHit-v0", "hit"),
        ("AirHockeyPrepare-v0", "prepare"),
    ):
        if name not in gym.registry:
            gym.register(
                id=name,
                entry_point="airhockey.training.envs:AirHockeySkillEnv",
                kwargs={"task": task},
                max_episode_steps=None,
            )
