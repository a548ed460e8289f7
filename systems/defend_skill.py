"""DefendSkill: stops an incoming puck on our half (trained policy, or an intercept fallback)."""

import dataclasses

from .atacom_layer import AtacomConfig
from .policy_network import PolicyNetwork
from .policy_skill import InterceptConfig, InterceptSkill, TaskSpaceGains
from .skill import Skill
from .table_geometry import TableGeometry


@dataclasses.dataclass(frozen=True)
class DefendConfig:
    # A soft catch along the puck's path (InterceptConfig.along_path). Harness loop, noise on, 200
    # SPEC starts (seed 0), this fallback alone: 155 pucks stopped in the success region; waiting
    # level with the puck's crossing and backing off along x only (line 0.72, meet speed -0.4,
    # meet time 0.15, which the first shipped policy was trained on): 62 of 100.
    # Slow pucks are met on the line x 0.74 (was 0.80): `airhockey evaluate --task defend
    # --episodes 200`, the defend task's agent, seeds 0-3: 683 / 800 against 660 / 800 (41
    # episodes gained, 18 lost). On seeds 4 / 5, with the line at 0.72 / 0.76 / 0.78 / 0.80 / 0.85:
    # 0.82-0.855 for 0.72-0.78, 0.81 / 0.81 at 0.80, then 0.675 / 0.65 at 0.85 and 0.26 / 0.25 at
    # 1.0: the switcher starts defend on a slow puck late (near x_T -0.2), and a far line is not
    # reached before the contact, so the mallet meets the puck moving forward and sends it back.
    # (In the defend env with the hand-over, 200 SPEC starts, 18 of the 0.80 line's 27
    # failures were pucks stopped behind the success region, x_T <= -0.8.)
    intercept: InterceptConfig = InterceptConfig(line_x=0.72, slow_line_x=0.74, meet_speed=-0.32, meet_time=0.1,
                                                 max_y=0.43, along_path=True)
    done_speed: float = 0.2  # [m/s] done below this puck speed (SPEC section 11)
    # Whether the agent state's contact flag (the mallet within 2 cm of touching the filtered
    # puck) ends the skill as its "hit" (SPEC section 11). Off, the hit ends it once it shows in
    # the puck's motion: the catch takes the speed below done_speed (or sends the puck away). On,
    # the flag rose before the touch, 4 control steps early for a puck at 0.25 m/s, and Home,
    # taking over, drew the mallet back toward its home (x_T -0.86, behind the catch line) with
    # the puck following it: a slow puck ended stopped behind the success region (x_T <= -0.8).
    # `airhockey evaluate --task defend --episodes 200 --seed S --workers 2`, seeds 0-3: 168 /
    # 179 / 169 / 174 = 690 / 800 off against 684 / 800 on (seeds 4 / 5: 168 / 173 against 164 / 169).
    # The agent's FSM reads this rule (the skill's done port); SwitcherRules.defend_done_on_contact
    # keeps the switcher's rule-only done table in agreement with it.
    done_on_contact: bool = False
    gains: TaskSpaceGains = TaskSpaceGains()  # the fallback's ee PD


class DefendSkill(InterceptSkill):
    """Joint-acceleration action for the AtacomLayer.

    Fallback: the mallet waits on the defence line (R x between ``slow_line_x`` for slow pucks and
    ``line_x`` for fast ones) with its centre on the puck's predicted path (rim bounces and
    damping included) and, ``meet_time`` before the contact, moves along the puck's velocity at
    ``-meet_speed`` times its speed, so that the impact is central and takes most of the puck's
    speed (with e = 0.45, a mallet giving way at 0.31 times the puck's speed stops it). ``done``
    as SPEC section 11: on a hit, when the puck moves away, or when it is slower than ``done_speed``.
    """

    def __init__(self, kind: str, control_period: float, config: DefendConfig = DefendConfig(), *,
                 policy: PolicyNetwork | None = None, atacom: AtacomConfig = AtacomConfig(),
                 table: TableGeometry = TableGeometry(), name: str = "defend_skill"):
        super().__init__(Skill.DEFEND, kind, control_period, config, policy=policy, atacom=atacom, table=table,
                         name=name)
