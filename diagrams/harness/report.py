"""``airhockey report``: the standard evaluation, side by side with the challenge's figures (SPEC section 12)."""

import hashlib
import json
import sys
import time
from pathlib import Path

from ..robots import model_path
from .evaluation import Evaluate, ReplayEpisode, Tournament

REPORT_TASKS = ("hit", "defend", "prepare")
AGENTS = ("hierarchical", "baseline")
# SPEC section 12: the challenge's baseline agent, official evaluator, 100 episodes per task
# (7-DoF; penalty points over those 100 episodes). Quoted, not measured here.
CHALLENGE_BASELINE = {"hit": (0.40, 21.0), "defend": (0.71, 10.5), "prepare": (0.77, 7.5)}
CHALLENGE_PLANAR_HIT = 0.99  # 3dof-hit, same table
# SPEC section 2: the baseline's smash peaks at 1.30 m/s of ee speed; pucks leave a hit at 1.5-2.3 m/s.
CHALLENGE_SMASH_EE_SPEED = 1.30
CHALLENGE_PUCK_AFTER_HIT = (1.5, 2.3)
# The game's targets (issue 31), from our agent's point of view.
GAME_TARGETS = {
    "win_rate": 0.70,
    "goals_per_game": 3.0,
    "home_share": 0.40,
    "mirror_goals_per_game": 2.0,
    "planar_hit_noise_off": 0.95,
    "hit_ee_speed_at_contact": 1.3,
    "hit_puck_speed_after": 1.9,
}


def GameTargets(tournament: dict, mirror: dict | None = None, planar_hit: dict | None = None, hit: dict | None = None):
    """The game's targets against a tournament's totals (and, where given, the ours-vs-ours games,
    the 3-DoF hit with noise off and the hit task's strikes): rows of figure, value, target, met."""
    tot = tournament["totals"]
    t = GAME_TARGETS
    rows = [
        ("win rate against the baseline", tot["win_rate"], f">= {t['win_rate']:.2f}", tot["win_rate"] >= t["win_rate"]),
        (
            "goals for per game",
            tot["goals_per_game"]["for"],
            f">= {t['goals_per_game']:.1f}",
            tot["goals_per_game"]["for"] >= t["goals_per_game"],
        ),
        ("games lost", tot["losses"], "0", tot["losses"] == 0),
        ("goal leads drawn on our penalty", tot["drawn_on_our_penalty"], "0", tot["drawn_on_our_penalty"] == 0),
        ("15 s faults given away", tot["faults_for"], "0", tot["faults_for"] == 0),
        (
            "HOME share of our steps",
            tot["home_share"],
            f"<= {t['home_share']:.2f}",
            tot["home_share"] <= t["home_share"],
        ),
    ]
    if mirror is not None:
        per_game = (mirror["totals"]["goals_for"] + mirror["totals"]["goals_against"]) / len(mirror["games"])
        steps = mirror["steps_per_game"]
        rows.append(
            (
                f"ours vs ours: goals per {steps} steps",
                per_game,
                f">= {t['mirror_goals_per_game']:.1f}",
                per_game >= t["mirror_goals_per_game"],
            )
        )
    if planar_hit is not None:
        rate = planar_hit["success_rate"]
        rows.append(
            ("3-DoF hit, noise off", rate, f">= {t['planar_hit_noise_off']:.2f}", rate >= t["planar_hit_noise_off"])
        )
    strikes = (hit or {}).get("strikes") or {}
    for key, name, target in (
        ("ee_speed_at_contact", "hit: ee speed at contact, median [m/s]", t["hit_ee_speed_at_contact"]),
        ("puck_speed_after", "hit: puck speed after, median [m/s]", t["hit_puck_speed_after"]),
    ):
        if strikes.get(key):
            value = strikes[key]["median"]
            rows.append((name, value, f">= {target:.1f}", value >= target))
    return [{"figure": f, "value": v, "target": target, "met": bool(m)} for f, v, target, m in rows]


