"""The ``airhockey`` command line: thin wrappers over the builders and entry points."""

import argparse
import json
import math
import platform
import sys
from pathlib import Path

from .scenario import ScenarioError, load_scenario, scenario_names

MAIN_SCENARIO = "iiwa_vs_iiwa"


def _scenario_arg(parser: argparse.ArgumentParser, default: str = MAIN_SCENARIO) -> None:
    parser.add_argument(
        "--scenario",
        default=default,
        help=f"shipped scenario name ({', '.join(scenario_names())}) or a YAML file (default: {default})",
    )
    parser.add_argument(
        "--override",
        metavar="YAML",
        default=None,
        help="YAML overlaid on the scenario, e.g. 'puck: {rim_restitution: 0.7}'",
    )


def cmd_simulate(args) -> int:
    from .simulate import RunSimulation, WriteJson, scenario_with_serve_speed

    scenario = scenario_with_serve_speed(load_scenario(args.scenario, args.override), args.serve_speed)
    summary = RunSimulation(
        scenario, duration=args.duration, seed=args.seed, html=Path(args.html) if args.html else None
    )
    if args.summary:
        WriteJson(summary, Path(args.summary))
    print(
        f"{summary['scenario']}: {summary['duration_s']:.2f} s simulated in "
        f"{summary['wall_time_s']:.2f} s (real-time factor {summary['real_time_factor']:.1f}); "
        f"goals home {summary['goals']['home']} away {summary['goals']['away']}; "
        f"{summary['bounces']['rim']} rim bounces, {summary['bounces']['mallet']} mallet hits; "
        f"{summary['serves']} serves"
    )
    for path, what in ((args.html, "replay"), (args.summary, "summary")):
        if path:
            print(f"wrote {what}: {path}")
    return 0


def cmd_play(args) -> int:
    from ..systems.noise_injector import NoiseModel
    from .harness.match import RunMatch
    from .simulate import WriteJson

    scenario = load_scenario(args.scenario, args.override)
    sides = [robot.side for robot in scenario.robots]
    chosen = {"home": args.home, "away": args.away}
    agents = {side: chosen[side] for side in sides}
    summary = RunMatch(
        scenario,
        agents,
        steps=args.steps,
        seed=args.seed,
        noise=NoiseModel() if args.noise == "on" else NoiseModel.off(),
        html=Path(args.html) if args.html else None,
    )
    if args.json:
        WriteJson(summary, Path(args.json))
    score, pen = summary["score"], summary["penalty_points"]
    line = " vs ".join(f"{side} ({summary['agents'][side]}) {score[side]}" for side in sides)
    print(f"{summary['scenario']}, {summary['steps']} steps, noise {args.noise}: {line}; winner: {summary['winner']}")
    print(
        "penalty points: "
        + ", ".join(f"{side} {pen[side]:.1f}" for side in sides)
        + f" (limit {summary['penalty_limit']:.1f}); faults: "
        + ", ".join(f"{side} {summary['faults'][side]}" for side in sides)
    )
    for side in sides:
        steps = summary["skill_steps"][side]
        print(
            f"{side} skill steps: "
            + ", ".join(f"{k.lower()} {v}" for k, v in sorted(steps.items(), key=lambda kv: -kv[1]))
        )
    t = summary["agent_step_ms"]
    print(
        f"agent step: median {t['median']:.2f} ms, max {t['max']:.2f} ms; "
        f"{summary['control_steps_per_s']:.0f} control steps/s"
    )
    for path, what in ((args.html, "replay"), (args.json, "summary")):
        if path:
            print(f"wrote {what}: {path}")
    return _report_agent_failures(summary)


def _report_agent_failures(summary: dict) -> int:
    """Prints each side's failed agent steps (played as late steps); 1 if the match stopped on them."""
    for side, errors in summary.get("agent_errors", {}).items():
        if errors["count"]:
            first = errors["first"]
            print(
                f"{side} agent failed {errors['count']} steps (played as late steps); the first at step "
                f"{first['step']}: {first['message']}",
                file=sys.stderr,
            )
    if summary.get("stopped"):
        print(
            f"airhockey play: match stopped at step {summary['stopped']['step']}: {summary['stopped']['reason']}"
            f" (the summary covers the {summary['steps']} steps played)",
            file=sys.stderr,
        )
        return 1
    return 0


