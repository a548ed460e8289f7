"""TaskSwitcher: RL3 Polimi's geometric rules for the next skill, and when a skill is done."""

import dataclasses
import math

import numpy as np
from pydrake.systems.framework import BasicVector, LeafSystem

from .observation_builder import agent_state_layout
from .robot_frame import BASE_X
from .skill import Skill
from .table_geometry import TableGeometry
from .tickets import untimed


@dataclasses.dataclass(frozen=True)
class SwitcherRules:
    """Every threshold of SPEC section 11's switcher (robot frame R, SI units)."""

    home_x: float = 1.36  # puck at x >= this (the opponent's side, far away): go home
    # On: a puck approaching faster than ``fast_speed`` starts the fast-approach skill at once,
    # wherever it is. With home first (SPEC section 11's order, off) the defend task's pucks, which
    # start at T x 0.29-0.65 (R 1.80-2.16), got defend only once past R x 1.36, and a 2.5 m/s puck
    # reached the catch line about 0.2 s later: too soon for the mallet to get there from home
    # when the puck ran near a long rim (a 0.38 m move at a peak 1.7 m/s). The defend and
    # counter-attack tasks' agents turn it on (HierarchicalAgentConfig.for_task); the whole agent
    # keeps it off: in the report's 10 games against the baseline it lost games 1 and 9 (0-1, our
    # agent away), which it draws with the rule's order.
    fast_approach_beyond_home_x: bool = False
    fast_speed: float = 0.3  # approaching faster than this: the fast-approach skill
    fast_approach_skill: str = "counter_attack"  # or "defend", or "hit" (which meets a moving puck)
    slow_away_speed: float = 0.2  # moving away slower than this: hit or prepare
    # A puck moving away faster than that which will still come to rest on our half (its free
    # slide's end, x + v_x / damping_rate, short of ``home_x``) is attacked too, instead of
    # waited for at home. None: off (SPEC section 11's rules); the game agent turns it on with
    # the free slide's decay, 0.5 1/s (SPEC section 2).
    slowing_damping_rate: float | None = None  # [1/s]
    wall_clearance: float = 0.068  # closer to a long wall or our short wall: prepare, not hit
    defend_done_speed: float = 0.2  # defend / counter-attack are done below this puck speed
    # The contact flag ends defend (DefendConfig.done_on_contact, which must agree); it always
    # ends counter-attack
    defend_done_on_contact: bool = False
    home_tolerance: float = 0.05  # home is done with the ee this close to its home position
    # Skills the switcher may propose (names of Skill); any other proposal becomes home. A task's
    # evaluation restricts the agent to that task's skills (the challenge scores one task at a time).
    # Where the puck is the opponent's (beyond ``home_x``, or leaving fast) the rules propose guard,
    # which SPEC section 11's agent does not have: without "guard" here the arm goes home there.
    allowed: tuple = ("home", "hit", "prepare", "defend", "counter_attack")
    # (x_min, x_max, half_width) in R, or empty: where the rules would hit a puck lying outside
    # this region, prepare it instead (the prepare task's agent, which has no hit skill: a wall
    # puck with room for a hit but outside the hit region is moved in, one inside is left alone)
    prepare_outside: tuple = ()
    # (x_max, |y| min) in R, or empty: a puck in one of our back corners (x below x_max, |y| above
    # the other), or sliding to rest there (with ``slowing_damping_rate``), is prepared, not hit.
    # The mallet cannot get behind it for a strike at the goal, and the clipped strike drove such
    # pucks into the corner, where no push moves them (the 15 s fault). An option, off: with it
    # the game agent gave more faults away than the jams did, likely through the prepare skill's
    # slow pushes there (docs/game_tactics.md).
    back_corner: tuple = ()

    def __post_init__(self):
        if self.fast_approach_skill not in ("counter_attack", "defend", "hit"):
            raise ValueError(
                f"fast_approach_skill must be 'counter_attack', 'defend' or 'hit', got {self.fast_approach_skill!r}"
            )
        unknown = set(self.allowed) - {skill.name.lower() for skill in Skill}
        if unknown or "home" not in self.allowed:
            raise ValueError(f"allowed must name skills (and include home), got {self.allowed!r}")
        if self.prepare_outside and not (
            len(self.prepare_outside) == 3
            and all(math.isfinite(v) for v in self.prepare_outside)
            and self.prepare_outside[0] < self.prepare_outside[1]
            and self.prepare_outside[2] > 0
        ):
            raise ValueError(
                f"prepare_outside must be (x_min, x_max, half_width) with x_min < x_max and "
                f"half_width > 0, got {self.prepare_outside!r}"
            )
        if self.back_corner and not (
            len(self.back_corner) == 2
            and all(math.isfinite(v) for v in self.back_corner)
            and self.back_corner[0] > 0
            and self.back_corner[1] >= 0
        ):
            raise ValueError(f"back_corner must be (x_max > 0, |y| min >= 0) or empty, got {self.back_corner!r}")
        if self.slowing_damping_rate is not None and not (
            math.isfinite(self.slowing_damping_rate) and self.slowing_damping_rate > 0
        ):
            raise ValueError(f"slowing_damping_rate must be None or finite and > 0, got {self.slowing_damping_rate!r}")
        for name in (
            "home_x",
            "fast_speed",
            "slow_away_speed",
            "wall_clearance",
            "defend_done_speed",
            "home_tolerance",
        ):
            if not (math.isfinite(getattr(self, name)) and getattr(self, name) >= 0):
                raise ValueError(f"{name} must be finite and >= 0, got {getattr(self, name)!r}")


