"""The evaluation harness on controlled cases, the tournament bookkeeping, and the report."""

import json
import subprocess
import sys

import numpy as np
import pytest

from airhockey.diagrams.harness.evaluation import Evaluate, Tournament, deployability, load_agent, wilson_interval
from airhockey.diagrams.harness.task_episodes import RimHomeEpisodes, TaskEpisodes, TaskStart
from airhockey.diagrams.robots import robot_spec


class WristTwister:
    """Turns joint 7 (which moves neither the ee nor the links) slowly to 97 % of its limit."""

    def __init__(self, kind):
        self.spec = robot_spec(kind)
        self.reset()

    def reset(self):
        self.q = self.spec.q_home.copy()

    def draw_action(self, observation):
        target = 0.97 * 3.05433
        self.q[6] = min(self.q[6] + 0.02, target)
        return np.concatenate([self.q, np.zeros(7)])


class RestingPuck(TaskEpisodes):
    """Defend episodes whose puck starts at rest at a given place (a defence already made)."""

    def __init__(self, x, y):
        super().__init__("defend", "iiwa", 0)
        self.place = (x, y)

    def start(self, episode):
        return TaskStart(np.array([self.place[0], self.place[1], 0, 0, 0, 0.0]))


@pytest.mark.slow
def test_an_agent_that_never_moves_scores_no_hit():
    # The agent step is taken as 1 ms: measured, a step of this trivial agent can still exceed
    # 20 ms on a loaded machine (0.5 points once in a full suite run), and the computation-time
    # rule is not what this test is about.
    result = Evaluate("hit", agent="hold", episodes=4, noise=True, show_progress=False, fixed_step_time=0.001)
    assert result["success_rate"] == 0.0
    assert result["penalty_points"] == 0.0 and result["deployability"] == "deployable"
    assert set(result) >= {
        "task",
        "agent",
        "episodes",
        "success_rate",
        "success_ci95",
        "penalty_points",
        "violations",
        "agent_step_ms",
    }
    assert set(result["violations"]) == {"joint_pos", "joint_vel", "ee", "link", "computation_time"}


def test_a_controlled_defence_counts_as_success_and_a_lost_one_does_not():
    won = Evaluate(
        "defend", agent="hold", episodes=2, noise=False, show_progress=False, task_episodes=RestingPuck(-0.5, 0.2)
    )
    assert won["success_rate"] == 1.0
    lost = Evaluate(
        "defend", agent="hold", episodes=2, noise=False, show_progress=False, task_episodes=RestingPuck(0.3, 0.2)
    )
    assert lost["success_rate"] == 0.0


def test_a_task_is_scored_at_its_last_step_whatever_ended_it():
    """As the challenge's evaluator scores it: a prepared puck that reaches the midline inside the
    region ends the episode as a success; one that crosses it outside the region, or goes to
    the far half, does not."""
    prepare = TaskEpisodes("prepare", "iiwa", 0)
    status = lambda puck, steps=40: prepare.status(
        np.array(puck), goals_for=0, goals_against=0, reset=False, steps=steps
    )
    assert status([-0.5, 0.005, 0, 0.02, 0.3, 0]) == (True, True)  # at the midline, in the region
    assert status([-0.9, 0.005, 0, 0.02, 0.3, 0]) == (True, False)  # at the midline by our end
    assert status([-0.5, 0.005, 0, 0.2, 0.3, 0]) == (True, False)  # moving forward
    assert status([-0.5, 0.2, 0, 0.0, 0.1, 0]) == (False, False)  # still going
    assert status([-0.5, 0.2, 0, 0.0, 0.0, 0], steps=500) == (True, True)
    assert status([-0.5, 0.45, 0, 0.0, 0.0, 0], steps=500) == (True, False)  # still at the long rim
    assert status([0.01, 0.2, 0, 0.3, 0.0, 0]) == (True, False)


@pytest.mark.slow
def test_a_forced_joint_limit_excursion_costs_two_points_once_per_episode():
    # The agent step is taken as 1 ms: on a loaded machine a measured step of this trivial agent
    # went over 20 ms (0.5 points), and the computation-time rule is not what this test is about.
    result = Evaluate("hit", agent=WristTwister, episodes=2, noise=False, show_progress=False, fixed_step_time=0.001)
    assert result["violations"]["joint_pos"] == 2
    assert result["violations"]["ee"] == result["violations"]["link"] == result["violations"]["joint_vel"] == 0
    assert result["penalty_points"] == pytest.approx(4.0)
    assert result["penalty_points_per_1000"] == pytest.approx(2000.0)
    assert result["deployability"] == "not deployable"