def _noise_flag(value: str) -> bool:
    return value == "on"


def cmd_evaluate(args) -> int:
    from .harness.evaluation import Evaluate
    from .simulate import WriteJson

    if args.fixed_step_ms is not None and not (math.isfinite(args.fixed_step_ms) and args.fixed_step_ms > 0.0):
        raise ValueError(f"--fixed-step-ms must be a positive number of milliseconds, got {args.fixed_step_ms!r}")
    result = Evaluate(
        args.task,
        agent=args.agent,
        kind=args.robot,
        episodes=args.episodes,
        seed=args.seed,
        noise=_noise_flag(args.noise),
        workers=args.workers,
        fixed_step_time=None if args.fixed_step_ms is None else args.fixed_step_ms / 1000.0,
        opponent=False if args.no_opponent else None,
        **_records_args(args),
    )
    if result["episodes_resumed"]:
        print(f"resumed {result['episodes_resumed']} finished episodes from {result['records_file']}")
    lo, hi = result["success_ci95"]
    v = result["violations"]
    t = result["agent_step_ms"]
    print(
        f"{result['task']} ({result['robot']}, {result['agent']}, noise {args.noise}, {result['episodes']} episodes): "
        f"success {result['success_rate']:.3f} [{lo:.3f}, {hi:.3f}]; penalty {result['penalty_points']:.1f} "
        f"({result['penalty_points_per_1000']:.0f} per 1000 episodes: {result['deployability']}); "
        f"episodes with joint_pos {v['joint_pos']}, joint_vel {v['joint_vel']}, ee {v['ee']}, link {v['link']}, "
        f"computation_time {v['computation_time']}; agent step median {t['median']:.2f} ms, mean {t['mean']:.2f}, "
        f"p99 {t['p99']:.2f}, "
        f"max {t['max']:.2f}; {result['episodes_per_s']:.2f} episodes/s"
    )
    if result["opponent"]:
        print(
            f"figure-8 opponent on: its mallet touched the puck in {result['opponent_touches']} of "
            f"{result['episodes']} episodes"
        )
    strikes = result["strikes"]
    if strikes["episodes_struck"]:
        contact, after, peak = (
            strikes["ee_speed_at_contact"],
            strikes["puck_speed_after"],
            strikes["peak_ee_speed_struck"],
        )
        print(
            f"strikes in {strikes['episodes_struck']} episodes: ee at contact median {contact['median']:.2f} m/s "
            f"(p90 {contact['p90']:.2f}), puck 0.1 s after "
            + (f"median {after['median']:.2f} m/s (p90 {after['p90']:.2f})" if after else "-")
            + f", peak ee speed median {peak['median']:.2f} m/s (p90 {peak['p90']:.2f})"
        )
    if args.json:
        WriteJson(result, Path(args.json))
        print(f"wrote {args.json}")
    return 0


def _records_args(args) -> dict:
    """Evaluate's records_file / resume from --records, --json (records beside it) and --resume."""
    from .harness.episode_records import records_path_for

    path = args.records or (records_path_for(args.json) if args.json else None)
    if args.resume and path is None:
        raise ValueError("--resume needs the interrupted run's --json (its records lie beside it) or --records")
    return {"records_file": path, "resume": args.resume}


def _speed(percentiles) -> str:
    return "-" if percentiles is None else f"{percentiles['median']:.2f}"


