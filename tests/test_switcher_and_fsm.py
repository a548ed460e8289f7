"""TaskSwitcher rules and the SkillFsm transitions (SPEC section 11), as tables."""

import dataclasses

import numpy as np
import pytest
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder

from airhockey.systems.skill import Skill
from airhockey.systems.skill_controller import SkillController
from airhockey.systems.skill_fsm import SkillFsm, done_port_name, next_skill
from airhockey.systems.task_switcher import SwitcherRules, TaskSwitcher, propose, skill_done

H, HIT, P, D, C, G = Skill.HOME, Skill.HIT, Skill.PREPARE, Skill.DEFEND, Skill.COUNTER_ATTACK, Skill.GUARD
RULES = SwitcherRules()

# Robot frame: our short rim at x = 0.536, the long rims at |y| = 0.519.
PROPOSALS = [
    # (x, y, vx, vy, expected, why)
    (1.40, 0.0, -0.2, 0.0, H, "puck beyond x = 1.36: home, unless approaching fast"),
    (1.40, 0.0, 0.2, 0.0, H, "beyond x = 1.36, moving away"),
    (1.40, 0.0, -1.0, 0.0, H, "beyond x = 1.36, approaching faster than 0.3 (SPEC's order)"),
    (1.36, 0.0, 0.0, 0.0, H, "exactly at 1.36"),
    (1.20, 0.0, -0.5, 0.0, C, "approaching faster than 0.3"),
    (1.20, 0.0, -0.25, 0.2, C, "speed 0.32 counts, not just x"),
    (1.00, 0.1, -0.2, 0.0, HIT, "approaching slowly, room around it"),
    (1.00, 0.46, -0.2, 0.0, P, "approaching slowly, 5.9 cm from a long wall"),
    (0.59, 0.0, -0.1, 0.0, P, "approaching slowly, 5.4 cm from our short wall"),
    (1.00, 0.0, 0.1, 0.0, HIT, "moving away slower than 0.2"),
    (1.00, -0.47, 0.1, 0.0, P, "moving away slowly, at a long wall"),
    (1.00, 0.0, 0.0, 0.0, HIT, "at rest"),
    (1.00, 0.0, 0.5, 0.0, H, "moving away fast"),
    (1.00, 0.0, 0.15, 0.15, H, "moving away at 0.21"),
]


@pytest.mark.parametrize("x,y,vx,vy,expected,why", PROPOSALS, ids=[p[-1] for p in PROPOSALS])
def test_switcher_rules(x, y, vx, vy, expected, why):
    assert propose(RULES, [x, y], [vx, vy]) == expected


def test_fast_approach_skill_is_a_parameter():
    assert propose(SwitcherRules(fast_approach_skill="defend"), [1.0, 0.0], [-1.0, 0.0]) == D
    with pytest.raises(ValueError, match="fast_approach_skill"):
        SwitcherRules(fast_approach_skill="attack")


def test_a_fast_approaching_puck_beyond_home_x_starts_the_fast_skill_at_once():
    from airhockey.diagrams.hierarchical_agent import HierarchicalAgentConfig

    far = [1.9, 0.3]
    early = SwitcherRules(fast_approach_beyond_home_x=True)
    assert propose(early, far, [-2.5, 0.0]) == C
    assert propose(RULES, far, [-2.5, 0.0]) == H  # SPEC's order, the default (and the whole agent's)
    assert propose(early, far, [-0.2, 0.0]) == H  # slow
    assert propose(early, far, [2.5, 0.0]) == H  # moving away
    assert HierarchicalAgentConfig.for_task("defend").rules.fast_approach_beyond_home_x
    assert HierarchicalAgentConfig.for_task("counter_attack").rules.fast_approach_beyond_home_x
    assert not HierarchicalAgentConfig.for_task(None).rules.fast_approach_beyond_home_x


