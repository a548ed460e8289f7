#!/usr/bin/env python
"""run_hit.py with the hitting-posture search's updates counted, its real 5 ms clock kept: how
many updates the reference's own budget allows on this machine, and how often it succeeds.

    venv/bin/python run_hit_counted.py starts --out ref_hit_quiet.json   # same arguments as run_hit.py

writes the counts to posture_updates.json (or $POSTURE_COUNTS) beside the run's own output.
"""

import json
import os
import sys
import time as _time

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.join(HERE, "src"))
sys.path.insert(0, HERE)
import baseline.baseline_agent.optimizer as opt  # noqa: E402
import numpy as np  # noqa: E402


class CountingClock:
    """The optimizer module's ``time``: real time, with the calls counted (one at the search's
    start and one per update's check)."""

    calls = 0

    def time(self):
        CountingClock.calls += 1
        return _time.time()


opt.time = CountingClock()
counts, oks = [], []
search = opt.TrajectoryOptimizer.solve_hit_config_ik_null


def counted(self, *args, **kwargs):
    CountingClock.calls = 0
    ok, q = search(self, *args, **kwargs)
    counts.append(CountingClock.calls - 2)
    oks.append(bool(ok))
    return ok, q


opt.TrajectoryOptimizer.solve_hit_config_ik_null = counted

import run_hit  # noqa: E402

try:
    run_hit.main()
finally:
    c = np.array(counts)
    record = {
        "posture_calls": int(len(c)),
        "updates_percentiles_10_50_90": np.percentile(c, [10, 50, 90]).tolist() if len(c) else None,
        "ok_fraction": float(np.mean(oks)) if oks else None,
    }
    json.dump(record, open(os.environ.get("POSTURE_COUNTS", "posture_updates.json"), "w"))
    print("posture search:", record)