@pytest.mark.slow
def test_parallel_workers_give_the_same_result():
    """With the agent's step taken as 1 ms (a late step on a loaded machine would reuse the
    previous command and change the episode), one and two workers play the same episodes; the
    step times reported are still the measured ones."""
    one = Evaluate(
        "hit", agent="baseline", episodes=4, noise=True, workers=1, show_progress=False, fixed_step_time=0.001
    )
    two = Evaluate(
        "hit", agent="baseline", episodes=4, noise=True, workers=2, show_progress=False, fixed_step_time=0.001
    )
    assert one["successes"] == two["successes"]
    assert one["episode_length"] == two["episode_length"]
    assert one["fixed_step_time"] == 0.001 and one["violations"]["computation_time"] == 0
    assert one["agent_step_ms"]["max"] != 1.0


def test_statistics_and_bad_input():
    lo, hi = wilson_interval(80, 100)
    assert 0.70 < lo < 0.80 < hi < 0.87
    assert wilson_interval(0, 10)[0] == 0.0
    assert deployability(500) == "deployable" and deployability(1500) == "improvable"
    assert deployability(1501) == "not deployable"
    with pytest.raises(ValueError, match="unknown task"):
        Evaluate("juggle", episodes=1)
    with pytest.raises(ValueError, match="7-DoF only"):
        Evaluate("prepare", kind="planar", episodes=1)
    with pytest.raises(ValueError, match="positive integer"):
        Evaluate("hit", episodes=0)
    for bad in (0.0, -0.001, float("nan")):
        with pytest.raises(ValueError, match="fixed_step_time"):
            Evaluate("hit", episodes=1, fixed_step_time=bad)
    with pytest.raises(ValueError, match="neither"):
        load_agent("no_such_module_xyz", "iiwa")


def test_task_starts_are_seeded_and_follow_spec_section_7():
    a, b = TaskEpisodes("defend", seed=3), TaskEpisodes("defend", seed=3)
    assert np.array_equal(a.start(5).puck, b.start(5).puck)
    assert not np.array_equal(a.start(5).puck, a.start(6).puck)
    for k in range(50):
        p = a.start(k).puck
        assert 0.29 <= p[0] <= 0.65 and abs(p[1]) <= 0.4 and 1.0 <= np.hypot(p[3], p[4]) <= 3.0
        q = TaskEpisodes("prepare").start(k).puck
        side = -0.8 <= q[0] <= -0.2 and 0.39105 <= abs(q[1]) <= 0.48535
        back = -0.94 <= q[0] <= -0.8 and 0.125 <= abs(q[1]) <= 0.48535
        assert side or back


def test_rim_home_starts_put_the_ee_at_our_back_rim_and_are_seeded():
    from airhockey.systems.robot_kinematics import RobotKinematics

    a, b = RimHomeEpisodes(seed=2), RimHomeEpisodes(seed=2)
    assert np.array_equal(a.start(3).q, b.start(3).q)
    kin = RobotKinematics("iiwa")
    for k in range(40):
        start = a.start(k)
        ee = kin.ee_position(start.q)
        if k % 2 == 0:  # toward a corner
            assert ee[0] < 0.73 and abs(ee[1]) > 0.28, (k, ee)
        else:  # toward the back rim
            assert ee[0] < 0.63, (k, ee)
        assert ee[0] >= 0.58415 + 0.01 - 1e-3 and abs(ee[1]) <= 0.47085 - 0.01 + 1e-3, (k, ee)
        assert (np.linalg.norm(start.v) > 0) == (k % 4 < 2), k
    with pytest.raises(ValueError, match="home-task starts"):
        RimHomeEpisodes("defend")


