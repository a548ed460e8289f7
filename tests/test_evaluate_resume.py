"""``airhockey evaluate`` keeps per-episode records as it goes; an interrupted run resumed with the
same arguments gives the uninterrupted run's result."""

import json

import pytest

from airhockey.diagrams.cli import main
from airhockey.diagrams.harness.episode_records import records_path_for
from airhockey.diagrams.harness.evaluation import Evaluate

# An agent file: the task's hierarchical agent that, when the environment says so, is interrupted
# (KeyboardInterrupt, as Ctrl-C) at its N-th step, mid-episode.
AGENT = """
import os

from airhockey.diagrams.harness.evaluation import load_agent


class Interruptible:
    def __init__(self, kind):
        self.inner = load_agent("hierarchical", kind, task="hit")
        self.after = int(os.environ.get("INTERRUPT_AFTER", "0"))
        self.steps = 0

    def reset(self):
        self.inner.reset()

    def draw_action(self, observation):
        self.steps += 1
        if self.after and self.steps == self.after:
            raise KeyboardInterrupt
        return self.inner.draw_action(observation)

    def command_replaced(self, command):
        self.inner.command_replaced(command)


def make_agent(kind):
    return Interruptible(kind)
"""

TIMINGS = {
    "wall_time_s",
    "episodes_per_s",
    "agent_step_ms",
    "agent_step_ms_histogram",
    "episodes_resumed",
    "records_file",
}


def _records(path):
    lines = path.read_text().splitlines()
    return json.loads(lines[0]), [
        {k: v for k, v in json.loads(line).items() if k != "step_times"} for line in lines[1:]
    ]


def _evaluate(agent, records, resume=False, workers=1):
    return Evaluate(
        "hit",
        agent=agent,
        episodes=4,
        seed=2,
        fixed_step_time=1e-3,
        workers=workers,
        show_progress=False,
        records_file=records,
        resume=resume,
    )


@pytest.mark.slow
def test_an_interrupted_evaluation_resumed_equals_an_uninterrupted_one(tmp_path, monkeypatch):
    agent = tmp_path / "interruptible.py"
    agent.write_text(AGENT)
    whole = _evaluate(str(agent), tmp_path / "whole.jsonl")
    header, expected = _records(tmp_path / "whole.jsonl")
    assert header["arguments"]["seed"] == 2 and [r["episode"] for r in expected] == [0, 1, 2, 3]

    lengths = [r["length"] for r in expected]
    monkeypatch.setenv("INTERRUPT_AFTER", str(sum(lengths[:2]) + 5))  # five steps into episode 2
    with pytest.raises(KeyboardInterrupt):
        _evaluate(str(agent), tmp_path / "cut.jsonl")
    assert [r["episode"] for r in _records(tmp_path / "cut.jsonl")[1]] == [0, 1]  # kept as it went
    monkeypatch.delenv("INTERRUPT_AFTER")
    resumed = _evaluate(str(agent), tmp_path / "cut.jsonl", resume=True)
    assert resumed["episodes_resumed"] == 2
    _, got = _records(tmp_path / "cut.jsonl")
    assert sorted(got, key=lambda r: r["episode"]) == expected
    assert {k: v for k, v in resumed.items() if k not in TIMINGS} == {
        k: v for k, v in whole.items() if k not in TIMINGS
    }


@pytest.mark.slow
def test_a_last_line_cut_short_is_played_again_and_a_finished_run_plays_nothing(tmp_path):
    whole = _evaluate("baseline", tmp_path / "whole.jsonl")
    text = (tmp_path / "whole.jsonl").read_text()
    lines = text.splitlines(keepends=True)
    cut = tmp_path / "cut.jsonl"
    cut.write_text("".join(lines[:3]) + lines[3][:40])  # header, episodes 0 and 1, half of episode 2's line
    resumed = _evaluate("baseline", cut, resume=True, workers=2)
    assert resumed["episodes_resumed"] == 2
    assert {k: v for k, v in resumed.items() if k not in TIMINGS | {"workers"}} == {
        k: v for k, v in whole.items() if k not in TIMINGS | {"workers"}
    }
    again = _evaluate("baseline", cut, resume=True)
    assert again["episodes_resumed"] == 4 and again["success_rate"] == whole["success_rate"]


def test_resume_refuses_other_arguments_or_a_damaged_file_and_the_cli_keeps_records_beside_json(tmp_path, capsys):
    out = tmp_path / "result.json"
    argv = [
        "evaluate",
        "--task",
        "hit",
        "--agent",
        "hold",
        "--episodes",
        "2",
        "--fixed-step-ms",
        "1",
        "--json",
        str(out),
    ]
    assert main(argv) == 0
    records = records_path_for(out)
    assert records == tmp_path / "result.records.jsonl" and len(records.read_text().splitlines()) == 3
    assert main(argv + ["--resume"]) == 0
    assert "resumed 2 finished episodes" in capsys.readouterr().out
    assert main(argv[:-2] + ["--seed", "1", "--json", str(out), "--resume"]) == 2
    err = capsys.readouterr().err
    assert f"{records} was written by a run with other arguments (seed: file 0, now 1)" in err
    records.write_text(records.read_text().splitlines()[0] + "\nnot json\n")
    assert main(argv + ["--resume"]) == 2
    assert "line 2: not an episode record" in capsys.readouterr().err
    assert main(argv[:-2] + ["--resume"]) == 2
    assert "--resume needs the interrupted run's --json" in capsys.readouterr().err


@pytest.mark.slow
def test_a_killed_cli_evaluation_resumes_to_the_uninterrupted_result(tmp_path):
    """The command line end to end: SIGKILL mid-run (no chance to clean up), then --resume."""
    import subprocess
    import sys
    import time

    def argv(out):
        return [
            sys.executable,
            "-m",
            "airhockey.diagrams.cli",
            "evaluate",
            "--task",
            "hit",
            "--agent",
            "baseline",
            "--episodes",
            "6",
            "--seed",
            "3",
            "--fixed-step-ms",
            "1",
            "--json",
            str(out),
        ]

    whole = tmp_path / "whole.json"
    subprocess.run(argv(whole), check=True, capture_output=True, timeout=600)
    cut = tmp_path / "cut.json"
    records = records_path_for(cut)
    process = subprocess.Popen(argv(cut), stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        deadline = time.time() + 300
        while time.time() < deadline and process.poll() is None:
            if records.is_file() and len(records.read_text().splitlines()) >= 3:  # header + 2 episodes
                break
            time.sleep(0.05)
        assert process.poll() is None, "the run ended before it could be interrupted"
        process.kill()
        process.wait(timeout=60)
    finally:
        if process.poll() is None:
            process.kill()
    assert not cut.exists()
    kept = len(records.read_text().splitlines()) - 1
    assert 2 <= kept < 6
    resumed = subprocess.run(argv(cut) + ["--resume"], capture_output=True, text=True, timeout=600)
    assert resumed.returncode == 0, resumed.stderr
    assert f"resumed {kept} finished episodes" in resumed.stdout
    a, b = json.loads(whole.read_text()), json.loads(cut.read_text())
    assert b["episodes_resumed"] == kept
    assert {k: v for k, v in a.items() if k not in TIMINGS} == {k: v for k, v in b.items() if k not in TIMINGS}
    assert _records(records_path_for(whole))[1] == sorted(_records(records)[1], key=lambda r: r["episode"])