# What an evaluation's result depends on besides its settings: the package's code, models,
# policies and tuned parameters (the folders that install as the ``airhockey`` subpackages).
SOURCE_FOLDERS = ("diagrams", "systems", "training", "models")
SOURCE_SUFFIXES = (".py", ".sdf", ".yaml", ".json", ".pt", ".npz")


def source_digest(root: Path | None = None) -> str:
    """A SHA-256 of the package's source and model files under ``root`` (default: where this
    package lives), by relative path and content; a cached report part is reused only while it
    is unchanged."""
    root = model_path("__init__.py").parent.parent if root is None else Path(root)
    digest = hashlib.sha256()
    for folder in SOURCE_FOLDERS:
        for path in sorted((root / folder).rglob("*")):
            if path.is_file() and path.suffix in SOURCE_SUFFIXES and "__pycache__" not in path.parts:
                digest.update(str(path.relative_to(root)).encode() + b"\0" + path.read_bytes() + b"\0")
    return digest.hexdigest()


def _plots(out: Path, results: dict, tournament: dict) -> list[str]:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    written = []
    x = np.arange(len(REPORT_TASKS))
    fig, ax = plt.subplots(figsize=(7, 4))
    for i, agent in enumerate(AGENTS):
        rates = [results[agent][t]["success_rate"] for t in REPORT_TASKS]
        lo = [r - results[agent][t]["success_ci95"][0] for r, t in zip(rates, REPORT_TASKS)]
        hi = [results[agent][t]["success_ci95"][1] - r for r, t in zip(rates, REPORT_TASKS)]
        ax.bar(x + (i - 1) * 0.27, rates, 0.27, yerr=[lo, hi], capsize=3, label=f"ours: {agent}")
    ax.bar(
        x + 0.27,
        [CHALLENGE_BASELINE[t][0] for t in REPORT_TASKS],
        0.27,
        label="challenge baseline (SPEC 12)",
        color="lightgrey",
    )
    ax.set_xticks(x, REPORT_TASKS)
    ax.set_ylim(0, 1)
    ax.set_ylabel("success rate (95 % CI)")
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(out / "success.png", dpi=120)
    written.append("success.png")
    plt.close(fig)

    kinds = ("joint_pos", "joint_vel", "ee", "link", "computation_time")
    fig, ax = plt.subplots(figsize=(8, 4))
    bottom = None
    bars = [f"{agent}\n{t}" for agent in AGENTS for t in REPORT_TASKS]
    bottom = np.zeros(len(bars))
    for kind in kinds:
        values = np.array([results[agent][t]["violations"][kind] for agent in AGENTS for t in REPORT_TASKS], float)
        ax.bar(bars, values, bottom=bottom, label=kind)
        bottom += values
    ax.set_ylabel("episodes with the violation")
    ax.legend(fontsize=8)
    ax.tick_params(axis="x", labelsize=7)
    fig.tight_layout()
    fig.savefig(out / "violations.png", dpi=120)
    written.append("violations.png")
    plt.close(fig)

    fig, ax = plt.subplots(figsize=(7, 4))
    for agent in AGENTS:
        counts = np.sum([results[agent][t]["agent_step_ms_histogram"]["counts"] for t in REPORT_TASKS], axis=0)
        edges = results[agent][REPORT_TASKS[0]]["agent_step_ms_histogram"]["edges_ms"][:-1] + [5.1]
        ax.stairs(counts, edges, label=agent)
    ax.set_xlabel("agent step [ms] (last bin: over 5 ms)")
    ax.set_ylabel("steps")
    ax.set_yscale("log")
    ax.legend()
    fig.tight_layout()
    fig.savefig(out / "step_time.png", dpi=120)
    written.append("step_time.png")
    plt.close(fig)
    return written