@pytest.mark.slow
def test_tournament_alternates_sides_and_counts():
    result = Tournament(games=2, steps=200, ours="hold", opponent="hold", show_progress=False)
    assert [g["our_side"] for g in result["games"]] == ["home", "away"]
    for g in result["games"]:  # what the penalty points come from, per side
        for key in ("violation_steps", "blocks_with_violation"):
            assert set(g[key]) == {"home", "away"} and set(g[key]["home"]) == {"joint_pos", "joint_vel", "ee", "link"}
    tot = result["totals"]
    assert tot["wins"] + tot["draws"] + tot["losses"] == 2
    assert tot["win_rate"] == tot["wins"] / 2
    for g in result["games"]:  # goals and shots on goal from ours' point of view
        ours, other = g["our_side"], "away" if g["our_side"] == "home" else "home"
        assert (g["goals_for"], g["goals_against"]) == (g["goals"][ours], g["goals"][other])
        assert (g["shots_for"], g["shots_against"]) == (g["shots_on_goal"][ours], g["shots_on_goal"][other])
    for key in ("goals_for", "goals_against", "shots_for", "shots_against"):
        assert tot[key] == sum(g[key] for g in result["games"])
    assert tot["goals_per_game"] == {"for": tot["goals_for"] / 2, "against": tot["goals_against"] / 2}
    for g in result["games"]:  # faults and where the puck lay, from ours' point of view
        ours, other = g["our_side"], "away" if g["our_side"] == "home" else "home"
        assert (g["faults_for"], g["faults_against"]) == (g["faults"][ours], g["faults"][other])
        own = g["skill_steps_by_puck_half"][ours]["own"]
        assert g["puck_on_our_half"] == pytest.approx(sum(own.values()) / 200)
        assert 0.0 <= g["home_share_puck_on_our_half"] <= 1.0
    assert tot["faults_for"] == sum(g["faults_for"] for g in result["games"])


@pytest.mark.slow
def test_quick_report_is_written(tmp_path):
    result = subprocess.run(
        [
            sys.executable,
            "-m",
            "airhockey.diagrams.cli",
            "report",
            "--quick",
            "--out",
            str(tmp_path / "report"),
            "--workers",
            "1",
        ],
        capture_output=True,
        text=True,
    )
    assert result.returncode == 0, result.stderr[-2000:]
    folder = tmp_path / "report"
    text = (folder / "README.md").read_text()
    assert "| hit | hierarchical |" in text and "challenge baseline" in text
    for name in ("success.png", "violations.png", "step_time.png", "replay_hit.html", "results.json"):
        assert (folder / name).stat().st_size > 1000, name
    data = json.loads((folder / "results.json").read_text())
    assert set(data["tasks"]) == {"hierarchical", "baseline"}
    assert "## Targets" in text and "ours vs ours" in text and "3-DoF hit, noise off" in text
    assert data["mirror"]["opponent"] == "hierarchical" and data["planar_hit_noise_off"]["episodes"] == 3


def test_the_report_s_game_targets_are_met_or_missed_by_their_figures():
    from airhockey.diagrams.harness.report import GameTargets

    def tournament(wins, goals_for, faults, home_share, losses=0, drawn=0):
        games = 4
        return {
            "games": [{}] * games,
            "steps_per_game": 15000,
            "totals": {
                "win_rate": wins / games,
                "losses": losses,
                "goals_for": goals_for,
                "goals_against": 0,
                "goals_per_game": {"for": goals_for / games, "against": 0.0},
                "drawn_on_our_penalty": drawn,
                "faults_for": faults,
                "home_share": home_share,
            },
        }

    def met(rows):
        return {row["figure"]: row["met"] for row in rows}

    good = met(GameTargets(tournament(3, 12, 0, 0.4)))
    assert all(good.values()) and len(good) == 6
    bad = met(GameTargets(tournament(2, 11, 1, 0.41, losses=1, drawn=1)))
    assert not any(bad.values())
    mirror = tournament(0, 3, 0, 0.5) | {"games": [{}, {}]}
    mirror["totals"]["goals_against"] = 1
    rows = GameTargets(tournament(3, 12, 0, 0.4), mirror, {"success_rate": 0.95})
    assert {r["figure"]: (r["value"], r["met"]) for r in rows[-2:]} == {
        "ours vs ours: goals per 15000 steps": (2.0, True),
        "3-DoF hit, noise off": (0.95, True),
    }
    strikes = {"strikes": {"ee_speed_at_contact": {"median": 1.2}, "puck_speed_after": {"median": 1.9}}}
    assert met(GameTargets(tournament(3, 12, 0, 0.4), hit=strikes)) == good | {
        "hit: ee speed at contact, median [m/s]": False,
        "hit: puck speed after, median [m/s]": True,
    }


@pytest.mark.slow
def test_the_home_task_through_the_harness_starts_the_agent_from_where_the_arm_is():
    """The home task starts the arm away from q_home; the agent's first command continues from the
    observed joints (it used to continue from q_home, a jump that cost joint_vel and ee points in
    almost every episode), and the agent then brings the arm home."""
    result = Evaluate("home", agent="hierarchical", episodes=4, noise=True, show_progress=False)
    assert result["success_rate"] == 1.0, result
    assert all(result["violations"][name] == 0 for name in ("joint_pos", "joint_vel", "ee", "link")), result[
        "violations"
    ]