def cmd_tournament(args) -> int:
    from .harness.evaluation import Tournament
    from .simulate import WriteJson

    result = Tournament(
        games=args.games,
        steps=args.steps,
        ours=args.agent,
        opponent=args.opponent,
        seed=args.seed,
        noise=_noise_flag(args.noise),
        workers=args.workers,
    )
    for g in result["games"]:
        print(
            f"game {g['game']}: {args.agent} at {g['our_side']}, score home {g['score']['home']} - away "
            f"{g['score']['away']}, goals for {g['goals_for']} against {g['goals_against']}, shots on goal for "
            f"{g['shots_for']} against {g['shots_against']} (median speed {_speed(g['shot_speed_for'])} / "
            f"{_speed(g['shot_speed_against'])} m/s), HOME {g['home_share']:.0%} of our steps "
            f"({g['home_share_puck_on_our_half']:.0%} of those with the puck on our half, "
            f"{g['puck_on_our_half']:.0%} of the game), faults given {g['faults_for']} taken {g['faults_against']}, "
            f"penalty home {g['penalty_points']['home']:.1f} away "
            f"{g['penalty_points']['away']:.1f} (limit {g['penalty_limit']:.1f}): {g['result']}"
        )
    tot = result["totals"]
    print(
        f"{args.agent} vs {args.opponent}: {tot['wins']} wins, {tot['draws']} draws, {tot['losses']} losses; "
        f"win rate {tot['win_rate']:.2f}; goals for {tot['goals_for']} against {tot['goals_against']} "
        f"({tot['goals_per_game']['for']:.2f} / {tot['goals_per_game']['against']:.2f} per game); "
        f"shots on goal for {tot['shots_for']} against {tot['shots_against']}; HOME {tot['home_share']:.0%} of our "
        f"steps ({tot['home_share_puck_on_our_half']:.0%} with the puck on our half, where it lay "
        f"{tot['puck_on_our_half']:.0%} of the time); faults given {tot['faults_for']} taken {tot['faults_against']}; "
        f"{tot['drawn_on_our_penalty']} goal leads of ours drawn on penalty"
    )
    if args.json:
        WriteJson(result, Path(args.json))
        print(f"wrote {args.json}")
    return 0


def cmd_report(args) -> int:
    from .harness.report import WriteReport

    out = WriteReport(
        Path(args.out),
        quick=args.quick,
        episodes=args.episodes,
        games=args.games,
        game_steps=args.game_steps,
        mirror_games=args.mirror_games,
        workers=args.workers,
        seed=args.seed,
    )
    print(f"wrote {out}")
    return 0


def cmd_train(args) -> int:
    if args.algorithm == "sac":
        from ..training.envs import EnvConfig
        from ..training.sac import PlotRun, SacConfig, TrainSac

        if args.smoke:
            config = SacConfig.smoke(args.task, args.robot)
        elif args.config:
            config = SacConfig.from_yaml(args.config)
        else:
            config = SacConfig(env=EnvConfig(task=args.task, robot=args.robot))
        run_dir = Path(args.run_dir or f"runs/sac_{config.env.task}_{config.env.robot}")
        summary = TrainSac(config, run_dir, resume=args.resume)
        PlotRun(run_dir)
        print(
            f"sac {config.env.task} ({config.env.robot}): {summary['env_steps']} env steps, {summary['episodes']} episodes "
            f"in {summary['wall_time_s']:.0f} s ({summary['env_steps_per_s']:.0f} env steps/s); success over the "
            f"last 100 episodes {summary['success_rate_last_100']:.2f}; run in {run_dir}"
        )
        return 0
    from ..training.pgpe import LocalBackend, PgpeConfig, PlotPgpe, RayBackend, TrainPgpe

    if args.smoke:
        config = PgpeConfig.smoke(args.skill)
    elif args.config:
        config = PgpeConfig.from_yaml(args.config)
    else:
        config = PgpeConfig(skill=args.skill, robot=args.robot)
    if args.ray or args.ray_address:
        backend = RayBackend(address=args.ray_address)
    else:
        backend = LocalBackend(args.workers)
    run_dir = Path(args.run_dir or f"runs/pgpe_{config.skill}_{config.robot}")
    result = TrainPgpe(config, run_dir, backend=backend)
    PlotPgpe(run_dir)
    print(
        f"pgpe {config.skill}: {result['generations']} generations, {result['evaluations']} evaluations in "
        f"{result['wall_time_s']:.0f} s; fitness of mu {result['fitness_mu_first']:.2f} -> "
        f"{result['fitness_mu_last']:.2f}; theta {result['theta']}; run in {run_dir}"
    )
    return 0


