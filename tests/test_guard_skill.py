"""The guard skill: where it stands, that it gets there, and when the game agent uses it."""

import dataclasses

import numpy as np
import pytest
from conftest import play_the_game_agent

from airhockey.diagrams.harness.skill_rig import MakeSkillRig
from airhockey.diagrams.hierarchical_agent import HierarchicalAgentConfig
from airhockey.diagrams.scenario import load_scenario
from airhockey.diagrams.skills import MakeSkill
from airhockey.systems.guard_skill import GuardConfig, guard_point
from airhockey.systems.noise_injector import NoiseModel
from airhockey.systems.robot_frame import BASE_X
from airhockey.systems.skill import Skill

GOAL = np.array([BASE_X - 0.974, 0.0])  # our goal's centre in R
SHIPPED = HierarchicalAgentConfig()
# The game agent's rules with guard turned on (it ships off)
GUARDED = dataclasses.replace(SHIPPED.rules, allowed=(*SHIPPED.rules.allowed, "guard"))


@pytest.mark.parametrize("puck", [(2.0, 0.0), (1.9, 0.4), (1.5, -0.45), (2.3, -0.1)])
def test_the_guard_point_lies_on_the_line_from_our_goal_to_the_puck(puck):
    point = guard_point(puck)
    to_puck, to_point = np.subtract(puck, GOAL), point - GOAL
    assert np.linalg.norm(to_point) == pytest.approx(GuardConfig().radius)
    assert abs(to_puck[0] * to_point[1] - to_puck[1] * to_point[0]) < 1e-9  # collinear
    assert to_point @ to_puck > 0  # toward the puck, not behind the goal


def test_the_guard_point_is_clipped_and_straight_out_for_a_puck_level_with_the_goal():
    wide = guard_point((0.7, 0.5), GuardConfig(radius=0.3, max_offset=0.1))
    assert wide[1] == pytest.approx(0.1)
    assert guard_point(GOAL + [0.0, 0.3]) == pytest.approx(GOAL + [GuardConfig().radius, 0.0])


@pytest.mark.parametrize(
    "fields,message",
    [({"radius": 0.0}, "radius"), ({"radius": 0.6}, "under 0.5"), ({"max_offset": float("nan")}, "max_offset")],
)
def test_guard_config_rejects_bad_values(fields, message):
    with pytest.raises(ValueError, match=message):
        GuardConfig(**fields)


def test_the_guard_skill_needs_the_switcher_s_rules():
    with pytest.raises(ValueError, match="needs the switcher's rules"):
        MakeSkill(Skill.GUARD, "iiwa", 0.02)


@pytest.mark.parametrize("puck_t", [(0.5, 0.35), (0.3, -0.4)])
def test_guard_moves_the_ee_onto_the_puck_s_line_and_holds_it_there(puck_t):
    """From home, with the puck at rest on the opponent's half (T) and noise on, the ee is within
    2 cm of the guard point after 1.5 s and stays there, with no violation; guard is not done."""
    rig = MakeSkillRig(load_scenario("iiwa"), "guard", noise=NoiseModel(), rules=GUARDED)
    rig.reset(0, puck_state=[*puck_t, 0.0, 0.0, 0.0, 0.0])
    target = guard_point(np.array(puck_t) + [BASE_X, 0.0])
    start = rig.world.ee_position(rig.simulation.context, "home")[:2]
    assert np.linalg.norm(start - target) > 0.07  # home is off the guard point
    errors = []
    for k in range(100):
        rig.simulation.step({})
        if k >= 75:
            errors.append(np.linalg.norm(rig.world.ee_position(rig.simulation.context, "home")[:2] - target))
    assert max(errors) < 0.02, max(errors)
    assert not rig.done()
    violations = rig.chain.constraint_report(rig.simulation.context).violation_steps
    assert not any(violations.values()), violations


def play_agent_with_puck_at_rest(puck_t, config, steps):
    """(skills used, last ee xy in R) of the agent (``config``) in the single-iiwa world (noise
    off) with the puck at rest at T ``puck_t``."""
    used = []
    world, sim, _ = play_the_game_agent(
        [*puck_t, 0.0, 0.0, 0.0, 0.0], config, steps, lambda world, sim, agent: used.append(agent.active_skill)
    )
    return used, world.ee_position(sim.context, "home")[:2]


def test_with_guard_on_the_agent_guards_while_the_puck_lies_on_the_opponent_s_half():
    """With "guard" allowed the agent leaves home for the guard point; the shipped agent (guard
    off) stays at home."""
    puck_t = (0.45, 0.3)
    used, ee = play_agent_with_puck_at_rest(puck_t, HierarchicalAgentConfig(rules=GUARDED), 100)
    assert used[-1] == Skill.GUARD and used.count(Skill.GUARD) > 80
    assert np.linalg.norm(ee - guard_point(np.array(puck_t) + [BASE_X, 0.0])) < 0.02
    assert "guard" not in SHIPPED.rules.allowed
    used, ee = play_agent_with_puck_at_rest(puck_t, SHIPPED, 100)
    assert set(used) == {Skill.HOME}
    assert np.linalg.norm(ee - [0.65, 0.0]) < 0.02
