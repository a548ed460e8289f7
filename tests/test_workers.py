"""Evaluations and tournaments use every usable core by default, with the result of one worker."""

import pytest

from airhockey.diagrams.harness import evaluation
from airhockey.diagrams.harness.evaluation import Evaluate, Tournament, default_workers

TIMINGS = {"wall_time_s", "episodes_per_s", "agent_step_ms", "agent_step_ms_histogram", "workers"}


def test_default_workers_is_one_per_core_with_enough_jobs_each(monkeypatch):
    monkeypatch.setattr(evaluation, "idle_cores", lambda: 2)
    assert default_workers(100, 25) == 2
    assert default_workers(49, 25) == 1  # a second worker would not pay for its start
    assert default_workers(50, 25) == 2
    assert default_workers(0, 25) == 1
    assert default_workers(5) == 2
    assert default_workers(1) == 1
    monkeypatch.setattr(evaluation, "idle_cores", lambda: 1)
    assert default_workers(100, 25) == 1


def test_idle_cores_leave_out_the_cores_other_processes_keep_busy(monkeypatch):
    monkeypatch.setattr(evaluation.os, "sched_getaffinity", lambda pid: {0, 1}, raising=False)
    for load, idle in ((0.2, 2), (1.0, 2), (1.6, 1), (2.7, 1), (9.0, 1)):
        monkeypatch.setattr(evaluation.os, "getloadavg", lambda load=load: (load, load, load))
        assert evaluation.idle_cores() == idle, load


def test_the_default_evaluation_is_parallel_and_equals_one_worker(monkeypatch):
    monkeypatch.setattr(evaluation, "idle_cores", lambda: 2)
    monkeypatch.setattr(evaluation, "EPISODES_PER_WORKER", 2)
    kwargs = dict(agent="hierarchical", episodes=4, seed=1, show_progress=False, fixed_step_time=0.001)
    default = Evaluate("defend", **kwargs)
    one = Evaluate("defend", workers=1, **kwargs)
    assert default["workers"] == 2 and one["workers"] == 1
    assert {k: v for k, v in default.items() if k not in TIMINGS} == {k: v for k, v in one.items() if k not in TIMINGS}


def test_the_default_tournament_is_parallel_and_equals_one_worker(monkeypatch):
    monkeypatch.setattr(evaluation, "idle_cores", lambda: 2)
    # No late steps: the load of the machine cannot change a game (the computation points, from the
    # measured step times, are left out of the comparison).
    kwargs = dict(games=2, steps=150, ours="baseline", opponent="hold", seed=3, show_progress=False, step_deadline=10.0)
    default = Tournament(**kwargs)
    one = Tournament(workers=1, **kwargs)

    def played(result):
        return [
            {k: v for k, v in game.items() if k not in ("agent_step_ms", "penalty_points")} for game in result["games"]
        ]

    assert played(default) == played(one)
    with pytest.raises(ValueError, match="workers"):
        Tournament(workers=0, **kwargs)


def test_a_local_agent_factory_is_played_in_this_process_by_default_and_refused_for_workers(monkeypatch):
    """A factory defined in a function does not pickle: by default the evaluation plays it in this
    process, however many cores are idle; asked for workers it says why it cannot."""
    from airhockey.diagrams.robots import robot_spec
    from airhockey.diagrams.simulate import HoldHomeAgent

    monkeypatch.setattr(evaluation, "idle_cores", lambda: 2)
    monkeypatch.setattr(evaluation, "EPISODES_PER_WORKER", 1)
    spec = robot_spec("iiwa")

    def hold(kind):
        return HoldHomeAgent([*spec.q_home, *[0.0] * spec.num_joints])

    result = Evaluate("defend", agent=hold, episodes=2, noise=False, show_progress=False, fixed_step_time=0.001)
    assert result["workers"] == 1 and result["episodes"] == 2
    with pytest.raises(ValueError, match="pickle"):
        Evaluate("defend", agent=hold, episodes=2, workers=2, show_progress=False)
