"""The hierarchical agent and the baseline as plain objects, in a match, and the match rules."""

import json
import subprocess
import sys
import time

import numpy as np
import pytest

from airhockey.diagrams.baseline_agent import BaselineAgent
from airhockey.diagrams.harness.match import RunMatch, winner
from airhockey.diagrams.hierarchical_agent import HierarchicalAgent, HierarchicalAgentConfig
from airhockey.diagrams.match_diagram import MakeMatchDiagram
from airhockey.diagrams.robots import robot_spec
from airhockey.diagrams.scenario import load_scenario

Q_HOME = np.array([0.0, -0.19607, 0.0, -1.84364, 0.0, 0.97042, 0.0])


def observation(puck_xy=(1.0, 0.1), puck_v=(0.0, 0.0), q=Q_HOME):
    return np.concatenate([[puck_xy[0], puck_xy[1], 0.0, puck_v[0], puck_v[1], 0.0], q, np.zeros(7)])


@pytest.mark.parametrize("make", [HierarchicalAgent, BaselineAgent])
def test_plain_object_agents_speak_the_challenge_layout(make):
    agent = make("iiwa")
    command = agent.draw_action(observation())
    assert command.shape == (14,) and np.all(np.isfinite(command))
    with pytest.raises(ValueError, match="SPEC section 5"):
        agent.draw_action(np.zeros(12))


@pytest.mark.parametrize("make", [HierarchicalAgent, BaselineAgent])
def test_agents_take_20_or_23_values_and_name_the_layouts_otherwise(make):
    """The two-robot layout (the opponent's ee appended) drives the agent exactly as the first 20
    values alone; the opponent's ee is kept for later use. Other lengths name both layouts."""
    rng = np.random.default_rng(1)
    observations = [observation((rng.uniform(0.8, 1.3), rng.uniform(-0.3, 0.3)), (-0.5, 0.0)) for _ in range(10)]
    plain, two_robot = make("iiwa"), make("iiwa")
    for o in observations:
        opponent_ee = np.array([2.3, rng.uniform(-0.16, 0.16), 0.1645])
        assert np.array_equal(plain.draw_action(o), two_robot.draw_action(np.concatenate([o, opponent_ee])))
        assert np.array_equal(two_robot.opponent_ee, opponent_ee)
        assert np.all(np.isnan(plain.opponent_ee))
    two_robot.reset()
    assert np.all(np.isnan(two_robot.opponent_ee))
    for size in (17, 21):
        with pytest.raises(
            ValueError, match=r"expected 20 \(puck 6, q 7, dq 7\) or 23 .*opponent's ee .*got shape \(%d,\)" % size
        ):
            plain.draw_action(np.zeros(size))
    planar = make("planar")
    assert planar.draw_action(
        np.concatenate([[1.0, 0.1, 0, 0, 0, 0], robot_spec("planar").q_home, np.zeros(3)])
    ).shape == (6,)
    with pytest.raises(ValueError, match=r"expected 12 \(puck 6, q 3, dq 3\) values for the planar arm"):
        planar.draw_action(np.zeros(15))


@pytest.mark.slow
def test_a_short_match_runs_with_23_value_observations():
    """Each side's agent sees 23 values in the tournament world, the other's ee in its own frame."""
    seen = {}

    class Watching(HierarchicalAgent):
        def draw_action(self, o):
            seen.setdefault(self.side, []).append(np.asarray(o).copy())
            return super().draw_action(o)

    home, away = Watching("iiwa"), BaselineAgent("iiwa")
    home.side = "home"
    summary = RunMatch(
        load_scenario("iiwa_vs_iiwa"),
        {"home": home, "away": away},
        steps=300,
        seed=2,
        show_progress=False,
        step_deadline=float("inf"),
    )
    assert sum(summary["skill_steps"]["home"].values()) == 300 and sum(summary["skill_steps"]["away"].values()) == 300
    assert all(o.shape == (23,) for o in seen["home"])
    # The baseline at the far end: its ee is about 2.37 m ahead of ours in our frame, at the ee height.
    last = seen["home"][-1]
    assert 2.0 < last[20] < 2.5 and abs(last[22] - 0.1645) < 0.03
    assert np.all(np.isfinite(away.opponent_ee)) and 2.0 < away.opponent_ee[0] < 2.5