def test_a_puck_sliding_away_that_will_stop_on_our_half_is_attacked_with_the_game_rule():
    game = SwitcherRules(slowing_damping_rate=0.5)
    assert propose(RULES, [1.00, 0.0], [0.15, 0.15]) == H  # SPEC section 11's rules wait at home
    assert propose(game, [1.00, 0.0], [0.15, 0.15]) == HIT  # comes to rest at x = 1.30 < 1.36
    assert propose(game, [1.00, 0.47], [0.15, 0.0]) == P  # the same at a long wall: prepare
    assert propose(game, [1.00, 0.0], [0.5, 0.0]) == H  # would slide on to x = 2.0: the opponent's
    assert propose(game, [1.20, 0.0], [0.1, 0.0]) == HIT  # slower than 0.2: hit either way
    with pytest.raises(ValueError, match="slowing_damping_rate"):
        SwitcherRules(slowing_damping_rate=0.0)


GUARDED = SwitcherRules(slowing_damping_rate=0.5, allowed=(*SwitcherRules().allowed, "guard"))


def test_with_guard_allowed_the_rules_guard_where_spec_s_rules_go_home():
    """With "guard" allowed the switcher proposes guard where the puck is the opponent's (beyond
    home_x, or leaving fast); everywhere else it proposes what the rules without it do. Every
    shipped agent (tasks' and game's) goes home there."""
    from airhockey.diagrams.hierarchical_agent import HierarchicalAgentConfig

    unguarded = SwitcherRules(slowing_damping_rate=GUARDED.slowing_damping_rate)
    for x, y, vx, vy, _, _ in PROPOSALS:
        expected = propose(unguarded, [x, y], [vx, vy])
        assert propose(GUARDED, [x, y], [vx, vy]) == (G if expected == H else expected), (x, y, vx, vy)
    assert propose(GUARDED, [1.00, 0.0], [0.5, 0.0]) == G  # slides on past the centre line
    for task in (None, "hit", "defend", "prepare", "counter_attack", "home"):
        rules = HierarchicalAgentConfig.for_task(task).rules
        assert propose(rules, [1.8, 0.2], [0.0, 0.0]) == H, task


@pytest.mark.parametrize(
    "puck_xy,puck_v,done",
    [
        ((1.8, 0.2), (0.0, 0.0), False),  # the opponent's puck: guard on
        ((1.0, 0.0), (0.8, 0.0), False),  # leaving fast
        ((1.2, 0.1), (0.0, 0.0), True),  # at rest on our half: the hit's
        ((1.8, 0.2), (-1.0, 0.0), False),  # fast, but beyond home_x (SPEC's order): still guard
        ((1.2, 0.1), (-1.0, 0.0), True),  # fast toward us on our half: counter-attack's
    ],
)
def test_guard_is_done_when_the_rules_stop_proposing_it(puck_xy, puck_v, done):
    home = np.array([0.65, 0.0])
    kw = dict(puck_v=puck_v, contact=False, ee_xy=home, home_ee_xy=home)
    assert skill_done(GUARDED, G, puck_xy=puck_xy, **kw) == done
    assert skill_done(RULES, G, puck_xy=puck_xy, **kw)  # never proposed without "guard" allowed
    with pytest.raises(ValueError, match="needs puck_xy"):
        skill_done(GUARDED, G, **kw)


def test_the_back_corner_rule_prepares_a_puck_in_or_sliding_into_a_back_corner():
    """With ``back_corner`` (R x < 0.71, |y| > 0.30) a puck in our back corners, or whose slide
    ends there, is prepared although SPEC section 11's wall clearance leaves room for a hit;
    elsewhere in the back band it is hit as before. No shipped agent has the rule."""
    from airhockey.diagrams.hierarchical_agent import HierarchicalAgentConfig

    spec = SwitcherRules(slowing_damping_rate=0.5)
    game = dataclasses.replace(spec, back_corner=(0.71, 0.30))
    drifting, sliding = ([0.63, 0.447], [-0.06, 0.0]), ([0.72, -0.42], [-0.15, -0.03])
    assert propose(spec, *drifting) == HIT and propose(game, *drifting) == P
    assert propose(spec, *sliding) == HIT and propose(game, *sliding) == P  # comes to rest in the corner
    assert propose(game, [0.72, -0.42], [0.0, 0.0]) == HIT  # at rest just outside it
    assert propose(game, [0.63, 0.10], [0.0, 0.0]) == HIT  # the back band's middle
    for task in (None, "hit", "defend", "prepare", "counter_attack", "home"):
        assert HierarchicalAgentConfig.for_task(task).rules.back_corner == ()
    for bad in ((0.71,), (0.71, -0.1), (float("nan"), 0.3)):
        with pytest.raises(ValueError, match="back_corner"):
            SwitcherRules(back_corner=bad)


