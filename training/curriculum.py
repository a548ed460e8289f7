"""The defend / counter-attack curriculum (SPEC section 11): puck start levels and the seed's schedule.

Levels are start distributions in the table frame T (the puck moves toward our goal):

- easy: x in [0.7, 0.9], |y| <= 0.4, speed [2, 3], heading +-0.2;
- hard: x in [0.29, 0.9], speed [2, 5], heading +-0.5;
- medium: halfway between the two.

A level is a number in [0, 2]: 0 easy, 1 medium, 2 hard; a fraction is a soft switch (the next
level is drawn with that probability). The schedule maps an epoch to a level with the seed's
shape, scaled by one knob, the total number of epochs: of 8000, epochs 0-3000 easy, 3000-4000 a soft
switch to medium, 4000-6000 medium, 6000-7000 a soft switch to hard, then hard.
"""

import dataclasses
import math

import numpy as np


@dataclasses.dataclass(frozen=True)
class LevelConfig:
    x: tuple = (0.7, 0.9)
    y: float = 0.4
    speed: tuple = (2.0, 3.0)
    heading: float = 0.2


@dataclasses.dataclass(frozen=True)
class CurriculumConfig:
    easy: LevelConfig = LevelConfig()
    hard: LevelConfig = LevelConfig(x=(0.29, 0.9), y=0.4, speed=(2.0, 5.0), heading=0.5)
    total_epochs: int = 8000  # the single knob: the schedule below is stretched to this length
    # (start, end) of the two soft switches, as fractions of total_epochs (the seed's 3000-4000, 6000-7000)
    first_switch: tuple = (3000 / 8000, 4000 / 8000)
    second_switch: tuple = (6000 / 8000, 7000 / 8000)

    def __post_init__(self):
        if self.total_epochs < 1:
            raise ValueError(f"total_epochs must be >= 1, got {self.total_epochs}")
        a, b = self.first_switch
        c, d = self.second_switch
        if not 0.0 <= a <= b <= c <= d <= 1.0:
            raise ValueError("curriculum switches must be ordered fractions in [0, 1]")

    @property
    def medium(self) -> LevelConfig:
        e, h = self.easy, self.hard

        def mid(u, v):
            return tuple(0.5 * (np.asarray(u) + np.asarray(v)))

        return LevelConfig(
            x=mid(e.x, h.x), y=0.5 * (e.y + h.y), speed=mid(e.speed, h.speed), heading=0.5 * (e.heading + h.heading)
        )


def level_at(config: CurriculumConfig, epoch: float) -> float:
    """The curriculum level (0 easy .. 2 hard) at ``epoch``."""
    u = epoch / config.total_epochs
    a, b = config.first_switch
    c, d = config.second_switch
    if u < a:
        return 0.0
    if u < b:
        return (u - a) / (b - a)
    if u < c:
        return 1.0
    if u < d:
        return 1.0 + (u - c) / (d - c)
    return 2.0


def level_start(config: CurriculumConfig, level: float, rng: np.random.Generator) -> np.ndarray:
    """A puck start ``[x, y, yaw, x_dot, y_dot, yaw_rate]`` (T) drawn at ``level``."""
    base = int(math.floor(level))
    if base < 2 and rng.uniform() < level - base:
        base += 1
    chosen = (config.easy, config.medium, config.hard)[min(base, 2)]
    x = rng.uniform(*chosen.x)
    y = rng.uniform(-chosen.y, chosen.y)
    speed = rng.uniform(*chosen.speed)
    heading = rng.uniform(-chosen.heading, chosen.heading)
    return np.array([x, y, 0.0, -speed * math.cos(heading), speed * math.sin(heading), rng.uniform(-10, 10)])