def test_hierarchical_agent_is_deterministic_and_resets():
    rng = np.random.default_rng(0)
    observations = [observation((rng.uniform(0.8, 1.3), rng.uniform(-0.3, 0.3)), (-0.5, 0.0)) for _ in range(30)]
    a, b = HierarchicalAgent("iiwa"), HierarchicalAgent("iiwa")
    first = [a.draw_action(o) for o in observations]
    assert all(np.array_equal(x, b.draw_action(o)) for x, o in zip(first, observations))
    a.reset()
    assert all(np.array_equal(x, a.draw_action(o)) for x, o in zip(first, observations))


def test_hierarchical_agent_hits_a_resting_puck():
    agent = HierarchicalAgent("iiwa")
    agent.draw_action(observation((1.0, 0.1)))
    agent.draw_action(observation((1.0, 0.1)))  # home is done at home: the switcher proposes hit
    assert agent.active_skill.name == "HIT"


@pytest.mark.parametrize(
    "score,penalty,blocks,expected",
    [
        ({"home": 2, "away": 1}, {"home": 3.0, "away": 0.0}, 6, "home"),
        ({"home": 2, "away": 1}, {"home": 9.5, "away": 0.0}, 6, "draw"),  # the leader is over 1.5 per block
        ({"home": 2, "away": 1}, {"home": 9.0, "away": 20.0}, 6, "home"),  # exactly at the limit
        ({"home": 0, "away": 3}, {"home": 0.0, "away": 1.0}, 6, "away"),
        ({"home": 1, "away": 1}, {"home": 0.0, "away": 0.0}, 6, "draw"),
    ],
)
def test_winner_rule(score, penalty, blocks, expected):
    assert winner(score, penalty, blocks) == expected


@pytest.mark.slow
def test_a_3000_step_match_with_noise_keeps_the_hard_constraints():
    # No 20 ms deadline here: on a loaded machine late steps would change the match (the world
    # reuses the previous command at rest), and the test must not depend on the machine's speed.
    summary = RunMatch(
        load_scenario("iiwa_vs_iiwa"),
        {"home": "hierarchical", "away": "baseline"},
        steps=3000,
        seed=0,
        show_progress=False,
        step_deadline=float("inf"),
    )
    for side in ("home", "away"):
        v = summary["violation_steps"][side]
        assert v["joint_pos"] == v["ee"] == v["link"] == 0, (side, v)
    # The FSM passes through Home between two skills.
    for transition in summary["skill_transitions"]["home"]:
        before, after = transition.split("->")
        assert "HOME" in (before, after), transition
    assert sum(summary["skill_steps"]["home"].values()) == 3000
    assert set(summary) >= {"score", "faults", "winner", "penalty_points", "skill_steps", "agent_step_ms"}


def test_match_diagram_embeds_both_agents():
    world, systems = MakeMatchDiagram(load_scenario("iiwa_vs_iiwa"), {"home": "hierarchical", "away": "baseline"})
    text = world.diagram.GetGraphvizString(max_depth=1)
    for name in ("home_agent_skill_fsm", "home_agent_hit_skill", "away_agent_baseline_tactics", "away_noise"):
        assert name in text, name
    with pytest.raises(ValueError, match="agents must name exactly the sides"):
        RunMatch(load_scenario("iiwa"), {"home": "hold", "away": "hold"}, steps=10, show_progress=False)
    with pytest.raises(ValueError, match="unknown agent"):
        RunMatch(load_scenario("iiwa"), {"home": "random"}, steps=10, show_progress=False)


@pytest.mark.slow
def test_play_cli_writes_the_summary(tmp_path):
    out = tmp_path / "summary.json"
    html = tmp_path / "replay.html"
    result = subprocess.run(
        [
            sys.executable,
            "-m",
            "airhockey.diagrams.cli",
            "play",
            "--steps",
            "60",
            "--json",
            str(out),
            "--html",
            str(html),
        ],
        capture_output=True,
        text=True,
    )
    assert result.returncode == 0, result.stderr
    data = json.loads(out.read_text())
    assert isinstance(data["score"]["home"], int) and data["winner"] in ("home", "away", "draw")
    assert set(data["agent_step_ms"]) >= {"median", "max"}
    assert html.stat().st_size > 100_000
    assert "winner" in result.stdout


