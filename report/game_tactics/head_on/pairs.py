"""Paired hit-task episodes of two `airhockey evaluate` runs (the same seed and starts): success,
strike speeds, opponent touches and violations over the episodes both ran, and the episodes one
run scored and the other did not.

    python report/game_tactics/head_on/pairs.py BEFORE.records.jsonl AFTER.records.jsonl [...]
    python report/game_tactics/head_on/pairs.py --slim OUTDIR RUN.records.jsonl [...]

``--slim`` writes each run's records to OUTDIR under the same name without the step times (the
records' bulk); the slim files compare as the full ones.
"""

import argparse
import json
import statistics
from pathlib import Path

FIELDS = ("success", "opponent_touches", "ee_speed_at_contact", "puck_speed_after", "violated")


def load(path: str) -> dict:
    """episode -> record, from an evaluation's records file or a --slim copy of one (JSON Lines)."""
    if not path.endswith(".jsonl"):
        raise SystemExit(f"{path}: give an evaluation's records file (.records.jsonl)")
    lines = [json.loads(line) for line in Path(path).read_text().splitlines() if line.strip()]
    return {r["episode"]: {k: r.get(k) for k in FIELDS} for r in lines if "episode" in r}


def figures(run: dict, episodes) -> dict:
    ee = [run[k]["ee_speed_at_contact"] for k in episodes if run[k]["ee_speed_at_contact"] is not None]
    puck = [run[k]["puck_speed_after"] for k in episodes if run[k]["puck_speed_after"] is not None]
    return {
        "success": sum(bool(run[k]["success"]) for k in episodes) / len(episodes),
        "ee_at_contact_median": statistics.median(ee) if ee else None,
        "puck_after_median": statistics.median(puck) if puck else None,
        "episodes_with_violation": sum(any(run[k]["violated"].values()) for k in episodes),
        "episodes_touched": sum(bool(run[k]["opponent_touches"]) for k in episodes),
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--slim", help="write the runs' slim records into this folder instead of comparing")
    parser.add_argument("runs", nargs="+")
    args = parser.parse_args()
    runs = {path: load(path) for path in args.runs}
    if args.slim:
        out = Path(args.slim)
        out.mkdir(parents=True, exist_ok=True)
        for path, run in runs.items():
            lines = [json.dumps({"episode": k, **record}, separators=(",", ":")) for k, record in sorted(run.items())]
            (out / Path(path).name).write_text("\n".join(lines) + "\n")
        return
    if len(runs) < 2:
        parser.error("give a BEFORE run and at least one AFTER run")
    before_path, *after_paths = args.runs
    before = runs[before_path]
    for path in after_paths:
        after = runs[path]
        common = sorted(set(before) & set(after))
        if not common:
            raise SystemExit(f"{path}: no episode in common with {before_path}")
        gained = sum(1 for k in common if after[k]["success"] and not before[k]["success"])
        lost = sum(1 for k in common if before[k]["success"] and not after[k]["success"])
        print(
            json.dumps(
                {
                    "after": path,
                    "episodes": len(common),
                    "before": figures(before, common),
                    "now": figures(after, common),
                    "gained": gained,
                    "lost": lost,
                }
            )
        )


if __name__ == "__main__":
    main()