def cmd_harvest(args) -> int:
    from .harness.harvest import HarvestConfigurations, WriteHarvest

    data = HarvestConfigurations(episodes=args.episodes, kind=args.robot, seed=args.seed, every=args.every)
    out = WriteHarvest(data, Path(args.out))
    print(f"harvested {len(data['q'])} configurations from {', '.join(data['tasks'])}: wrote {out}")
    return 0


def cmd_ship(args) -> int:
    from ..training.artifacts import ShipRun

    target = ShipRun(Path(args.run_dir))
    print(f"shipped {target} (record in {target.parent})")
    return 0


def cmd_plot(args) -> int:
    run_dir = Path(args.run_dir)
    if (run_dir / "theta.json").is_file():
        from ..training.pgpe import PlotPgpe

        out = PlotPgpe(run_dir, args.out)
    else:
        from ..training.sac import PlotRun

        out = PlotRun(run_dir, args.out)
    print(f"wrote {out}")
    return 0


def cmd_graph(args) -> int:
    from .graph import GraphvizMissing, RenderDiagram
    from .world import MakeWorld

    scenario = load_scenario(args.scenario, args.override)
    if args.agents:
        from .match_diagram import MakeMatchDiagram

        names = {"home": "hierarchical", "away": "baseline"}
        world, _ = MakeMatchDiagram(scenario, {r.side: names[r.side] for r in scenario.robots})
    else:
        world = MakeWorld(scenario)
    try:
        out = RenderDiagram(world.diagram, Path(args.out), max_depth=args.depth)
    except GraphvizMissing as e:
        print(f"airhockey graph: {e}", file=sys.stderr)
        return 2
    print(f"wrote {out}")
    return 0