def test_task_configured_agents_use_only_the_task_skills():
    from airhockey.diagrams.baseline_agent import BaselineAgentConfig
    from airhockey.diagrams.hierarchical_agent import HierarchicalAgentConfig
    from airhockey.systems.skill import Skill
    from airhockey.systems.task_switcher import SwitcherRules, propose

    defend = HierarchicalAgentConfig.for_task("defend").rules
    assert propose(defend, (1.2, 0.0), (-2.0, 0.0)) == Skill.DEFEND  # not counter-attack
    assert propose(defend, (1.0, 0.0), (0.0, 0.0)) == Skill.HOME  # no hit after a defence
    prepare = HierarchicalAgentConfig.for_task("prepare").rules
    assert propose(prepare, (1.0, 0.47), (0.0, 0.0)) == Skill.PREPARE
    assert propose(prepare, (1.0, 0.0), (0.0, 0.0)) == Skill.HOME  # a prepared puck stays put
    assert propose(SwitcherRules(), (1.0, 0.0), (0.0, 0.0)) == Skill.HIT
    with pytest.raises(ValueError, match="allowed"):
        SwitcherRules(allowed=("hit",))
    assert BaselineAgentConfig.for_task("prepare").tactics.allowed == ("prepare",)


@pytest.mark.parametrize("make_agent", [HierarchicalAgent, BaselineAgent])
def test_an_agent_s_first_command_continues_from_the_observed_joints(make_agent):
    """After reset() the first observation sets where the agent's layers start, so an arm that
    starts away from q_home is not commanded back to q_home in one step."""
    agent = make_agent("iiwa")
    spec = robot_spec("iiwa")
    q = spec.q_home + np.array([0.3, 0.2, -0.2, 0.25, 0.1, -0.2, 0.1])
    observation = np.concatenate([[0.6 + 1.51, 0.0, 0.0, 0.0, 0.0, 0.0], q, np.zeros(7)])
    for _ in range(2):  # a second episode too
        agent.reset()
        command = agent.draw_action(observation)
        assert np.max(np.abs(command[:7] - q)) < 0.05, command[:7] - q


def test_the_defend_and_hit_agents_feed_their_skills_the_commanded_joints():
    """The defend and hit tasks' agents give their skills their own previous command as the joint
    state (the command delay then stays out of their feedback); the others give them the measured one."""
    from airhockey.diagrams.hierarchical_agent import HierarchicalAgentConfig

    spec = robot_spec("iiwa")
    q_seen = spec.q_home + 0.02  # a measurement away from what the agent commands
    observation = np.concatenate([[0.6 + 1.51, 0.0, 0.0, 0.0, 0.0, 0.0], q_seen, np.zeros(7)])
    states = {}
    for task in ("defend", "hit", "prepare"):
        config = HierarchicalAgentConfig.for_task(task)
        assert config.commanded_joints == (task in ("defend", "hit"))
        agent = HierarchicalAgent("iiwa", 0.02, config)
        agent.reset()
        for _ in range(2):
            agent.draw_action(observation)
        builder = agent.systems.observation
        raw = builder.GetOutputPort("agent_state_raw").Eval(builder.GetMyContextFromRoot(agent.context))
        previous = agent.systems.selector.GetOutputPort("previous_command").Eval(
            agent.systems.selector.GetMyContextFromRoot(agent.context)
        )
        states[task] = (raw[4:11], previous[:7])
    for task in ("defend", "hit"):
        raw, previous = states[task]
        assert np.allclose(raw, previous) and not np.allclose(raw, q_seen)
    raw, previous = states["prepare"]
    assert np.allclose(raw, q_seen)
    assert not HierarchicalAgentConfig.for_task(None).commanded_joints


class LateEveryNthStep:
    """The hierarchical agent, made late (over 20 ms) at every ``every``-th step, in the middle of
    whatever it is doing; ``told``: whether it hears which command the world used instead."""

    def __init__(self, every: int, told: bool):
        self.inner = HierarchicalAgent("iiwa")
        self.every, self.steps = every, 0
        if told:
            self.command_replaced = self.inner.command_replaced

    def reset(self):
        self.inner.reset()

    def draw_action(self, observation):
        self.steps += 1
        command = self.inner.draw_action(observation)
        if self.steps % self.every == self.every // 2:
            time.sleep(0.025)
        return command