def SincePrevious(previous: dict | None, current: dict) -> list[dict]:
    """The headline figures of ``current`` (a report's results.json) beside those of the report it
    replaced: rows of figure, before, after. Figures the previous report did not record are left
    out; no previous report (or an unreadable one) gives no rows."""
    if not isinstance(previous, dict) or "tasks" not in previous:
        return []
    rows = []

    def add(name, before, after, fmt="{:.3f}"):
        if before is not None and after is not None:
            rows.append({"figure": name, "before": fmt.format(before), "after": fmt.format(after)})

    for task in REPORT_TASKS:
        for agent in AGENTS:
            before = previous["tasks"].get(agent, {}).get(task, {})
            after = current["tasks"].get(agent, {}).get(task, {})
            add(f"{task}, {agent}: success", before.get("success_rate"), after.get("success_rate"))
            add(
                f"{task}, {agent}: penalty points per 1000 episodes",
                before.get("penalty_points_per_1000"),
                after.get("penalty_points_per_1000"),
                "{:.0f}",
            )
    old, new = (previous.get("tournament") or {}).get("totals"), (current.get("tournament") or {}).get("totals")
    if old and new:
        rows.append(
            {
                "figure": "tournament: wins / draws / losses",
                "before": f"{old['wins']} / {old['draws']} / {old['losses']}",
                "after": f"{new['wins']} / {new['draws']} / {new['losses']}",
            }
        )
        add("tournament: goals for per game", old["goals_per_game"]["for"], new["goals_per_game"]["for"], "{:.2f}")
        add(
            "tournament: goals against per game",
            old["goals_per_game"]["against"],
            new["goals_per_game"]["against"],
            "{:.2f}",
        )
        for key, name, fmt in (
            ("home_share", "tournament: HOME share of our steps", "{:.0%}"),
            ("faults_for", "tournament: 15 s faults given", "{}"),
            ("faults_against", "tournament: 15 s faults taken", "{}"),
        ):
            add(name, old.get(key), new.get(key), fmt)
    old_m, new_m = previous.get("mirror"), current.get("mirror")
    if old_m and new_m:
        add(
            "ours vs ours: goals per game",
            (old_m["totals"]["goals_for"] + old_m["totals"]["goals_against"]) / len(old_m["games"]),
            (new_m["totals"]["goals_for"] + new_m["totals"]["goals_against"]) / len(new_m["games"]),
            "{:.2f}",
        )
    old_p, new_p = previous.get("planar_hit_noise_off"), current.get("planar_hit_noise_off")
    if old_p and new_p:
        add("3-DoF hit, noise off: success", old_p["success_rate"], new_p["success_rate"])
    return rows


def _speeds(p) -> str:
    return "-" if not p else f"{p['median']:.2f} / {p['p90']:.2f}"


