"""ReturnHomeSkill: brings the arm back to q_home through the AtacomLayer."""

import dataclasses

import numpy as np

from .atacom_layer import AtacomConfig
from .policy_network import PolicyNetwork
from .policy_skill import PolicySkill, TaskSpaceGains
from .skill import Skill


@dataclasses.dataclass(frozen=True)
class ReturnHomeConfig:
    # The fallback's ee PD toward the home ee (straight across the table) and null-space PD toward
    # q_home: a pure joint-space PD from a stretched arm dips the ee or the links through the
    # constraints, and the AtacomLayer then stalls it.
    gains: TaskSpaceGains = TaskSpaceGains(kp=36.0, kd=12.0, null_kp=16.0, null_kd=8.0)
    home_tolerance: float = 0.05  # [m] done with the ee this close to its home position (SPEC section 11)


class ReturnHomeSkill(PolicySkill):
    """Action toward q_home: the trained home policy if given, else a PD in acceleration that moves
    the ee straight to its home position at the desired height, with a PD toward q_home in the null
    space, mapped through the AtacomLayer (which keeps the ee on the table and the links up on the
    way). ``done`` when the ee is within ``home_tolerance`` of home.

    .. pydrake_system::

        name: ReturnHomeSkill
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
        config: ReturnHomeConfig = ReturnHomeConfig(),
        *,
        policy: PolicyNetwork | None = None,
        atacom: AtacomConfig = AtacomConfig(),
        name: str = "return_home_skill",
    ):
        super().__init__(Skill.HOME, kind, control_period, policy=policy, atacom=atacom, gains=config.gains, name=name)
        self.config = config
        self._home_ee = self.kinematics.ee_position(self.kinematics.spec.q_home)[:2]

    @property
    def home_ee(self) -> np.ndarray:
        return self._home_ee.copy()

    def fallback(self, memory, steps, s):
        return memory, steps + 1, self.ee_action(s, self._home_ee)

    def finished(self, memory, steps, s):
        return bool(np.linalg.norm(self.view.ee(s) - self._home_ee) <= self.config.home_tolerance)