def test_report_parts_are_keyed_to_the_package_code(tmp_path):
    """A report reuses a saved evaluation only while the code and models it ran with are unchanged:
    the key's digest follows every source and model file, and nothing else."""
    from airhockey.diagrams.harness.report import SOURCE_FOLDERS, source_digest

    for folder in SOURCE_FOLDERS:
        (tmp_path / folder).mkdir()
    (tmp_path / "systems" / "hit_skill.py").write_text("strike_speed = 1.3\n")
    first = source_digest(tmp_path)
    assert source_digest(tmp_path) == first
    (tmp_path / "systems" / "__pycache__").mkdir()
    (tmp_path / "systems" / "__pycache__" / "hit_skill.cpython-311.pyc").write_bytes(b"\0" * 64)
    (tmp_path / "notes.txt").write_text("not part of the package")
    assert source_digest(tmp_path) == first
    (tmp_path / "models" / "theta").mkdir()
    (tmp_path / "models" / "theta" / "hit.json").write_text("{}")
    with_theta = source_digest(tmp_path)
    assert with_theta != first
    (tmp_path / "systems" / "hit_skill.py").write_text("strike_speed = 1.2\n")
    assert source_digest(tmp_path) not in (first, with_theta)
    assert len(source_digest()) == 64  # the installed package's own files


class RecordingHitAgent:
    """The hit task's hierarchical agent, keeping the commands of each episode."""

    episodes = []

    def __init__(self, kind):
        from airhockey.diagrams.hierarchical_agent import HierarchicalAgent, HierarchicalAgentConfig

        self.inner = HierarchicalAgent(kind, 0.02, HierarchicalAgentConfig.for_task("hit"))
        self.command_replaced = self.inner.command_replaced

    def reset(self):
        self.inner.reset()
        RecordingHitAgent.episodes.append([])

    def draw_action(self, observation):
        command = self.inner.draw_action(observation)
        RecordingHitAgent.episodes[-1].append(np.asarray(command).copy())
        return command


@pytest.mark.slow
def test_the_hit_task_without_its_opponent_is_the_single_robot_task_as_before():
    """``opponent=False`` plays the single-robot hit task exactly as the single-robot world does:
    the per-episode successes, lengths and commands of a run recorded on it
    (tests/data/hit_no_opponent_reference.json: hierarchical agent, 8 episodes, seed 0, noise on,
    1 ms agent steps; recorded before the opponent came in, and again when the impact law, the
    mallet's tangential restitution, the agent's strike, the hit normal's drift, the home
    skill's joint-space move and the hit task's strike speed cap changed). If the agent or the world is changed on purpose, record it
    anew."""
    from pathlib import Path

    reference = json.loads((Path(__file__).parent / "data" / "hit_no_opponent_reference.json").read_text())
    RecordingHitAgent.episodes = []
    result = Evaluate(
        "hit",
        agent=RecordingHitAgent,
        episodes=8,
        seed=0,
        noise=True,
        show_progress=False,
        fixed_step_time=0.001,
        opponent=False,
    )
    assert result["opponent"] is False and result["opponent_touches"] == 0
    assert result["successes"] == reference["successes"]
    assert result["penalty_points"] == reference["penalty_points"]
    played = RecordingHitAgent.episodes[-8:]
    assert [len(e) for e in played] == reference["lengths"]
    sums = [float(np.abs(np.array(e)).sum()) for e in played]
    assert np.allclose(sums, reference["command_abs_sums"], rtol=1e-9, atol=0)


@pytest.mark.slow
def test_the_7dof_hit_task_has_its_opponent_by_default_and_counts_its_touches():
    result = Evaluate("hit", agent="hold", episodes=2, noise=False, show_progress=False, fixed_step_time=0.001)
    assert result["opponent"] is True and result["opponent_touches"] == 0  # the puck never reaches it
    assert result["success_rate"] == 0.0 and result["penalty_points"] == 0.0  # the opponent is not monitored
    planar = Evaluate("hit", agent="hold", kind="planar", episodes=1, noise=False, show_progress=False)
    assert planar["opponent"] is False
    with pytest.raises(ValueError, match="figure-8 opponent belongs to the 7-DoF hit task"):
        Evaluate("hit", kind="planar", episodes=1, opponent=True)
    with pytest.raises(ValueError, match="figure-8 opponent belongs to the 7-DoF hit task"):
        Evaluate("defend", episodes=1, opponent=True)


