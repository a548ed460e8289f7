"""The tasks of SPEC section 7: seeded initial states, end conditions and success, for one robot.

``TaskEpisodes(task)`` gives, for each episode index, the initial puck state (table frame T) and,
for the home task, the robot's start configuration; ``status(puck, ...)`` tells whether the
episode has ended and whether it succeeded. ``RunSkillEpisodes`` drives a skill alone in the noisy
world (``SkillRig``) through them. The same generator serves every agent being compared: the
initial state of episode k depends only on (seed, k).
"""

import dataclasses
import math
from pathlib import Path

import numpy as np

from ...systems.diff_ik_constraint_layer import DiffIkConstraintLayer
from ...systems.noise_injector import NoiseModel
from ...systems.seeding import check_seed
from ...systems.table_geometry import HIT_REGION_X, HIT_WIDTH
from ..robots import robot_spec
from ..scenario import load_scenario
from ..skills import SkillConfigs
from .skill_rig import MakeSkillRig

TASKS = ("hit", "defend", "prepare", "counter_attack", "home")
HORIZON = 500  # control steps per episode (10 s)


@dataclasses.dataclass(frozen=True)
class TaskStart:
    puck: np.ndarray  # [x, y, yaw, x_dot, y_dot, yaw_rate] in T
    q: np.ndarray | None = None  # robot start (home task), else None (q_home)
    v: np.ndarray | None = None


# The home task's puck (T: x, y, yaw, vx, vy, yaw rate): at rest on the opponent's half, out of the way.
HOME_TASK_PUCK = np.array([0.6, 0.0, 0.0, 0.0, 0.0, 0.0])


class TaskEpisodes:
    """Seeded starts and the end / success rules of one task (frames: T for the puck)."""

    def __init__(self, task: str, kind: str = "iiwa", seed: int = 0, home_starts=None):
        """``home_starts``: an ``airhockey harvest`` file; the home task then draws its start
        configurations from it (else it makes them with the DiffIkConstraintLayer)."""
        if task not in TASKS:
            raise ValueError(f"unknown task {task!r}; expected one of {list(TASKS)}")
        self.task, self.kind, self.seed = task, kind, check_seed(seed)
        self._ik = DiffIkConstraintLayer(kind, 0.02) if task == "home" else None
        self._harvest = None
        if home_starts is not None:
            self._harvest = LoadHarvest(home_starts)

    def start(self, episode: int) -> TaskStart:
        rng = np.random.default_rng([self.seed, 7, int(episode)])
        t = self.task
        if t == "hit":
            x, y = rng.uniform(-0.7, -0.2), rng.uniform(-HIT_WIDTH, HIT_WIDTH)
            puck = [x, y, 0.0, 0.0, 0.0, 0.0]
            if self.kind == "iiwa":  # the 7-DoF hit adds a slow initial motion
                speed, a = rng.uniform(0.0, 0.5), rng.uniform(-math.pi / 2 - 0.1, math.pi / 2 + 0.1)
                puck = [x, y, 0.0, -speed * math.cos(a), speed * math.sin(a), rng.uniform(-2, 2)]
            return TaskStart(np.array(puck))
        if t in ("defend", "counter_attack"):
            x, y = rng.uniform(0.29, 0.65), rng.uniform(-0.4, 0.4)
            speed, a = rng.uniform(1.0, 3.0), rng.uniform(-0.5, 0.5)
            return TaskStart(np.array([x, y, 0.0, -speed * math.cos(a), speed * math.sin(a), rng.uniform(-10, 10)]))
        if t == "prepare":
            side_area = 0.6 * (0.48535 - HIT_WIDTH)
            back_area = 0.14 * (0.48535 - 0.125)
            if rng.uniform() < side_area / (side_area + back_area):
                x, y = rng.uniform(-0.8, -0.2), rng.uniform(HIT_WIDTH, 0.48535)
            else:
                x, y = rng.uniform(-0.94, -0.8), rng.uniform(0.125, 0.48535)
            y *= rng.choice([-1.0, 1.0])
            return TaskStart(np.array([x, y, 0.0, 0.0, 0.0, 0.0]))
        if self._harvest is not None:  # a configuration harvested from the other tasks
            i = int(rng.integers(len(self._harvest[0])))
            return TaskStart(HOME_TASK_PUCK.copy(), q=self._harvest[0][i].copy(), v=self._harvest[1][i].copy())
        # home without a harvest: a configuration the arm reaches through the DiffIkConstraintLayer
        # from home, at rest.
        target = np.array([rng.uniform(0.62, 1.25), rng.uniform(-0.45, 0.45)])
        q, _ = self._reach(target, int(rng.integers(15, 60)))
        return TaskStart(HOME_TASK_PUCK.copy(), q=q, v=np.zeros(len(q)))

    def _reach(self, target, steps: int):
        """(q, v) after ``steps`` DiffIkConstraintLayer steps from q_home toward the ee ``target``."""
        spec = robot_spec(self.kind)
        n = spec.num_joints
        state = self._ik.initial_state(spec.q_home)
        for _ in range(steps):
            state = self._ik.step(state, target)
        return state[:n].copy(), state[n : 2 * n].copy()

    def status(self, puck, *, goals_for: int, goals_against: int, reset: bool, q=None, steps: int = 0):
        """(ended, success) after a step. ``puck`` is in T; ``reset``: the referee re-served."""
        x, y, vx, vy = puck[0], puck[1], puck[3], puck[4]
        speed = math.hypot(vx, vy)
        t = self.task
        if t == "hit":
            if goals_for:
                return True, True
            return bool(reset or goals_against or (x > 0 and vx < 0) or steps >= HORIZON), False
        in_region = HIT_REGION_X[0] < x <= HIT_REGION_X[1] and vx < 0.1
        if t == "defend":
            ended = bool(reset or goals_against or (x > 0 and vx > 0) or speed < 0.1 or steps >= HORIZON)
            return ended, bool(ended and not goals_against and not reset and in_region)
        if t == "prepare":
            # The challenge scores the last step of an episode, whatever ended it: a puck that
            # reaches the midline inside the region has been prepared.
            ended = bool(reset or goals_against or x > 0 or abs(y) < 0.01 or steps >= HORIZON)
            return ended, bool(ended and not (reset or goals_against) and in_region and abs(y) < HIT_WIDTH)
        if t == "counter_attack":
            if goals_for:
                return True, True
            if reset or goals_against:
                return True, False
            if x > 0 and vx > 0:  # returned to the opponent's half: success at speed
                return True, speed >= 1.0
            return bool(speed < 0.1 or steps >= HORIZON), False
        # home: reach q_home and stay; judged at the horizon
        ended = steps >= HORIZON // 2
        q_home = robot_spec(self.kind).q_home
        return ended, bool(ended and q is not None and np.max(np.abs(np.asarray(q) - q_home)) < 0.05)