def test_thresholds_are_parameters():
    assert propose(SwitcherRules(home_x=1.0), [1.1, 0.0], [0.0, 0.0]) == H
    assert propose(SwitcherRules(fast_speed=1.0), [1.0, 0.0], [-0.5, 0.0]) == HIT
    assert propose(SwitcherRules(wall_clearance=0.01), [1.0, 0.46], [-0.2, 0.0]) == HIT


DONE = [
    # (skill, puck v, contact, ee offset from home, done)
    (D, (-1.0, 0.0), True, 0.3, False),  # the contact flag alone: not yet (defend_done_on_contact)
    (D, (0.5, 0.0), False, 0.3, True),  # moving away
    (D, (-0.1, 0.1), False, 0.3, True),  # slower than 0.2
    (D, (-1.0, 0.0), False, 0.3, False),
    (C, (-1.0, 0.0), True, 0.3, True),
    (C, (-1.0, 0.0), False, 0.3, False),
    (HIT, (0.0, 0.0), True, 0.3, True),
    (HIT, (0.0, 0.0), False, 0.3, False),
    (P, (0.0, 0.0), True, 0.3, True),
    (H, (0.0, 0.0), False, 0.04, True),
    (H, (0.0, 0.0), False, 0.06, False),
]


def test_a_task_without_the_hit_skill_prepares_the_pucks_the_rules_would_hit():
    """A resting puck at |y| = 0.42 has room for a hit (6.8 cm from the wall) but lies outside the
    hit region: the prepare task's agent prepares it instead of waiting at home; one inside the
    region stays put."""
    from airhockey.diagrams.hierarchical_agent import HierarchicalAgentConfig

    puck, still = [1.0, 0.42], [0.0, 0.0]
    assert propose(RULES, puck, still) == HIT
    assert propose(HierarchicalAgentConfig.for_task("prepare").rules, puck, still) == Skill.PREPARE
    assert propose(HierarchicalAgentConfig.for_task("hit").rules, puck, still) == HIT
    assert propose(HierarchicalAgentConfig.for_task("prepare").rules, [1.0, 0.2], still) == H
    assert propose(SwitcherRules(allowed=("home", "prepare")), puck, still) == H  # without the region: home
    with pytest.raises(ValueError, match="prepare_outside"):
        SwitcherRules(prepare_outside=(1.3, 0.7, 0.39))


def test_the_hit_task_meets_a_fast_approaching_puck_with_the_hit_skill():
    """The hit task's agent has no counter-attack: a puck approaching faster than the switch speed
    goes to the hit skill (which meets moving pucks) instead of leaving the arm at home; the whole
    agent keeps counter-attack and the defend task defend."""
    from airhockey.diagrams.hierarchical_agent import HierarchicalAgentConfig

    puck, fast = [1.0, 0.1], [-0.45, 0.1]
    assert propose(HierarchicalAgentConfig.for_task("hit").rules, puck, fast) == HIT
    assert propose(HierarchicalAgentConfig.for_task(None).rules, puck, fast) == C
    assert propose(HierarchicalAgentConfig.for_task("defend").rules, puck, fast) == D
    assert propose(SwitcherRules(fast_approach_skill="hit"), puck, fast) == HIT


def test_the_contact_flag_ends_defend_only_when_the_rules_say_so():
    home = np.array([0.65, 0.0])
    on = SwitcherRules(defend_done_on_contact=True)
    assert skill_done(on, D, puck_v=(-1.0, 0.0), contact=True, ee_xy=home, home_ee_xy=home)
    assert not skill_done(on, D, puck_v=(-1.0, 0.0), contact=False, ee_xy=home, home_ee_xy=home)
    # the skill's own rule agrees with the switcher's by default
    from airhockey.systems.counter_attack_skill import CounterAttackConfig
    from airhockey.systems.defend_skill import DefendConfig

    assert DefendConfig().done_on_contact == SwitcherRules().defend_done_on_contact
    assert CounterAttackConfig().done_on_contact
    from airhockey.diagrams.hierarchical_agent import HierarchicalAgentConfig

    with pytest.raises(ValueError, match="must agree"):
        HierarchicalAgentConfig(rules=on)