def propose(rules: SwitcherRules, puck_xy, puck_v, table: TableGeometry = TableGeometry()) -> Skill:
    """The skill the rules pick for a puck at ``puck_xy`` moving with ``puck_v`` (robot frame),
    home when that skill is not ``allowed`` (after ``prepare_outside``; guard, where the puck is
    the opponent's, becomes home unless allowed)."""
    skill = _propose(rules, puck_xy, puck_v, table)
    if skill == Skill.HIT and rules.prepare_outside:
        x_min, x_max, half_width = rules.prepare_outside
        if not (x_min < puck_xy[0] <= x_max and abs(puck_xy[1]) < half_width):
            skill = Skill.PREPARE
    return skill if skill.name.lower() in rules.allowed else Skill.HOME


def _propose(rules: SwitcherRules, puck_xy, puck_v, table: TableGeometry) -> Skill:
    x, y = float(puck_xy[0]), float(puck_xy[1])
    vx, vy = float(puck_v[0]), float(puck_v[1])
    speed = math.hypot(vx, vy)
    approaching = vx < 0.0  # toward our goal, at the small-x end of R
    if x >= rules.home_x and not (rules.fast_approach_beyond_home_x and approaching and speed > rules.fast_speed):
        return Skill.GUARD
    room = (
        table.half_width - abs(y) >= rules.wall_clearance and x - (BASE_X - table.half_length) >= rules.wall_clearance
    )
    if rules.back_corner and _in_back_corner(rules, x, y, vx, vy, table):
        room = False
    if approaching and speed > rules.fast_speed:
        return Skill[rules.fast_approach_skill.upper()]
    if approaching or speed < rules.slow_away_speed:
        return Skill.HIT if room else Skill.PREPARE
    if rules.slowing_damping_rate is not None and x + vx / rules.slowing_damping_rate < rules.home_x:
        return Skill.HIT if room else Skill.PREPARE
    return Skill.GUARD


