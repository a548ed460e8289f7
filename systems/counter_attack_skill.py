"""CounterAttackSkill: returns an incoming puck at speed (trained policy, or an intercept-and-strike fallback)."""

import dataclasses

from .atacom_layer import AtacomConfig
from .policy_network import PolicyNetwork
from .policy_skill import InterceptConfig, InterceptSkill, TaskSpaceGains
from .skill import Skill
from .table_geometry import TableGeometry


@dataclasses.dataclass(frozen=True)
class CounterAttackConfig:
    intercept: InterceptConfig = InterceptConfig(meet_speed=0.6, meet_min_speed=0.8)  # strike forward
    done_speed: float = 0.2  # [m/s] done below this puck speed (SPEC section 11)
    done_on_contact: bool = True  # the contact flag ends the skill (the strike sends the puck away)
    gains: TaskSpaceGains = TaskSpaceGains()  # the fallback's ee PD


class CounterAttackSkill(InterceptSkill):
    """Joint-acceleration action for the AtacomLayer.

    Fallback: the defence-line intercept of DefendSkill, but ``meet_time`` before the puck arrives
    the mallet strikes forward at ``meet_speed`` times the puck's speed (at least
    ``meet_min_speed``): the puck goes back at about 1.45 times the mallet's speed plus 0.45 times
    its own. ``done`` as SPEC section 11.

    .. pydrake_system::

        name: CounterAttackSkill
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
        config: CounterAttackConfig = CounterAttackConfig(),
        *,
        policy: PolicyNetwork | None = None,
        atacom: AtacomConfig = AtacomConfig(),
        table: TableGeometry = TableGeometry(),
        name: str = "counter_attack_skill",
    ):
        super().__init__(
            Skill.COUNTER_ATTACK, kind, control_period, config, policy=policy, atacom=atacom, table=table, name=name
        )
