"""An agent that fails inside a match: a step that raises, or returns a command of the wrong shape
or with NaN, is played as a late step (the previous command at rest) and counted; an agent that
fails many steps in a row stops the match with the summary so far."""

import re

import numpy as np
import pytest

from airhockey.diagrams.harness.evaluation import Tournament
from airhockey.diagrams.harness.match import MAX_AGENT_ERRORS_IN_A_ROW, RunMatch
from airhockey.diagrams.robots import robot_spec
from airhockey.diagrams.scenario import load_scenario

SPEC = robot_spec("iiwa")
MOVING = np.concatenate([SPEC.q_home, np.full(7, 0.01)])  # at home, with a small velocity


class FaultyAgent:
    """Commands ``MOVING``; at the steps in ``bad`` (counted from 1 since the match began) it fails
    as ``how`` says. Records what the harness tells it through ``command_replaced``."""

    def __init__(self, how: str, bad):
        self.how, self.bad = how, set(bad)
        self.step = 0
        self.replaced = []

    def reset(self):
        pass

    def draw_action(self, observation):
        self.step += 1
        if self.step in self.bad:
            if self.how == "raise":
                raise RuntimeError(f"boom at {self.step}")
            if self.how == "shape":
                return MOVING[:5]
            if self.how == "nan":
                bad = MOVING.copy()
                bad[2] = np.nan
                return bad
            if self.how == "text":
                return "not a command"
        return MOVING.copy()

    def command_replaced(self, command):
        self.replaced.append((self.step, np.array(command)))


def _match(home, steps=30, **kwargs):
    seen = []

    def on_step(step, sim, players):
        state = np.concatenate(
            [sim.world.puck_state(sim.context)]
            + [sim.world.robot_state(sim.context, side) for side in ("home", "away")]
        )
        seen.append(bool(np.all(np.isfinite(state))))

    summary = RunMatch(
        load_scenario("iiwa_vs_iiwa"),
        {"home": home, "away": "hold"},
        steps=steps,
        seed=0,
        show_progress=False,
        step_deadline=float("inf"),
        on_step=on_step,
        **kwargs,
    )
    assert all(seen) and len(seen) == summary["steps"]
    return summary


@pytest.mark.parametrize(
    "how, message",
    [
        ("raise", "draw_action raised RuntimeError: boom at 5"),
        ("shape", r"command has shape \(5,\), expected \(14,\)"),
        ("nan", r"command has non-finite entries at \[2\]"),
        ("text", r"command is not an array of numbers \(str: "),
    ],
)
@pytest.mark.slow
def test_a_failed_step_is_played_as_a_late_step_and_counted(how, message):
    agent = FaultyAgent(how, bad=[5, 6, 20])
    summary = _match(agent)
    errors = summary["agent_errors"]
    assert errors["home"]["count"] == 3 and errors["away"] == {"count": 0, "first": None}
    assert errors["home"]["first"]["step"] == 5
    assert re.search(message, errors["home"]["first"]["message"])
    assert summary["stopped"] is None and summary["steps"] == 30
    assert summary["late_steps"] == {"home": 0, "away": 0}  # slow steps are counted apart
    # each failed step: the previous command (MOVING, or its at-rest copy) with the velocity zeroed
    assert [step for step, _ in agent.replaced] == [5, 6, 20]
    for _, command in agent.replaced:
        assert np.array_equal(command, np.concatenate([SPEC.q_home, np.zeros(7)]))


def test_an_agent_failing_every_step_stops_the_match_with_the_summary_so_far():
    summary = _match(FaultyAgent("raise", bad=range(3, 10_000)), steps=600)
    stop = summary["stopped"]
    last = 2 + MAX_AGENT_ERRORS_IN_A_ROW
    assert stop["side"] == "home" and stop["step"] == last
    assert f"failed {MAX_AGENT_ERRORS_IN_A_ROW} steps in a row, the last at step {last}" in stop["reason"]
    assert "RuntimeError: boom" in stop["reason"] and "FaultyAgent" in stop["reason"]
    assert summary["steps"] == last and summary["steps_requested"] == 600
    assert summary["agent_errors"]["home"]["count"] == MAX_AGENT_ERRORS_IN_A_ROW
    assert summary["penalty_blocks"] == 1  # the partial block is scored
    assert sum(summary["skill_steps"]["home"].values()) == last


def test_failures_that_are_not_in_a_row_do_not_stop_the_match():
    bad = [k for k in range(1, 200) if k % 4]  # three in four steps fail
    summary = _match(FaultyAgent("nan", bad=bad), steps=200, max_agent_errors_in_a_row=4)
    assert summary["stopped"] is None and summary["agent_errors"]["home"]["count"] == len(bad)
    with pytest.raises(ValueError, match="max_agent_errors_in_a_row"):
        _match("hold", max_agent_errors_in_a_row=0)


def test_tournament_games_record_agent_failures():
    result = Tournament(games=1, steps=50, ours="hold", opponent="hold", show_progress=False)
    game = result["games"][0]
    assert game["agent_errors"] == {"home": {"count": 0, "first": None}, "away": {"count": 0, "first": None}}
    assert game["stopped"] is None


@pytest.mark.slow
def test_the_hierarchical_agent_continues_after_a_step_that_raised():
    from airhockey.diagrams.hierarchical_agent import HierarchicalAgent

    class Flaky(HierarchicalAgent):
        calls = 0

        def draw_action(self, observation):
            Flaky.calls += 1
            if Flaky.calls in (10, 11):
                raise ZeroDivisionError("flaky")
            return super().draw_action(observation)

    summary = _match(Flaky("iiwa"), steps=60)
    assert summary["agent_errors"]["home"]["count"] == 2 and summary["stopped"] is None
    assert summary["agent_errors"]["home"]["first"] == {
        "step": 10,
        "message": "draw_action raised ZeroDivisionError: flaky",
    }
    assert sum(summary["violation_steps"]["home"].values()) == 0