def _markdown(
    results: dict,
    tournament: dict,
    settings: dict,
    plots: list[str],
    replays: list[str],
    mirror: dict | None = None,
    planar_hit: dict | None = None,
    since: list | None = None,
    previous_settings: dict | None = None,
) -> str:
    lines = [
        "# Evaluation report",
        "",
        "The game tactics' figures (shot selection, the strike posture, the 3-DoF hit, a 20-game tournament) are in "
        "[game_tactics/README.md](game_tactics/README.md); the baseline against the challenge's in "
        "[baseline_port/README.md](baseline_port/README.md).",
        "",
        f"Settings: {settings['episodes']} episodes per task and agent, noise on, seed {settings['seed']}, "
        f"iiwa, the hit task with its figure-8 opponent (SPEC section 7); tournament {settings['games']} games of {settings['game_steps']} steps, sides alternating. "
        f"Wall time {settings['wall_time_s']:.0f} s"
        + (
            f" (besides {', '.join(settings['reused_parts'])}: computed by an earlier run with the same code "
            "and settings, kept in `parts/`)"
            if settings.get("reused_parts")
            else ""
        )
        + f". Regenerate with `{settings['command']}`.",
        "",
        "| task | agent | success (95 % CI) | penalty points per 1000 episodes | class | episodes with joint_pos / joint_vel / ee / link / time | step ms mean / p99 / max | challenge baseline (SPEC 12): success, penalty per 100 episodes |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for task in REPORT_TASKS:
        for agent in AGENTS:
            r = results[agent][task]
            v = r["violations"]
            t = r["agent_step_ms"]
            ref = CHALLENGE_BASELINE[task]
            lines.append(
                f"| {task} | {agent} | {r['success_rate']:.3f} ({r['success_ci95'][0]:.3f}-{r['success_ci95'][1]:.3f}) "
                f"| {r['penalty_points_per_1000']:.0f} | {r['deployability']} | {v['joint_pos']} / {v['joint_vel']} / "
                f"{v['ee']} / {v['link']} / {v['computation_time']} | {t['mean']:.2f} / {t['p99']:.2f} / {t['max']:.2f} "
                f"| {ref[0]:.2f}, {ref[1]:.1f} |"
            )
    lines += [
        "",
        "## Strikes in the hit task",
        "",
        f"The challenge's baseline smashes at a peak ee speed of {CHALLENGE_SMASH_EE_SPEED:.2f} m/s, and pucks "
        f"leave its hits at {CHALLENGE_PUCK_AFTER_HIT[0]}-{CHALLENGE_PUCK_AFTER_HIT[1]} m/s (SPEC section 2).",
        "",
        "| agent | episodes struck | ee speed at contact, median / p90 [m/s] | puck speed after, median / p90 [m/s] | peak ee speed, median / p90 [m/s] |",
        "|---|---|---|---|---|",
    ]
    for agent in AGENTS:
        st = results[agent]["hit"].get("strikes") or {}
        lines.append(
            f"| {agent} | {st.get('episodes_struck', '-')} | {_speeds(st.get('ee_speed_at_contact'))} | "
            f"{_speeds(st.get('puck_speed_after'))} | {_speeds(st.get('peak_ee_speed_struck'))} |"
        )
    if planar_hit is not None:
        lines += [
            "",
            f"3-DoF hit, hierarchical, noise off, {planar_hit['episodes']} episodes: "
            f"{planar_hit['success_rate']:.3f} ({planar_hit['success_ci95'][0]:.3f}-{planar_hit['success_ci95'][1]:.3f}); "
            f"the challenge's baseline has {CHALLENGE_PLANAR_HIT:.2f} on 3dof-hit (SPEC section 12).",
        ]
    tot = tournament["totals"]
    lines += [
        "",
        "## Tournament",
        "",
        f"hierarchical vs baseline: {tot['wins']} wins, {tot['draws']} draws, {tot['losses']} losses "
        f"(win rate {tot['win_rate']:.2f}) over {len(tournament['games'])} games of "
        f"{tournament['steps_per_game']} steps. RL3 Polimi reported a 50 % win rate in the final phase "
        "(SPEC section 12). "
        f"Goals {tot['goals_for']} - {tot['goals_against']} ({tot['goals_per_game']['for']:.2f} - "
        f"{tot['goals_per_game']['against']:.2f} per game); HOME {tot['home_share']:.0%} of our steps, "
        f"{tot['home_share_puck_on_our_half']:.0%} of those with the puck on our half, where it lay "
        f"{tot['puck_on_our_half']:.0%} of the time; 15 s faults given {tot['faults_for']}, taken "
        f"{tot['faults_against']}.",
        "",
        "| game | ours at | score home - away | ours: goals for - against | ours: shots on goal for - against | shot speed for / against, median [m/s] | ours: HOME share (puck on our half) | faults given / taken | penalty home / away (limit) | ours: blocks with joint_pos / joint_vel / ee / link | result |",
        "|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for g in tournament["games"]:
        b = g["blocks_with_violation"][g["our_side"]]
        speed = " / ".join(
            "-" if not g[key] else f"{g[key]['median']:.2f}" for key in ("shot_speed_for", "shot_speed_against")
        )
        lines.append(
            f"| {g['game']} | {g['our_side']} | {g['score']['home']} - {g['score']['away']} | "
            f"{g['goals_for']} - {g['goals_against']} | {g['shots_for']} - {g['shots_against']} | {speed} | "
            f"{g['home_share']:.0%} ({g['home_share_puck_on_our_half']:.0%}) | {g['faults_for']} / {g['faults_against']} | "
            f"{g['penalty_points']['home']:.1f} / {g['penalty_points']['away']:.1f} ({g['penalty_limit']:.1f}) | "
            f"{b['joint_pos']} / {b['joint_vel']} / {b['ee']} / {b['link']} | {g['result']} |"
        )
    if mirror is not None:
        mt = mirror["totals"]
        lines += [
            "",
            f"Ours against ours, {len(mirror['games'])} games of {mirror['steps_per_game']} steps: goals "
            f"{mt['goals_for'] + mt['goals_against']} in all, shots on goal {mt['shots_for'] + mt['shots_against']}.",
        ]
    lines += ["", "## Targets", "", "| figure | value | target | result |", "|---|---|---|---|"]
    for row in GameTargets(tournament, mirror, planar_hit, results["hierarchical"]["hit"]):
        value = row["value"]
        shown = f"{value:.2f}" if isinstance(value, float) else str(value)
        lines.append(f"| {row['figure']} | {shown} | {row['target']} | {'met' if row['met'] else 'missed'} |")
    lines += ["", "Each skill's target: >= 0.90 success with 0 joint_pos, ee and link violations.", ""]
    if since:
        ps = previous_settings or {}
        lines += [
            "## Since the previous report",
            "",
            f"The report this one replaced: `{ps.get('command', '?')}`"
            + (f", code {ps['code'][:12]}" if ps.get("code") else "")
            + ". Episodes and games with the same seed; a figure moves with the code, the models and the settings.",
            "",
            "| figure | before | after |",
            "|---|---|---|",
        ]
        lines += [f"| {r['figure']} | {r['before']} | {r['after']} |" for r in since]
        lines.append("")
    lines += ["## Plots", ""] + [f"![{p}]({p})" for p in plots]
    lines += ["", "## Replays", ""] + [f"- [{r}]({r})" for r in replays] + [""]
    return "\n".join(lines)


def WriteReport(
    out: Path,
    *,
    quick: bool = False,
    episodes: int = 1000,
    games: int = 4,
    game_steps: int = 15_000,
    mirror_games: int = 1,
    workers: int = 2,
    seed: int = 0,
) -> Path:
    """Runs the evaluation and writes ``out/README.md``, ``results.json``, plots and replays.
    ``mirror_games``: games of ours against ours (0: none), ``game_steps`` long. A results.json
    already in ``out`` is the previous report: its headline figures appear beside the new ones
    (:func:`SincePrevious`)."""
    if not isinstance(mirror_games, int) or mirror_games < 0:
        raise ValueError(f"mirror_games must be an integer >= 0, got {mirror_games!r}")
    if quick:
        episodes, games, game_steps, mirror_games = 3, 1, 300, min(mirror_games, 1)
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    start = time.perf_counter()
    # Each evaluation is kept in out/parts/ as soon as it is done; a rerun with the same settings
    # and the same code reuses it (a long report interrupted half-way does not start over, and a
    # report after a change does not take the results from before it).
    parts = out / "parts"
    parts.mkdir(exist_ok=True)
    code = source_digest()

    reused = []  # the parts taken from out/parts: their time is not in this run's wall time

    def cached(name: str, key: dict, run):
        path = parts / f"{name}.json"
        if path.is_file():
            saved = json.loads(path.read_text())
            if saved.get("key") == key:
                reused.append(name)
                return saved["result"]
        result = run()
        path.write_text(json.dumps({"key": key, "result": result}) + "\n")
        return result

    results = {}
    for agent in AGENTS:
        results[agent] = {}
        for task in REPORT_TASKS:
            # The hit task runs with its figure-8 opponent (Evaluate's default, SPEC section 7).
            key = {
                "agent": agent,
                "task": task,
                "episodes": episodes,
                "seed": seed,
                "code": code,
                "opponent": task == "hit",
            }
            print(f"report: evaluating {agent} on {task} ({episodes} episodes)", file=sys.stderr, flush=True)
            results[agent][task] = cached(
                f"{agent}_{task}",
                key,
                lambda: Evaluate(
                    task,
                    agent=agent,
                    episodes=episodes,
                    seed=seed,
                    workers=workers,
                    show_progress=False,
                    opponent=task == "hit",
                ),
            )
    print(f"report: tournament ({games} games of {game_steps} steps)", file=sys.stderr, flush=True)
    tournament = cached(
        "tournament",
        {"games": games, "steps": game_steps, "seed": seed, "code": code},
        lambda: Tournament(games=games, steps=game_steps, seed=seed, workers=min(workers, games), show_progress=False),
    )
    print(
        f"report: evaluating hierarchical on the 3-DoF hit, noise off ({episodes} episodes)",
        file=sys.stderr,
        flush=True,
    )
    planar_hit = cached(
        "hierarchical_planar_hit_noise_off",
        {"episodes": episodes, "seed": seed, "code": code},
        lambda: Evaluate(
            "hit",
            agent="hierarchical",
            kind="planar",
            episodes=episodes,
            seed=seed,
            noise=False,
            workers=workers,
            show_progress=False,
        ),
    )
    mirror = None
    if mirror_games:
        print(f"report: ours against ours ({mirror_games} games of {game_steps} steps)", file=sys.stderr, flush=True)
        mirror = cached(
            "mirror",
            {"games": mirror_games, "steps": game_steps, "seed": seed, "code": code},
            lambda: Tournament(
                games=mirror_games,
                steps=game_steps,
                opponent="hierarchical",
                seed=seed,
                workers=min(workers, mirror_games),
                show_progress=False,
            ),
        )
    replays = []
    for task in REPORT_TASKS:
        name = f"replay_{task}.html"
        ReplayEpisode(task, out / name, seed=seed, opponent=task == "hit")
        replays.append(name)
    plots = _plots(out, results, tournament)
    command = (
        "airhockey report --quick"
        if quick
        else (
            f"airhockey report --episodes {episodes} --games {games} --game-steps {game_steps} "
            f"--mirror-games {mirror_games} --workers {workers}"
        )
    )
    previous = None
    try:
        previous = json.loads((out / "results.json").read_text())
    except (OSError, ValueError):
        pass  # none, or unreadable: the report has no comparison
    settings = {
        "code": code,
        "episodes": episodes,
        "games": games,
        "mirror_games": mirror_games,
        "game_steps": game_steps,
        "seed": seed,
        "wall_time_s": time.perf_counter() - start,
        "reused_parts": reused,
        "command": command,
    }
    current = {
        "settings": settings,
        "tasks": results,
        "planar_hit_noise_off": planar_hit,
        "tournament": tournament,
        "mirror": mirror,
        "targets": GameTargets(tournament, mirror, planar_hit, results["hierarchical"]["hit"]),
    }
    since = SincePrevious(previous, current)
    current["since_previous"] = {"settings": (previous or {}).get("settings"), "rows": since} if since else None
    (out / "results.json").write_text(json.dumps(current, indent=1) + "\n")
    readme = out / "README.md"
    readme.write_text(
        _markdown(
            results,
            tournament,
            settings,
            plots,
            replays,
            mirror,
            planar_hit,
            since,
            (previous or {}).get("settings"),
        )
    )
    return readme