class RimHomeEpisodes(TaskEpisodes):
    """Home-task starts along our back rim and in its corners, where a hit or a prepare on a puck
    at the rim leaves the arm (the ee up to the DiffIkConstraintLayer's box, 1 cm inside the
    evaluator's, so beyond the AtacomLayer's 2 cm margins): even episodes reach toward a corner
    (R x 0.58-0.72, |y| 0.30-0.48), odd ones toward a point of the back rim (x 0.58-0.62, any y),
    for 20-59 steps; episodes 4k and 4k + 1 start with the arm still moving at the layer's last
    velocity, the others at rest. The end and success rules are the home task's."""

    def __init__(self, task: str = "home", kind: str = "iiwa", seed: int = 0):
        if task != "home":
            raise ValueError(f"RimHomeEpisodes makes home-task starts, not {task!r}")
        super().__init__("home", kind, seed)

    def start(self, episode: int) -> TaskStart:
        rng = np.random.default_rng([self.seed, 11, int(episode)])
        if episode % 2 == 0:
            target = np.array([rng.uniform(0.58, 0.72), rng.choice([-1.0, 1.0]) * rng.uniform(0.30, 0.48)])
        else:
            target = np.array([rng.uniform(0.58, 0.62), rng.uniform(-0.48, 0.48)])
        q, v = self._reach(target, int(rng.integers(20, 60)))
        return TaskStart(HOME_TASK_PUCK.copy(), q=q, v=v if episode % 4 < 2 else np.zeros(len(q)))


def RunSkillEpisodes(
    task: str,
    *,
    episodes: int,
    seed: int = 0,
    kind: str = "iiwa",
    noise: NoiseModel = NoiseModel(),
    configs=None,
    task_episodes=None,
) -> dict:
    """The task's skill alone (rule-based or shipped policy) over seeded episodes; returns rates.
    ``task_episodes`` replaces the task's start generator (an object like ``TaskEpisodes``)."""
    gen = task_episodes or TaskEpisodes(task, kind, seed)
    rig = MakeSkillRig(load_scenario(kind), task, noise=noise, configs=configs or SkillConfigs())
    world, sim = rig.world, rig.simulation
    successes, lengths, done_steps = 0, [], []
    violated = {"joint_pos": 0, "joint_vel": 0, "ee": 0, "link": 0}
    for k in range(episodes):
        start = gen.start(k)
        rig.reset(seed * 100_003 + k, puck_state=start.puck, q=start.q, v=start.v)
        serves = world.referee_status(sim.context)["serves"]
        done_step = None
        for step in range(1, HORIZON + 1):
            sim.step()
            if done_step is None and rig.done():
                done_step = step
            status = world.referee_status(sim.context)
            q = world.robot_state(sim.context, "home")[: robot_spec(kind).num_joints]
            ended, success = gen.status(
                world.puck_state(sim.context),
                goals_for=status["goals_home"],
                goals_against=status["goals_away"],
                reset=status["serves"] > serves,
                q=q,
                steps=step,
            )
            if ended:
                break
        successes += success
        lengths.append(step)
        if done_step is not None:
            done_steps.append(done_step)
        report = rig.chain.constraint_report(sim.context)
        for name in violated:
            violated[name] += bool(report.violated[name])
    return {
        "task": task,
        "episodes": episodes,
        "success_rate": successes / episodes,
        "successes": successes,
        "episodes_with_violation": violated,
        "mean_length": float(np.mean(lengths)),
        "noise": noise.enabled,
        # control steps until the skill said it was done (episodes where it did)
        "done_episodes": len(done_steps),
        "done_step_median": float(np.median(done_steps)) if done_steps else None,
        "done_step_mean": float(np.mean(done_steps)) if done_steps else None,
    }


def LoadHarvest(path) -> tuple[np.ndarray, np.ndarray]:
    """The ``q`` and ``v`` arrays of an ``airhockey harvest`` file (``diagrams/harvest.py`` writes it)."""
    path = Path(path)
    if not path.is_file():
        raise ValueError(f"no harvested configurations at {path}")
    data = np.load(path)
    for key in ("q", "v"):
        if key not in data:
            raise ValueError(f"{path} has no {key!r} array (not an airhockey harvest file)")
    if len(data["q"]) == 0:
        raise ValueError(f"{path} holds no configurations")
    return data["q"], data["v"]