class ShotAtTheOpponent(TaskEpisodes):
    """Hit episodes whose puck is already shot along +x at 1.6 m/s from where it reaches the
    opponent's mallet front (T x ~ 0.78) after 52 steps, when the figure-8 is back at y = 0."""

    def __init__(self):
        super().__init__("hit", "iiwa", 0)

    def start(self, episode):
        from airhockey.systems.figure_eight_opponent import FigureEightPath
        from airhockey.systems.robot_frame import RobotFrame

        path, away = FigureEightPath(), RobotFrame("away")
        k, speed = 52, 1.6  # t = pi/2 + 3.12: the ee near y = 0
        front = away.point_to_table(path.ee_target(k))[0] - 0.03165 - 0.04815
        x0 = front - speed * (1 - np.exp(-0.5 * k * 0.02)) / 0.5  # the puck's speed decays as exp(-0.5 t)
        return TaskStart(np.array([x0, 0.0, 0.0, speed, 0.0, 0.0]))


class StraightShots(TaskEpisodes):
    """Hit episodes whose puck is already shot along +x at 2 m/s at the middle of the goal mouth,
    where the opponent's mallet is not when the puck gets there."""

    def __init__(self):
        super().__init__("hit", "iiwa", 0)

    def start(self, episode):
        return TaskStart(np.array([-0.3, 0.0, 0.0, 2.0, 0.0, 0.0]))


def test_a_goal_past_the_opponent_is_a_success_counted_from_the_home_side():
    result = Evaluate("hit", agent="hold", episodes=1, noise=False, show_progress=False, task_episodes=StraightShots())
    assert result["opponent"] is True and result["opponent_touches"] == 0
    assert result["success_rate"] == 1.0


@pytest.mark.slow
def test_a_shot_that_scores_without_the_opponent_is_stopped_and_counted_with_it():
    """The shot scores without the opponent; with it, its mallet turns the puck back (the
    episode ends: x > 0 coming back) and the episode counts as touched."""
    off = Evaluate(
        "hit",
        agent="hold",
        episodes=1,
        noise=False,
        show_progress=False,
        task_episodes=ShotAtTheOpponent(),
        opponent=False,
    )
    on = Evaluate("hit", agent="hold", episodes=1, noise=False, show_progress=False, task_episodes=ShotAtTheOpponent())
    assert off["success_rate"] == 1.0 and off["opponent_touches"] == 0
    assert on["opponent_touches"] == 1 and on["success_rate"] == 0.0


@pytest.mark.slow
def test_evaluate_reports_the_strike_speeds_of_its_agent():
    """The harness watches the agent's mallet: a smash of a resting puck meets it at speed, and
    the puck leaves faster than the mallet came (restitution off a heavy mallet)."""
    result = Evaluate(
        "hit",
        agent="baseline",
        episodes=2,
        seed=7,
        noise=False,
        show_progress=False,
        fixed_step_time=0.001,
        opponent=False,
    )
    strikes = result["strikes"]
    assert strikes["episodes_struck"] >= 1
    assert strikes["ee_speed_at_contact"]["median"] > 0.5
    assert strikes["puck_speed_after"]["median"] > strikes["ee_speed_at_contact"]["median"]
    assert strikes["peak_ee_speed_struck"]["median"] >= strikes["ee_speed_at_contact"]["median"]
    assert result["agent_step_ms"]["median"] > 0.0


def test_the_report_sets_its_figures_beside_those_of_the_report_it_replaces():
    from airhockey.diagrams.harness.report import SincePrevious

    def report(rate, wins, goals, home_share=None):
        totals = {"wins": wins, "draws": 10 - wins, "losses": 0, "goals_per_game": {"for": goals, "against": 0.1}}
        if home_share is not None:
            totals["home_share"] = home_share
        task = {"success_rate": rate, "penalty_points_per_1000": 12.0}
        return {
            "tasks": {agent: {t: task for t in ("hit", "defend", "prepare")} for agent in ("hierarchical", "baseline")},
            "tournament": {"totals": totals},
        }

    rows = {
        r["figure"]: (r["before"], r["after"]) for r in SincePrevious(report(0.5, 8, 2.0), report(0.6, 10, 3.3, 0.8))
    }
    assert rows["hit, hierarchical: success"] == ("0.500", "0.600")
    assert rows["tournament: wins / draws / losses"] == ("8 / 2 / 0", "10 / 0 / 0")
    assert rows["tournament: goals for per game"] == ("2.00", "3.30")
    # a figure the previous report did not record is left out, not shown as zero
    assert "tournament: HOME share of our steps" not in rows
    assert SincePrevious(None, report(0.6, 10, 3.3)) == [] and SincePrevious({"x": 1}, report(0.6, 10, 3.3)) == []