@pytest.mark.parametrize("skill,v,contact,offset,done", DONE)
def test_done_rules(skill, v, contact, offset, done):
    home = np.array([0.65, 0.0])
    assert skill_done(RULES, skill, puck_v=v, contact=contact, ee_xy=home + [offset, 0.0], home_ee_xy=home) == done


TRANSITIONS = [
    # (current, proposal, done, next)
    (H, HIT, True, HIT),  # from home any skill may start
    (H, P, True, P),
    (H, C, True, C),
    (H, HIT, False, H),  # the arm is not home yet
    (H, C, False, C),  # ... but a fast puck does not wait
    (H, D, False, D),
    (HIT, P, False, HIT),  # a running skill keeps the robot
    (HIT, P, True, H),  # no skill-to-skill jump: home in between
    (HIT, C, True, H),
    (C, HIT, True, H),
    (D, P, True, H),
    (HIT, HIT, True, HIT),  # the same skill may follow itself
    (P, H, True, H),
    (H, G, True, G),  # guarding starts from home
    (H, G, False, H),
    (HIT, G, True, H),  # after a strike, home first
    (G, C, False, C),  # a fast puck does not wait for guard either
    (G, D, True, D),
    (G, HIT, True, HIT),  # guard is home's stance: any skill may follow it
    (G, P, True, P),
    (G, H, True, H),
    (G, G, True, G),
    (G, HIT, False, G),
]


@pytest.mark.parametrize("current,proposal,done,expected", TRANSITIONS)
def test_fsm_transitions(current, proposal, done, expected):
    assert next_skill(current, proposal, done) == expected


def test_no_sequence_jumps_between_skills():
    """Any skill starts only from Home or Guard, and Guard only from Home: every other change goes
    through Home."""
    rng = np.random.default_rng(0)
    current = H
    seen = set()
    for _ in range(2000):
        nxt = next_skill(current, Skill(int(rng.integers(len(Skill)))), bool(rng.random() < 0.5))
        assert current in (H, G) or nxt in (current, H)
        assert nxt != G or current in (H, G)
        seen.add((current, nxt))
        current = nxt
    assert {(G, D), (G, C), (G, HIT), (H, G)} <= seen


def test_fsm_system_steps_in_a_diagram():
    builder = DiagramBuilder()
    fsm = builder.AddSystem(SkillFsm(0.02))
    builder.ExportInput(fsm.GetInputPort("proposal"), "proposal")
    for skill in Skill:
        builder.ExportInput(fsm.GetInputPort(done_port_name(skill)), done_port_name(skill))
    diagram = builder.Build()
    simulator = Simulator(diagram)
    context = simulator.get_mutable_context()
    seen = []
    script = [(HIT, H), (HIT, HIT), (P, None), (P, HIT), (P, H), (P, P)]  # (proposal, done skill)
    for k, (proposal, finished) in enumerate(script):
        diagram.GetInputPort("proposal").FixValue(context, [float(proposal)])
        for skill in Skill:
            diagram.GetInputPort(done_port_name(skill)).FixValue(context, [float(skill == finished)])
        seen.append(Skill(int(fsm.GetOutputPort("active_skill").Eval(fsm.GetMyContextFromRoot(context))[0])))
        simulator.AdvanceTo((k + 1) * 0.02)
    assert seen == [HIT, HIT, HIT, H, P, P]
    fsm.Reset(fsm.GetMyMutableContextFromRoot(context))
    assert fsm.current(fsm.GetMyContextFromRoot(context)) == H