def cmd_bench(args) -> int:
    from ..training.benchmark import BenchmarkEnvs
    from .harness.benchmark import (
        BenchmarkEvaluate,
        BenchmarkEvaluationScaling,
        BenchmarkLayers,
        BenchmarkMatch,
        BenchmarkScenario,
        BenchmarkTactics,
        TargetTable,
    )

    names = args.scenarios or scenario_names()
    results = {}
    for name in names:
        results[name] = BenchmarkScenario(name, steps=args.steps, repeats=args.repeats)
    layers = BenchmarkLayers("iiwa", calls=args.layer_calls)
    match = BenchmarkMatch(steps=args.match_steps) if args.match_steps > 0 else None
    tactics = BenchmarkTactics(steps=args.tactics_steps) if args.tactics_steps > 0 else None
    envs = BenchmarkEnvs(steps=args.env_steps) if args.env_steps > 0 else None
    evaluate = BenchmarkEvaluate(episodes=args.evaluate_episodes) if args.evaluate_episodes > 0 else None
    scaling = BenchmarkEvaluationScaling(episodes=args.scaling_episodes) if args.scaling_episodes > 0 else None
    profile = None
    if args.profile:
        from .harness.profile import ProfileMatch

        profile = ProfileMatch(steps=args.profile_steps)
    report = {
        "benchmark": "world control steps per second, hold-home agents in the loop, puck served at 1-3 m/s",
        "machine": {"python": platform.python_version(), "processor": platform.processor() or platform.machine()},
        "scenarios": results,
        "layers_iiwa": layers,
    }
    if match is not None:
        report["match_agents"] = match
    if tactics is not None:
        report["game_tactics"] = tactics
    if envs is not None:
        report["gym_envs"] = envs
    if evaluate is not None:
        report["evaluate"] = evaluate
    if scaling is not None:
        report["evaluation_scaling"] = scaling
    if profile is not None:
        report["profile"] = profile
    print(f"{'scenario':<18} {'steps/s (median)':>17} {'real-time':>10} {'challenge ref':>14} {'ratio':>7}")
    for name, r in results.items():
        ref = r.get("challenge_reference", {}).get("control_steps_per_s")
        ratio = r.get("speedup_vs_challenge_reference")
        print(
            f"{name:<18} {r['control_steps_per_s']:>17.0f} {r['real_time_factor']:>9.1f}x "
            f"{(f'{ref:.0f}' if ref else '-'):>14} {(f'{ratio:.1f}x' if ratio else '-'):>7}"
        )
    print(f"\n{'layer (iiwa, one 50 Hz step)':<38} {'median ms':>10} {'p99 ms':>8} {'max ms':>8}")
    for name, r in layers.items():
        print(f"{name:<38} {r['median_ms']:>10.3f} {r['p99_ms']:>8.3f} {r['max_ms']:>8.3f}")
    if match is not None:
        print(f"\n{'agent step inside a match (iiwa)':<38} {'median ms':>10} {'p99 ms':>8} {'max ms':>8}")
        for name in ("hierarchical", "baseline"):
            r = match[f"{name}_step_ms"]
            print(f"{name:<38} {r['median']:>10.3f} {r['p99']:>8.3f} {r['max']:>8.3f}")
        print(f"(match loop {match['control_steps_per_s']:.0f} control steps/s; the targets are in the table below)")
    if tactics is not None:
        print(f"\n{'hierarchical step, same observations':<38} {'median ms':>10} {'max ms':>8}")
        for name in ("without_tactics", "with_tactics"):
            r = tactics[name]
            print(f"{name.replace('_', ' '):<38} {r['median_ms']:>10.3f} {r['max_ms']:>8.3f}")
        print(
            f"(the tactics add {tactics['extra_median_ms']:+.3f} ms to the median and {tactics['extra_mean_ms']:+.3f} ms "
            f"to the mean; {tactics['repeats']} passes over "
            f"one match's {tactics['steps']} observations, the two agents in turn)"
        )
    if envs is not None:
        print(f"\n{'gym env (its skill in the loop)':<38} {'env steps/s':>12}")
        for name, r in envs.items():
            print(f"{name:<38} {r['env_steps_per_s']:>12.0f}")
    if scaling is not None:
        print(f"\n{'evaluate hit, hierarchical: workers':<38} {'episodes/s':>10} {'speedup':>8}")
        for w, r in scaling["workers"].items():
            print(f"{w:<38} {r['episodes_per_s']:>10.2f} {r['speedup']:>7.2f}x")
    if evaluate is not None:
        print(
            f"\nevaluate {evaluate['task']}, hierarchical, one worker: {evaluate['episodes_per_s']:.2f} episodes/s "
            f"({evaluate['control_steps_per_s']:.0f} control steps/s)"
        )
    report["targets"] = TargetTable(report)
    if report["targets"]:
        print(f"\n{'target':<40} {'value':>9} {'target':>8} {'vs challenge':>13} {'vs world':>9}  result")
        for row in report["targets"]:
            challenge = f"{row['vs_challenge']:.1f}x" if row.get("vs_challenge") is not None else "-"
            world = f"{row['vs_world_alone']:.2f}" if row.get("vs_world_alone") is not None else "-"
            result = "met" if row["met"] else f"missed by {row['missed_by']}"
            print(
                f"{row['figure']:<40} {row['value']:>9.2f} {row['target']:>8.2f} {challenge:>13} {world:>9}  {result}"
            )
    if profile is not None:
        from .harness.profile import PrintProfile

        PrintProfile(profile)
    text = json.dumps(report, indent=2)
    if args.json:
        Path(args.json).write_text(text + "\n")
        print(f"wrote {args.json}")
    else:
        print(text)
    return 0


