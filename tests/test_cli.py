"""The command line a user runs: simulate, graph, bench (short runs)."""

import json
import shutil

import pytest

from airhockey.diagrams.cli import main


@pytest.mark.slow
def test_simulate_writes_replay_and_summary(tmp_path):
    html, summary = tmp_path / "replay.html", tmp_path / "summary.json"
    assert (
        main(
            [
                "simulate",
                "--scenario",
                "iiwa_vs_iiwa",
                "--duration",
                "3",
                "--seed",
                "2",
                "--html",
                str(html),
                "--summary",
                str(summary),
            ]
        )
        == 0
    )
    data = json.loads(summary.read_text())
    for key in ("goals", "bounces", "final_state", "real_time_factor", "events", "score"):
        assert key in data
    assert data["control_steps"] == 150 and data["duration_s"] == pytest.approx(3.0)
    assert set(data["final_state"]["robots"]) == {"home", "away"}
    assert data["bounces"]["rim"] + data["bounces"]["mallet"] >= 1
    text = html.read_text()
    # Self-contained: the meshcat viewer is inlined, nothing is fetched from a server.
    assert text.lstrip().lower().startswith("<!doctype html") or text.lstrip().startswith("<html")
    assert '<script src="http' not in text and len(text) > 100_000


def test_simulate_is_reproducible(tmp_path):
    a, b = tmp_path / "a.json", tmp_path / "b.json"
    for path in (a, b):
        assert main(["simulate", "--scenario", "planar", "--duration", "2", "--seed", "4", "--summary", str(path)]) == 0
    da, db = json.loads(a.read_text()), json.loads(b.read_text())
    assert da["final_state"] == db["final_state"] and da["events"] == db["events"]


@pytest.mark.skipif(shutil.which("dot") is None, reason="graphviz's dot is installed by `make setup`")
def test_graph_renders_svg(tmp_path):
    out = tmp_path / "graph.svg"
    assert main(["graph", "--scenario", "iiwa_vs_iiwa", "--out", str(out)]) == 0
    svg = out.read_text()
    assert "<svg" in svg
    for name in ("home_command_interpolator", "joint_tracking", "puck_impacts", "referee", "plant"):
        assert name in svg


def test_graph_writes_dot_source(tmp_path):
    out = tmp_path / "graph.dot"
    assert main(["graph", "--scenario", "planar", "--out", str(out)]) == 0
    assert out.read_text().startswith("digraph")


@pytest.mark.slow
def test_bench_reports_the_documented_keys(tmp_path, capsys):
    out = tmp_path / "bench.json"
    assert (
        main(
            [
                "bench",
                "--scenarios",
                "planar",
                "iiwa",
                "--steps",
                "40",
                "--repeats",
                "2",
                "--layer-calls",
                "50",
                "--match-steps",
                "60",
                "--tactics-steps",
                "30",
                "--env-steps",
                "20",
                "--scaling-episodes",
                "2",
                "--evaluate-episodes",
                "1",
                "--json",
                str(out),
            ]
        )
        == 0
    )
    data = json.loads(out.read_text())
    for name in ("planar", "iiwa"):
        entry = data["scenarios"][name]
        assert entry["control_steps_per_s"] > 0
        assert entry["real_time_factor"] == pytest.approx(entry["control_steps_per_s"] * 0.02)
    assert "steps/s (median)" in capsys.readouterr().out
    for layer in ("diff_ik_constraint_layer", "atacom_layer_double_integrator", "atacom_layer_single_integrator"):
        assert data["layers_iiwa"][layer]["median_ms"] > 0
    assert data["match_agents"]["hierarchical_step_ms"]["median"] > 0
    assert set(data["gym_envs"]) == {
        "AirHockeyDefend-v0",
        "AirHockeyCounterAttack-v0",
        "AirHockeyHome-v0",
        "AirHockeyHit-v0",
        "AirHockeyPrepare-v0",
    }
    tactics = data["game_tactics"]
    assert len(tactics["with_tactics"]["medians_ms"]) == len(tactics["without_tactics"]["medians_ms"]) == 3
    assert tactics["extra_median_ms"] == pytest.approx(
        tactics["with_tactics"]["median_ms"] - tactics["without_tactics"]["median_ms"]
    )
    assert data["evaluation_scaling"]["workers"]["1"]["speedup"] == pytest.approx(1.0)
    assert data["evaluate"]["episodes_per_s"] > 0
    assert {row["figure"] for row in data["targets"]} >= {
        "match control steps/s",
        "evaluate defend episodes/s (1 worker)",
        "game tactics' extra step median ms",
    }


def test_help_lists_the_subcommands(capsys):
    with pytest.raises(SystemExit) as exit_info:
        main(["--help"])
    assert exit_info.value.code == 0
    text = capsys.readouterr().out
    for command in (
        "play",
        "simulate",
        "graph",
        "bench",
        "evaluate",
        "tournament",
        "report",
        "train",
        "harvest",
        "plot",
    ):
        assert command in text


@pytest.mark.slow
def test_evaluate_hit_has_the_opponent_unless_no_opponent(tmp_path, capsys):
    results = {}
    for flags in ([], ["--no-opponent"]):
        out = tmp_path / f"hit{len(flags)}.json"
        assert (
            main(
                [
                    "evaluate",
                    "--task",
                    "hit",
                    "--agent",
                    "hold",
                    "--episodes",
                    "1",
                    "--noise",
                    "off",
                    "--fixed-step-ms",
                    "1",
                    "--json",
                    str(out),
                ]
                + flags
            )
            == 0
        )
        results[bool(flags)] = json.loads(out.read_text())
    assert results[False]["opponent"] is True and results[True]["opponent"] is False
    assert "figure-8 opponent on" in capsys.readouterr().out
    # On a task without an opponent the flag changes nothing.
    out = tmp_path / "defend.json"
    assert (
        main(
            [
                "evaluate",
                "--task",
                "defend",
                "--episodes",
                "1",
                "--no-opponent",
                "--agent",
                "hold",
                "--noise",
                "off",
                "--json",
                str(out),
            ]
        )
        == 0
    )
    assert json.loads(out.read_text())["opponent"] is False


def test_the_agent_without_game_tactics_aims_at_the_centre_with_spec_rules():
    from airhockey.diagrams.harness.benchmark import without_game_tactics
    from airhockey.diagrams.hierarchical_agent import HierarchicalAgentConfig
    from airhockey.systems.skill import Skill
    from airhockey.systems.task_switcher import SwitcherRules, propose

    shipped = HierarchicalAgentConfig()
    old = without_game_tactics(shipped)
    assert shipped.skills.hit.shot_selection and not old.skills.hit.shot_selection
    assert shipped.diff_ik.strike_posture_gain > 0 and old.diff_ik.strike_posture_gain == 0
    # a puck sliding away that will stop on our half: attacked with the tactics, waited for without
    puck, v = (0.8, 0.1), (0.25, 0.0)
    assert propose(shipped.rules, puck, v) == Skill.HIT
    assert propose(old.rules, puck, v) == propose(SwitcherRules(), puck, v) == Skill.HOME