class Untold:
    """An agent seen through a harness that has no ``command_replaced`` to call."""

    def __init__(self, agent):
        self.reset, self.draw_action = agent.reset, agent.draw_action


class SlowEveryNthStep(HierarchicalAgent):
    """The hierarchical agent whose own step (the part it times) takes over 25 ms at every
    ``every``-th step."""

    def __init__(self, every: int, config: HierarchicalAgentConfig = HierarchicalAgentConfig()):
        self.every, self.steps = every, 0
        super().__init__("iiwa", config=config)

    def _step(self):
        self.steps += 1
        command = super()._step()
        if self.steps % self.every == self.every // 2:
            time.sleep(0.025)
        return command


@pytest.mark.slow
def test_a_late_step_does_not_jerk_the_arm_when_the_agent_hears_of_it_or_times_itself():
    """A late step makes the world reuse the previous command at rest (SPEC section 8). Told of
    it (``command_replaced``), the agent continues from that command; not told, its next command
    starts where the discarded one ended, and the world's cubic makes up two steps' motion in one:
    over 2000 steps of a game with a late step every 37, joint_vel and ee violations. An agent
    with a ``late_step_deadline`` and not told times its own step and continues as if told."""
    from airhockey.systems.noise_injector import NoiseModel

    agents = {
        "told": LateEveryNthStep(37, told=True),
        "not told": LateEveryNthStep(37, told=False),
        "self-timed": Untold(SlowEveryNthStep(37, HierarchicalAgentConfig(late_step_deadline=0.02))),
    }
    violations = {}
    for name, agent in agents.items():
        summary = RunMatch(
            load_scenario("iiwa_vs_iiwa"),
            {"away": agent, "home": "baseline"},
            steps=2000,
            seed=1,
            noise=NoiseModel(),
            show_progress=False,
        )
        assert summary["late_steps"]["away"] >= 2000 // 37, (name, summary["late_steps"])
        violations[name] = summary["violation_steps"]["away"]
    clean = {"joint_pos": 0, "joint_vel": 0, "ee": 0, "link": 0}
    assert violations["told"] == clean and violations["self-timed"] == clean, violations
    assert violations["not told"]["joint_vel"] + violations["not told"]["ee"] > 0, violations


def test_an_agent_with_a_deadline_sends_the_late_step_command_itself():
    """Past its ``late_step_deadline`` the agent's command is its previous one at rest, and the
    layers continue from it; without a deadline the slow step's command is the planned one."""
    observations = [observation((1.0, 0.1)) for _ in range(12)]
    commands = {}
    for deadline in (None, 0.02):
        agent = SlowEveryNthStep(20, HierarchicalAgentConfig(late_step_deadline=deadline))  # slow at step 10
        selector = agent.systems.selector
        commands[deadline] = []
        for o in observations:
            commands[deadline].append(agent.draw_action(o))
            if len(commands[deadline]) == 10:  # the slow step: what the layers continue from
                held = selector.GetOutputPort("previous_command").Eval(selector.GetMyContextFromRoot(agent.context))
        late, before = commands[deadline][9], commands[deadline][8]
        if deadline is not None:
            assert np.array_equal(late, np.concatenate([before[:7], np.zeros(7)])) and np.array_equal(held, late)
        else:
            assert np.max(np.abs(late[7:])) > 0.05  # the arm moves toward the puck
    planned, sent = commands[None], commands[0.02]
    assert all(np.allclose(a, b) for a, b in zip(planned[:9], sent[:9]))  # the same until the slow step
    assert not np.allclose(planned[10], sent[10])  # after it, the layers continue from the held command


@pytest.mark.parametrize("deadline", [0.0, -0.02, float("nan"), float("inf")])
def test_a_bad_late_step_deadline_is_rejected(deadline):
    with pytest.raises(ValueError, match="late_step_deadline must be None or a finite time > 0"):
        HierarchicalAgentConfig(late_step_deadline=deadline)


def test_command_replaced_rejects_a_command_of_the_wrong_size():
    agent = HierarchicalAgent("iiwa")
    agent.draw_action(observation())
    with pytest.raises(ValueError, match="command_replaced expects 14 finite values"):
        agent.command_replaced(np.zeros(7))
