"""GuardSkill: waits in front of our goal on the puck's line while the puck is the opponent's."""

import dataclasses
import math

import numpy as np

from .atacom_layer import AtacomConfig
from .policy_skill import PolicySkill, TaskSpaceGains
from .robot_frame import BASE_X
from .skill import Skill
from .table_geometry import TableGeometry
from .task_switcher import SwitcherRules, guard_done


@dataclasses.dataclass(frozen=True)
class GuardConfig:
    # [m] The guard point lies this far from our goal's centre, toward the puck: a mallet there
    # covers more of the mouth against a straight shot than one at home (0.114 m out), and is
    # still near enough to home that the skills which follow guard start from a home-like arm.
    radius: float = 0.2
    max_offset: float = 0.15  # [m] |y| of the guard point at most (the mouth's half-width is 0.125)
    # The ee PD toward the guard point, with the null space pulled toward q_home (the home
    # fallback's gains: the guard point moves with the puck, slowly, near home).
    gains: TaskSpaceGains = TaskSpaceGains(kp=36.0, kd=12.0, null_kp=16.0, null_kd=8.0)

    def __post_init__(self):
        for name in ("radius", "max_offset"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0.0):
                raise ValueError(f"{name} must be finite and > 0 [m], got {value!r}")
        if self.radius >= 0.5:
            raise ValueError(f"radius must be under 0.5 m (the guard stays in front of its goal), got {self.radius!r}")


def guard_point(puck_xy, config: GuardConfig = GuardConfig(), table: TableGeometry = TableGeometry()) -> np.ndarray:
    """The guard point (robot frame R) for a puck at ``puck_xy``: ``config.radius`` from our goal's
    centre along the line to the puck, its |y| at most ``max_offset``; straight out for a puck on
    or behind the goal line."""
    goal = np.array([BASE_X - table.half_length, 0.0])
    d = np.asarray(puck_xy, float)[:2] - goal
    if d[0] <= 1e-6:
        d = np.array([1.0, 0.0])
    point = goal + config.radius * d / np.linalg.norm(d)
    point[1] = float(np.clip(point[1], -config.max_offset, config.max_offset))
    return point


class GuardSkill(PolicySkill):
    """Action toward the guard point (``guard_point``), an ee PD at the desired height with the
    null space pulled toward q_home, through the AtacomLayer, as the home fallback moves. ``done``
    when the switcher's ``rules`` no longer propose guard (the puck came to our half, or comes
    fast): guarding has no end of its own.

    .. pydrake_system::

        name: GuardSkill
        input_ports:
        - agent_state
        - active_skill
        output_ports:
        - action
        - done
    """

    def __init__(
        self,
        kind: str,
        control_period: float,
        config: GuardConfig = GuardConfig(),
        *,
        rules: SwitcherRules,
        atacom: AtacomConfig = AtacomConfig(),
        table: TableGeometry = TableGeometry(),
        name: str = "guard_skill",
    ):
        super().__init__(Skill.GUARD, kind, control_period, policy=None, atacom=atacom, gains=config.gains, name=name)
        self.config = config
        self.rules = rules
        self._table = table

    def fallback(self, memory, steps, s):
        return memory, steps + 1, self.ee_action(s, guard_point(self.view.puck(s), self.config, self._table))

    def finished(self, memory, steps, s):
        return guard_done(self.rules, self.view.puck(s), self.view.puck_velocity(s), self._table)
