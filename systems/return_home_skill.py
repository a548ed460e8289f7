"""ReturnHomeSkill: brings the arm back to q_home through the AtacomLayer."""

import dataclasses
import math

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
    # [rad] With some joint farther than this from q_home (a game's long strikes leave the arm
    # stretched, on another branch of its IK), the ee approach reconfigures the arm through the
    # null space against the AtacomLayer's joint bounds and can stall there; the skill then moves
    # the joints straight to q_home (gains ``null_kp``, ``null_kd``), holding only the ee height
    # (``kp``, ``kd``), until every joint is within ``joint_space_within``. None: never.
    joint_space_beyond: float | None = 1.0
    joint_space_within: float = 0.3  # [rad]

    def __post_init__(self):
        if not (math.isfinite(self.home_tolerance) and self.home_tolerance > 0.0):
            raise ValueError(f"home_tolerance must be finite and > 0 [m], got {self.home_tolerance!r}")
        within = self.joint_space_within
        if not (math.isfinite(within) and within > 0.0):
            raise ValueError(f"joint_space_within must be finite and > 0 [rad], got {within!r}")
        beyond = self.joint_space_beyond
        if beyond is not None and not (math.isfinite(beyond) and beyond > within):
            raise ValueError(
                f"joint_space_beyond must be None or finite and above joint_space_within ({within} rad), got {beyond!r}"
            )


class ReturnHomeSkill(PolicySkill):
    """Action toward q_home: the trained home policy if given, else a PD in acceleration that moves
    the ee straight to its home position at the desired height, with a PD toward q_home in the null
    space, mapped through the AtacomLayer (which keeps the ee on the table and the links up on the
    way). From an arm far from q_home in joint space (``ReturnHomeConfig.joint_space_beyond``) it
    moves the joints straight to q_home instead, holding the ee height, policy or not. ``done``
    when the ee is within ``home_tolerance`` of home.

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

    def act(self, memory, steps, s):
        c = self.config
        joint_space = False
        if c.joint_space_beyond is not None:
            off = float(np.max(np.abs(self.view.q(s) - self.kinematics.spec.q_home)))
            # hysteresis (memory[0]: the joint-space mode), so that the two ways do not alternate
            joint_space = off > (c.joint_space_within if memory[0] > 0.5 else c.joint_space_beyond)
        memory = np.array([1.0 if joint_space else 0.0])
        if joint_space:
            # the residual policy was trained on the ee approach, so it is left out here
            return memory, steps + 1, self.joint_space_action(s)
        return super().act(memory, steps, s)

    def joint_space_action(self, s) -> np.ndarray:
        """The action of a PD moving the joints straight toward q_home, projected off the ee's
        vertical row, which a PD holds at the desired height (the planar arm's ee has no height to
        hold)."""
        k, g = self.kinematics, self.gains
        q, dq = self.view.q(s), self.view.dq(s)
        u = g.null_kp * (k.spec.q_home - q) - g.null_kd * dq
        if k.n == 7:
            p, J, b, *_ = k.task_kinematics(q, dq)
            Jz = J[2:3]
            Jz_pinv = np.linalg.pinv(Jz)
            a_z = g.kp * (k.spec.ee_height - p[2]) - g.kd * float(J[2] @ dq)
            u = Jz_pinv[:, 0] * (a_z - b[2]) + (self._eye - Jz_pinv @ Jz) @ u
        return self.joint_action(s, u)

    def fallback(self, memory, steps, s):
        return memory, steps + 1, self.ee_action(s, self._home_ee)

    def finished(self, memory, steps, s):
        return bool(np.linalg.norm(self.view.ee(s) - self._home_ee) <= self.config.home_tolerance)