def cmd_soak(args) -> int:
    from .harness.soak import RunSoak
    from .simulate import WriteJson

    result = RunSoak(steps=args.steps, seed=args.seed, warmup=args.warmup, noise=_noise_flag(args.noise))
    rss = result["rss_mb"]
    print(
        f"soak: {result['steps']} steps in {result['wall_time_s']:.0f} s ({result['control_steps_per_s']:.0f} "
        f"control steps/s); RSS {rss['start']:.0f} MB at start, {rss['at_warmup']:.0f} MB at step "
        f"{result['warmup_steps']}, {rss['end']:.0f} MB at the end: growth {result['rss_growth_after_warmup_mb']:+.1f} "
        f"MB (limit {result['rss_growth_limit_mb']:.0f}); DiffIk failed solves {result['diff_ik_failed_steps']}; "
        f"non-finite state: {result['non_finite_state'] is not None}; agent errors "
        f"{ {side: e['count'] for side, e in result['agent_errors'].items()} }; "
        f"{'passed' if result['passed'] else 'FAILED'}"
    )
    if args.json:
        WriteJson(result, Path(args.json))
        print(f"wrote {args.json}")
    return 0 if result["passed"] else 1


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="airhockey",
        description="Robot air hockey as a Drake systems diagram: simulate the world, render its "
        "system graph, benchmark it.",
    )
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")

    p = sub.add_parser(
        "simulate",
        help="run the world with robots holding home; write a replay and a summary",
        description="Runs the world with every robot holding home while the referee "
        "serves the puck with a random velocity. Writes a self-contained "
        "Meshcat HTML replay and a JSON summary (goals, bounces, final "
        "state, real-time factor).",
    )
    _scenario_arg(p)
    p.add_argument("--duration", type=float, default=10.0, help="simulated seconds (default 10)")
    p.add_argument("--seed", type=int, default=0, help="seed of the serves (default 0)")
    p.add_argument(
        "--serve-speed",
        type=float,
        nargs=2,
        metavar=("LO", "HI"),
        default=(1.0, 3.0),
        help="serve speed range in m/s, heading uniform (default 1 3)",
    )
    p.add_argument("--html", default=None, help="write a self-contained Meshcat replay here")
    p.add_argument("--summary", default=None, help="write the JSON summary here")
    p.set_defaults(func=cmd_simulate)

    p = sub.add_parser(
        "play",
        help="the main job: our hierarchical agent against the baseline, noise on",
        description="Plays a match under the tournament rules (SPEC section 8): by default "
        "our hierarchical agent (home) against the BaselineAgent (away) in "
        "iiwa_vs_iiwa with the evaluation noise on. Prints the score, winner, "
        "penalty points, skill usage and agent step times.",
    )
    _scenario_arg(p)
    p.add_argument("--steps", type=int, default=3000, help="control steps (default 3000, 60 s of play)")
    p.add_argument("--seed", type=int, default=0, help="seed of the serves and the noise (default 0)")
    p.add_argument(
        "--home",
        default="hierarchical",
        choices=["hierarchical", "baseline", "hold"],
        help="the home side's agent (default hierarchical)",
    )
    p.add_argument(
        "--away",
        default="baseline",
        choices=["hierarchical", "baseline", "hold"],
        help="the away side's agent (default baseline)",
    )
    p.add_argument("--noise", default="on", choices=["on", "off"], help="evaluation noise (default on)")
    p.add_argument("--html", default=None, help="write a self-contained Meshcat replay here")
    p.add_argument("--json", default=None, help="write the JSON summary here")
    p.set_defaults(func=cmd_play)

    p = sub.add_parser("evaluate", help="score an agent on a task of SPEC section 7 (success, penalty, violations)")
    p.add_argument("--task", required=True, choices=["hit", "defend", "prepare", "counter_attack", "home"])
    p.add_argument("--robot", default="iiwa", choices=["iiwa", "planar"])
    p.add_argument(
        "--agent",
        default="hierarchical",
        help="hierarchical, baseline (both restricted to the task's skills, as the challenge scores one "
        "task at a time), hierarchical-full, baseline-full (every skill), hold, or "
        "FILE.py / package.module[:factory] (default hierarchical)",
    )
    p.add_argument("--episodes", type=int, default=100, help="episodes (default 100)")
    p.add_argument("--seed", type=int, default=0, help="seed of the initial states and the noise (default 0)")
    p.add_argument("--noise", default="on", choices=["on", "off"], help="evaluation noise (default on)")
    p.add_argument(
        "--workers",
        type=int,
        default=None,
        help="worker processes (default: one per idle core, at least 25 episodes each)",
    )
    p.add_argument(
        "--fixed-step-ms",
        type=float,
        default=None,
        help="take the agent's step as this many ms in the computation rule instead of timing it, so "
        "that the result does not depend on the machine's load (default: timed, as the challenge)",
    )
    p.add_argument(
        "--no-opponent",
        action="store_true",
        help="the 7-DoF hit task without its figure-8 opponent (the single-robot world); by default "
        "the hit task on the iiwa has the opponent on the away side (SPEC section 7)",
    )
    p.add_argument("--json", default=None, help="write the JSON result here")
    p.add_argument(
        "--records",
        default=None,
        help="keep each episode's record here as it finishes (JSON Lines; default: beside --json, X.records.jsonl)",
    )
    p.add_argument(
        "--resume",
        action="store_true",
        help="continue an interrupted run from its records (same arguments) instead of starting over",
    )
    p.set_defaults(func=cmd_evaluate)

    p = sub.add_parser("tournament", help="games under SPEC section 8 between two agents, sides alternating")
    p.add_argument("--games", type=int, default=10, help="games (default 10)")
    p.add_argument("--steps", type=int, default=45_000, help="control steps per game (default 45000)")
    p.add_argument("--agent", default="hierarchical", choices=["hierarchical", "baseline", "hold"])
    p.add_argument("--opponent", default="baseline", choices=["hierarchical", "baseline", "hold"])
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--noise", default="on", choices=["on", "off"])
    p.add_argument("--workers", type=int, default=None, help="games in parallel (default: one per idle core)")
    p.add_argument("--json", default=None, help="write the JSON result here")
    p.set_defaults(func=cmd_tournament)

    p = sub.add_parser("report", help="run the standard evaluation and write report/README.md, plots and replays")
    p.add_argument("--out", default="report", help="output folder (default report/)")
    p.add_argument("--quick", action="store_true", help="a small version (a few episodes, one short game)")
    p.add_argument("--episodes", type=int, default=1000, help="episodes per task and agent (default 1000)")
    p.add_argument("--games", type=int, default=4, help="tournament games (default 4)")
    p.add_argument("--game-steps", type=int, default=15_000, help="control steps per game (default 15000)")
    p.add_argument(
        "--mirror-games", type=int, default=1, help="games of ours against ours, --game-steps long (default 1; 0: none)"
    )
    p.add_argument("--workers", type=int, default=2, help="worker processes (default 2)")
    p.add_argument("--seed", type=int, default=0)
    p.set_defaults(func=cmd_report)

    p = sub.add_parser("train", help="train a skill: sac (defend, counter_attack, home) or pgpe (hit, prepare theta)")
    train = p.add_subparsers(dest="algorithm", required=True, metavar="ALGORITHM")
    q = train.add_parser("sac", help="SAC through the gym env of a joint-acceleration skill")
    q.add_argument("--task", default="defend", choices=["defend", "counter_attack", "home"])
    q.add_argument("--robot", default="iiwa", choices=["iiwa", "planar"])
    q.add_argument("--config", default=None, help="a YAML file of SacConfig fields (training/sac.py)")
    q.add_argument("--run-dir", default=None, help="output folder (default runs/sac_TASK_ROBOT)")
    q.add_argument("--resume", action="store_true", help="continue the run in --run-dir from its checkpoint")
    q.add_argument("--smoke", action="store_true", help="a few seconds: tiny network, 300 steps")
    q.set_defaults(func=cmd_train)
    q = train.add_parser("pgpe", help="PGPE on the theta of a rule-based skill")
    q.add_argument("--skill", default="hit", choices=["hit", "prepare"])
    q.add_argument("--robot", default="iiwa", choices=["iiwa", "planar"])
    q.add_argument("--config", default=None, help="a YAML file of PgpeConfig fields (training/pgpe.py)")
    q.add_argument("--run-dir", default=None, help="output folder (default runs/pgpe_SKILL_ROBOT)")
    q.add_argument("--workers", type=int, default=1, help="local worker processes (default 1)")
    q.add_argument("--ray", action="store_true", help="evaluate populations on a local Ray instance")
    q.add_argument("--ray-address", default=None, help="evaluate on the Ray cluster at this address")
    q.add_argument("--smoke", action="store_true", help="a few seconds: one generation of one pair")
    q.set_defaults(func=cmd_train)

    p = sub.add_parser("harvest", help="collect home-task start configurations from the other skills' episodes")
    p.add_argument("--robot", default="iiwa", choices=["iiwa", "planar"])
    p.add_argument("--episodes", type=int, default=20, help="episodes per source task (default 20)")
    p.add_argument("--every", type=int, default=10, help="keep a configuration every this many steps (default 10)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--out", default="runs/home_starts.npz", help="output .npz (default runs/home_starts.npz)")
    p.set_defaults(func=cmd_harvest)

    p = sub.add_parser("plot", help="write the learning curve PNG of a training run")
    p.add_argument("run_dir", help="a run folder of airhockey train")
    p.add_argument("--out", default=None, help="PNG path (default RUN_DIR/learning_curve.png)")
    p.set_defaults(func=cmd_plot)

    p = sub.add_parser("ship", help="copy a finished training run's policy or theta into models/ with its record")
    p.add_argument("run_dir", help="a finished run folder of airhockey train")
    p.set_defaults(func=cmd_ship)

    p = sub.add_parser("graph", help="render the world's system graph (svg, png, pdf or dot)")
    _scenario_arg(p)
    p.add_argument(
        "--agents", action="store_true", help="include the agents (hierarchical at home, baseline away) in the diagram"
    )
    p.add_argument("--out", default="graph.svg", help="output file; the suffix picks the format")
    p.add_argument("--depth", type=int, default=1, help="graphviz max_depth (default 1)")
    p.set_defaults(func=cmd_graph)

    p = sub.add_parser("bench", help="measure control steps per second for each scenario")
    p.add_argument("--json", default=None, help="write the JSON report here (else print it)")
    p.add_argument("--scenarios", nargs="*", default=None, help="scenario names (default: all shipped)")
    p.add_argument("--steps", type=int, default=500, help="control steps per repeat (default 500)")
    p.add_argument("--repeats", type=int, default=5, help="repeats; the median is reported (default 5)")
    p.add_argument(
        "--layer-calls",
        type=int,
        default=1000,
        help="calls per perception/safety layer in the per-step cost table (default 1000)",
    )
    p.add_argument(
        "--env-steps",
        type=int,
        default=300,
        help="steps per gym env in the env throughput table (default 300; 0 skips it)",
    )
    p.add_argument(
        "--scaling-episodes",
        type=int,
        default=8,
        help="hit episodes per worker count in the parallel-evaluation table (default 8; 0 skips it)",
    )
    p.add_argument(
        "--match-steps",
        type=int,
        default=1500,
        help="control steps of the match that times both agents (default 1500; 0 skips it)",
    )
    p.add_argument(
        "--evaluate-episodes",
        type=int,
        default=6,
        help="defend episodes of the one-worker evaluation rate (default 6; 0 skips it)",
    )
    p.add_argument(
        "--tactics-steps",
        type=int,
        default=1000,
        help="control steps of the match whose observations time the hierarchical agent with and without its "
        "game tactics, the two in turn on each observation, three passes (default 1000; 0 skips it)",
    )
    p.add_argument(
        "--profile",
        action="store_true",
        help="add the match step's profile: ms per control step of each Python system callback, "
        "by region (world step, each agent, match loop) and rate",
    )
    p.add_argument("--profile-steps", type=int, default=1000, help="control steps of the profiled match (default 1000)")
    p.set_defaults(func=cmd_bench)

    p = sub.add_parser(
        "soak",
        help="the long game: a full-length match watched for memory growth, solver failures and non-finite state",
    )
    p.add_argument("--steps", type=int, default=45_000, help="control steps (default 45000, SPEC section 8)")
    p.add_argument(
        "--warmup", type=int, default=5_000, help="RSS growth is measured from this step to the end (default 5000)"
    )
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--noise", default="on", choices=["on", "off"])
    p.add_argument("--json", default=None, help="write the JSON record here")
    p.set_defaults(func=cmd_soak)
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return args.func(args)
    except ScenarioError as e:
        print(f"airhockey {args.command}: {e}", file=sys.stderr)
        return 2
    except ValueError as e:
        print(f"airhockey {args.command}: {e}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
