"""DefendSkill: stops an incoming puck on our half (trained policy, or an intercept fallback)."""

import dataclasses

from .atacom_layer import AtacomConfig
from .policy_network import PolicyNetwork
from .policy_skill import InterceptConfig, InterceptSkill, TaskSpaceGains
from .skill import Skill
from .table_geometry import TableGeometry


@dataclasses.dataclass(frozen=True)
class DefendConfig:
    # A soft catch along the puck's path (InterceptConfig.along_path): a central contact that
    # gives way takes most of the puck's speed. Slow pucks are met nearer our goal (slow_line_x),
    # since the switcher starts defend on them late and a far line is reached only after the
    # contact (figures: docs/experiments.md, "systems/defend_skill.py").
    intercept: InterceptConfig = InterceptConfig(
        line_x=0.72, slow_line_x=0.74, meet_speed=-0.32, meet_time=0.1, max_y=0.43, along_path=True
    )
    done_speed: float = 0.2  # [m/s] done below this puck speed (SPEC section 11)
    # Whether the agent state's contact flag (the mallet within 2 cm of touching the filtered
    # puck) ends the skill as its "hit" (SPEC section 11). Off, the hit ends it once it shows in
    # the puck's motion (slower than done_speed, or moving away): the flag rises before the touch,
    # and Home, taking over early, drew a slow puck back behind the success region.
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

    .. pydrake_system::

        name: DefendSkill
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
        config: DefendConfig = DefendConfig(),
        *,
        policy: PolicyNetwork | None = None,
        atacom: AtacomConfig = AtacomConfig(),
        table: TableGeometry = TableGeometry(),
        name: str = "defend_skill",
    ):
        super().__init__(
            Skill.DEFEND, kind, control_period, config, policy=policy, atacom=atacom, table=table, name=name
        )
