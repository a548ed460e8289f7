"""PGPE on Ray: a worker killed in the middle of a generation is replaced, its job runs again,
and the generation's fitness vector is the uninterrupted one."""

import time

import numpy as np
import pytest

from airhockey.training.pgpe import DEFAULTS, LocalBackend, RayBackend


def _generation_jobs():
    """One generation's jobs as TrainPgpe builds them (mu, two symmetric pairs, the default):
    the smoke horizon, one episode each."""
    rng = np.random.default_rng([11, 0])
    mu = np.asarray(DEFAULTS["hit"], float)
    eps = rng.normal(size=(2, 4)) * 0.3 * mu
    thetas = [mu] + [mu + e for e in eps] + [mu - e for e in eps] + [mu]
    return [("hit", "iiwa", True, tuple(t.tolist()), {}, 11_000, 1, 40) for t in thetas]


@pytest.fixture
def local_ray():
    ray = pytest.importorskip("ray")
    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False)
    try:
        yield ray
    finally:
        ray.shutdown()


@pytest.mark.slow
def test_a_worker_killed_mid_generation_is_replaced_and_the_fitness_is_the_uninterrupted_one(local_ray):
    jobs = _generation_jobs()
    expected = LocalBackend(1).map(jobs)
    killed = []

    def kill_the_third_jobs_worker(backend, index, actor):
        if index == 2 and not killed:
            time.sleep(1.0)  # let it start on the job (and on building its world)
            local_ray.kill(actor)
            killed.append(index)

    backend = RayBackend(actors=2, on_dispatch=kill_the_third_jobs_worker)
    try:
        got = backend.map(jobs)
        assert killed == [2] and backend.replaced == 1
        assert got == expected  # fitness and steps of every job, as uninterrupted
        assert backend.map(jobs[:2]) == expected[:2]  # the replacement keeps serving
    finally:
        backend.close()
    assert local_ray.is_initialized()  # a backend on a caller's instance leaves it running


@pytest.mark.slow
def test_a_job_that_keeps_losing_workers_is_an_error(local_ray):
    def kill_every_worker(backend, index, actor):
        local_ray.kill(actor)

    backend = RayBackend(actors=1, max_retries=1, on_dispatch=kill_every_worker)
    try:
        with pytest.raises(RuntimeError, match="PGPE job 0 lost 2 Ray workers"):
            backend.map(_generation_jobs()[:1])
    finally:
        backend.close()
