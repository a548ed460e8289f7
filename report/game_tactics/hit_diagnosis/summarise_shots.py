"""The shot chosen at each strike (from ``shot_logger.py``'s log) against the episode's outcome:

python report/game_tactics/hit_diagnosis/summarise_shots.py shots.jsonl hit200.records.jsonl
"""

import collections
import json
import sys

import numpy as np

logs = [json.loads(line) for line in open(sys.argv[1])][1:]
records = {r["episode"]: r for r in (json.loads(line) for line in list(open(sys.argv[2]))[1:])}
counts, margins = collections.Counter(), collections.defaultdict(list)
for i, log in enumerate(logs):
    r = records[i]
    if not log or r["strike_step"] is None:
        continue
    chosen = [entry for entry in log if entry[0] <= r["strike_step"] + 1]
    if not chosen:
        continue
    name, margin = chosen[-1][1], chosen[-1][3]
    outcome = "goal" if r["success"] else ("touched" if r["opponent_touches"] else "untouched miss")
    counts[(name, outcome)] += 1
    margins[name].append(margin)
for name in sorted({k[0] for k in counts}):
    row = {o: counts[(name, o)] for o in ("goal", "touched", "untouched miss")}
    print(f"{name}: {sum(row.values())} strikes, {row}, margin median {np.median(margins[name]):.2f} s")
