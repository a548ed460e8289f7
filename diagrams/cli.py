"""The ``airhockey`` command line: thin wrappers over the builders and entry points."""

import argparse
import json
import platform
import sys
from pathlib import Path

from .scenario import ScenarioError, load_scenario, scenario_names

MAIN_SCENARIO = "iiwa_vs_iiwa"


def _scenario_arg(parser: argparse.ArgumentParser, default: str = MAIN_SCENARIO) -> None:
    parser.add_argument("--scenario", default=default,
                        help=f"shipped scenario name ({', '.join(scenario_names())}) or a YAML file "
                             f"(default: {default})")
    parser.add_argument("--override", metavar="YAML", default=None,
                        help="YAML overlaid on the scenario, e.g. 'puck: {rim_restitution: 0.7}'")


def cmd_simulate(args) -> int:
    from .simulate import RunSimulation, WriteJson, scenario_with_serve_speed

    scenario = scenario_with_serve_speed(load_scenario(args.scenario, args.override), args.serve_speed)
    summary = RunSimulation(scenario, duration=args.duration, seed=args.seed,
                            html=Path(args.html) if args.html else None)
    if args.summary:
        WriteJson(summary, Path(args.summary))
    print(f"{summary['scenario']}: {summary['duration_s']:.2f} s simulated in "
          f"{summary['wall_time_s']:.2f} s (real-time factor {summary['real_time_factor']:.1f}); "
          f"goals home {summary['goals']['home']} away {summary['goals']['away']}; "
          f"{summary['bounces']['rim']} rim bounces, {summary['bounces']['mallet']} mallet hits; "
          f"{summary['serves']} serves")
    for path, what in ((args.html, "replay"), (args.summary, "summary")):
        if path:
            print(f"wrote {what}: {path}")
    return 0


def cmd_graph(args) -> int:
    from .graph import GraphvizMissing, RenderDiagram
    from .world import MakeWorld

    world = MakeWorld(load_scenario(args.scenario, args.override))
    try:
        out = RenderDiagram(world.diagram, Path(args.out), max_depth=args.depth)
    except GraphvizMissing as e:
        print(f"airhockey graph: {e}", file=sys.stderr)
        return 2
    print(f"wrote {out}")
    return 0


def cmd_bench(args) -> int:
    from .benchmark import BenchmarkLayers, BenchmarkScenario

    names = args.scenarios or scenario_names()
    results = {}
    for name in names:
        results[name] = BenchmarkScenario(name, steps=args.steps, repeats=args.repeats)
    layers = BenchmarkLayers("iiwa", calls=args.layer_calls)
    report = {
        "benchmark": "world control steps per second, hold-home agents in the loop, puck served at 1-3 m/s",
        "machine": {"python": platform.python_version(), "processor": platform.processor() or platform.machine()},
        "scenarios": results,
        "layers_iiwa": layers,
    }
    print(f"{'scenario':<18} {'steps/s (median)':>17} {'real-time':>10} {'challenge ref':>14} {'ratio':>7}")
    for name, r in results.items():
        ref = r.get("challenge_reference", {}).get("control_steps_per_s")
        ratio = r.get("speedup_vs_challenge_reference")
        print(f"{name:<18} {r['control_steps_per_s']:>17.0f} {r['real_time_factor']:>9.1f}x "
              f"{(f'{ref:.0f}' if ref else '-'):>14} {(f'{ratio:.1f}x' if ratio else '-'):>7}")
    print(f"\n{'layer (iiwa, one 50 Hz step)':<38} {'median ms':>10} {'p99 ms':>8} {'max ms':>8}")
    for name, r in layers.items():
        print(f"{name:<38} {r['median_ms']:>10.3f} {r['p99_ms']:>8.3f} {r['max_ms']:>8.3f}")
    text = json.dumps(report, indent=2)
    if args.json:
        Path(args.json).write_text(text + "\n")
        print(f"wrote {args.json}")
    else:
        print(text)
    return 0


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="airhockey",
        description="Robot air hockey as a Drake systems diagram: simulate the world, render its "
                    "system graph, benchmark it.")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")

    p = sub.add_parser("simulate", help="run the world with robots holding home; write a replay and a summary",
                       description="Runs the world with every robot holding home while the referee "
                                   "serves the puck with a random velocity. Writes a self-contained "
                                   "Meshcat HTML replay and a JSON summary (goals, bounces, final "
                                   "state, real-time factor).")
    _scenario_arg(p)
    p.add_argument("--duration", type=float, default=10.0, help="simulated seconds (default 10)")
    p.add_argument("--seed", type=int, default=0, help="seed of the serves (default 0)")
    p.add_argument("--serve-speed", type=float, nargs=2, metavar=("LO", "HI"), default=(1.0, 3.0),
                   help="serve speed range in m/s, heading uniform (default 1 3)")
    p.add_argument("--html", default=None, help="write a self-contained Meshcat replay here")
    p.add_argument("--summary", default=None, help="write the JSON summary here")
    p.set_defaults(func=cmd_simulate)

    p = sub.add_parser("graph", help="render the world's system graph (svg, png, pdf or dot)")
    _scenario_arg(p)
    p.add_argument("--out", default="graph.svg", help="output file; the suffix picks the format")
    p.add_argument("--depth", type=int, default=1, help="graphviz max_depth (default 1)")
    p.set_defaults(func=cmd_graph)

    p = sub.add_parser("bench", help="measure control steps per second for each scenario")
    p.add_argument("--json", default=None, help="write the JSON report here (else print it)")
    p.add_argument("--scenarios", nargs="*", default=None, help="scenario names (default: all shipped)")
    p.add_argument("--steps", type=int, default=500, help="control steps per repeat (default 500)")
    p.add_argument("--repeats", type=int, default=5, help="repeats; the median is reported (default 5)")
    p.add_argument("--layer-calls", type=int, default=1000,
                   help="calls per perception/safety layer in the per-step cost table (default 1000)")
    p.set_defaults(func=cmd_bench)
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