def test_switcher_system_reads_the_agent_state():
    from airhockey.systems.observation_builder import agent_state_layout

    switcher = TaskSwitcher(7, [0.65, 0.0])
    context = switcher.CreateDefaultContext()
    state = np.zeros(len(agent_state_layout(7)))
    state[0:4] = [1.0, 0.0, -1.0, 0.0]  # fast approach
    state[-5:-3] = [0.65, 0.0]  # ee at home
    switcher.GetInputPort("agent_state").FixValue(context, state)
    assert switcher.GetOutputPort("proposal").Eval(context)[0] == C
    done = switcher.GetOutputPort("done").Eval(context)
    assert done[int(H)] == 1 and done[int(HIT)] == 0 and done[int(C)] == 0


class CountingSkill(SkillController):
    """Counts its steps; done at 3."""

    def __init__(self):
        super().__init__(
            HIT,
            num_joints=7,
            output_name="ee_target",
            output_size=2,
            memory_size=1,
            control_period=0.02,
            name="counting_skill",
        )

    def start(self, s):
        return np.zeros(1)

    def act(self, memory, steps, s):
        return memory + 1.0, steps + 1, np.zeros(2)

    def idle_output(self, s):
        return np.zeros(2)

    def finished(self, memory, steps, s):
        return bool(memory[0] >= 3)


@pytest.mark.parametrize("with_fsm", [True, False])
def test_a_finished_skill_that_the_fsm_keeps_starts_afresh(with_fsm):
    """The FSM keeps a finished skill when the switcher proposes it again (HIT -> HIT); the skill
    then starts over from ``start``, not on from its finished memory. Without an FSM (a training
    rig) it carries on: the episode decides when it ends."""
    skill = CountingSkill()
    context = skill.CreateDefaultContext()
    skill.GetInputPort("agent_state").FixValue(context, np.zeros(skill.view.size))
    if with_fsm:
        skill.GetInputPort("active_skill").FixValue(context, [float(HIT)])
    simulator = Simulator(skill, context)
    counts, done = [], []
    for k in range(7):
        simulator.AdvanceTo((k + 1) * 0.02)
        counts.append(int(skill.memory(context)[0]))
        done.append(bool(skill.GetOutputPort("done").Eval(context)[0] > 0.5))
    if with_fsm:
        assert counts == [1, 2, 3, 1, 2, 3, 1], counts
        assert done == [False, False, True, False, False, True, False]
    else:
        assert counts == [1, 2, 3, 4, 5, 6, 7], counts


def test_fsm_reads_only_the_current_skill_s_done():
    # The other skills' done inputs are left without a value: evaluating one would raise, so an
    # idle skill's done is never computed for the FSM.
    fsm = SkillFsm(0.02)
    context = fsm.CreateDefaultContext()
    fsm.GetInputPort("proposal").FixValue(context, [float(HIT)])
    fsm.GetInputPort(done_port_name(H)).FixValue(context, [1.0])
    assert Skill(int(fsm.GetOutputPort("active_skill").Eval(context)[0])) == HIT
    fsm.Reset(context, HIT)
    fsm.GetInputPort(done_port_name(HIT)).FixValue(context, [0.0])
    fsm.GetInputPort("proposal").FixValue(context, [float(P)])
    assert Skill(int(fsm.GetOutputPort("active_skill").Eval(context)[0])) == HIT


def test_a_skill_made_idle_and_active_again_starts_afresh_and_keeps_its_memory_while_idle():
    """An idle skill's update stores nothing after its first idle step; its flags still say idle,
    so the next activation starts from ``start``."""
    skill = CountingSkill()
    context = skill.CreateDefaultContext()
    skill.GetInputPort("agent_state").FixValue(context, np.zeros(skill.view.size))
    simulator = Simulator(skill, context)
    counts, active = [], []
    for k, proposal in enumerate([HIT, HIT, P, P, P, HIT, HIT]):
        skill.GetInputPort("active_skill").FixValue(context, [float(proposal)])
        simulator.AdvanceTo((k + 1) * 0.02)
        x = context.get_discrete_state(0).get_value()
        counts.append(int(skill.memory(context)[0]))
        active.append(bool(x[0] > 0.5))
    assert active == [True, True, False, False, False, True, True]
    assert counts == [1, 2, 2, 2, 2, 1, 2], counts
