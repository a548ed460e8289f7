"""DefendSkill: stops an incoming puck on our half (trained policy, or an intercept fallback)."""

import dataclasses

from .atacom_layer import AtacomConfig
from .policy_network import PolicyNetwork
from .policy_skill import InterceptConfig, InterceptSkill
from .skill import Skill
from .table_geometry import TableGeometry


@dataclasses.dataclass(frozen=True)
class DefendConfig:
    # Back off: a soft catch. The line sits 0.72 m in front of the base (T x = -0.25), so a puck
    # stopped at the mallet lies inside the success region (T x in (-0.8, -0.2]); over 300
    # noise-on SPEC starts (seed 0) this fallback stops 156 pucks there, the previous one (line
    # 0.85, meet speed -0.55, which the shipped policy was trained on) 82.
    intercept: InterceptConfig = InterceptConfig(line_x=0.72, meet_speed=-0.4, meet_time=0.15)
    done_speed: float = 0.2  # [m/s] done below this puck speed (SPEC section 11)


class DefendSkill(InterceptSkill):
    """Joint-acceleration action for the AtacomLayer.

    Fallback: the mallet waits on the defence line x = ``line_x`` (R) at the predicted crossing
    (rim bounces unfolded) and, ``meet_time`` before the puck arrives, moves back at
    ``meet_speed`` times the puck's speed, so that the impact takes most of the puck's speed (with
    e = 0.45, a mallet moving back at 0.31 times the puck's speed stops it; the lag of the arm asks
    for more). ``done`` as SPEC section 11: on a hit, when the puck moves away, or when it is slower
    than ``done_speed``.
    """

    def __init__(self, kind: str, control_period: float, config: DefendConfig = DefendConfig(), *,
                 policy: PolicyNetwork | None = None, atacom: AtacomConfig = AtacomConfig(),
                 table: TableGeometry = TableGeometry(), name: str = "defend_skill"):
        super().__init__(Skill.DEFEND, kind, control_period, config, policy=policy, atacom=atacom, table=table,
                         name=name)