def _in_back_corner(rules: SwitcherRules, x: float, y: float, vx: float, vy: float, table: TableGeometry) -> bool:
    """Whether the puck lies in a back corner (``rules.back_corner``), or with
    ``slowing_damping_rate`` will come to rest there (its free slide's end, kept on the table)."""
    x_max, y_min = rules.back_corner
    points = [(x, y)]
    k = rules.slowing_damping_rate
    if k is not None:
        end_x = max(x + vx / k, BASE_X - table.half_length + table.puck_radius)
        wall = table.half_width - table.puck_radius
        points.append((end_x, float(np.clip(y + vy / k, -wall, wall))))
    return any(px < x_max and abs(py) > y_min for px, py in points)


def guard_done(rules: SwitcherRules, puck_xy, puck_v, table: TableGeometry = TableGeometry()) -> bool:
    """Whether guard has finished: the rules no longer propose it (guarding has no end of its own)."""
    return propose(rules, puck_xy, puck_v, table) != Skill.GUARD


def skill_done(
    rules: SwitcherRules,
    skill: Skill,
    *,
    puck_v,
    contact: bool,
    ee_xy,
    home_ee_xy,
    puck_xy=None,
    table: TableGeometry = TableGeometry(),
) -> bool:
    """Whether ``skill`` has finished (SPEC section 11); guard (which needs ``puck_xy``) when the
    rules no longer propose it."""
    if skill == Skill.GUARD:
        if puck_xy is None:
            raise ValueError("skill_done(GUARD) needs puck_xy: guard ends when the rules stop proposing it")
        return guard_done(rules, puck_xy, puck_v, table)
    if skill in (Skill.DEFEND, Skill.COUNTER_ATTACK):
        contact = contact and (skill == Skill.COUNTER_ATTACK or rules.defend_done_on_contact)
        return bool(contact or puck_v[0] > 0.0 or math.hypot(puck_v[0], puck_v[1]) < rules.defend_done_speed)
    if skill in (Skill.HIT, Skill.PREPARE):
        return bool(contact)
    return math.hypot(ee_xy[0] - home_ee_xy[0], ee_xy[1] - home_ee_xy[1]) <= rules.home_tolerance


class TaskSwitcher(LeafSystem):
    """Proposes the next skill and tells which skills are done, from the agent state.

    Input ``agent_state`` is the ObservationBuilder's unscaled state (``agent_state_raw``:
    puck position and velocity, joints, ee position and velocity, contact flag). Outputs:
    ``proposal`` ([Skill]) and ``done`` (one 0/1 entry per Skill, in Skill order). Stateless: the
    rules are a pure function of the current state.

    .. pydrake_system::

        name: TaskSwitcher
        input_ports:
        - agent_state
        output_ports:
        - proposal
        - done
    """

    def __init__(
        self,
        num_joints: int,
        home_ee_xy,
        rules: SwitcherRules = SwitcherRules(),
        table: TableGeometry = TableGeometry(),
        name: str = "task_switcher",
    ):
        super().__init__()
        self.set_name(name)
        self._rules = rules
        self._table = table
        self._home = np.asarray(home_ee_xy, float)
        layout = agent_state_layout(num_joints)
        self._ee = slice(layout.index("ee_x"), layout.index("ee_y") + 1)
        self._contact = layout.index("collision")
        self._state_port = self.DeclareVectorInputPort("agent_state", len(layout))
        self.DeclareVectorOutputPort("proposal", 1, self._CalcProposal, prerequisites_of_calc=untimed(self))
        self.DeclareVectorOutputPort("done", len(Skill), self._CalcDone, prerequisites_of_calc=untimed(self))

    def _CalcProposal(self, context, output: BasicVector):
        s = self._state_port.Eval(context)
        output.SetFromVector([float(propose(self._rules, s[0:2], s[2:4], self._table))])

    def _CalcDone(self, context, output: BasicVector):
        s = self._state_port.Eval(context)
        done = [
            skill_done(
                self._rules,
                skill,
                puck_xy=s[0:2],
                table=self._table,
                puck_v=s[2:4],
                contact=s[self._contact] > 0.5,
                ee_xy=s[self._ee],
                home_ee_xy=self._home,
            )
            for skill in Skill
        ]
        output.SetFromVector(np.array(done, float))
