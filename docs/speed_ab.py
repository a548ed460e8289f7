"""The agents' step, this checkout against an older one, interleaved step by step in one process.

On a shared machine the speed of one process drifts by tens of percent within seconds, so two
runs one after the other compare the machine as much as the code. Here both versions of an agent
take the same observations in turn, the order swapped every step, and each step is timed alone:
whatever the machine does falls on both. The commands of the two must be bit-identical (checked
at every step).

    git worktree add /tmp/old <commit>
    python docs/speed_ab.py --old /tmp/old [--agent hierarchical|baseline] [--steps 1500] [--rounds 3]
    python docs/speed_ab.py --old /tmp/old --world iiwa_vs_iiwa [--steps 1500]

The observations are the home side's in a seeded match of this checkout (hierarchical at home
against the baseline, iiwa_vs_iiwa, noise on); the older tree is imported as ``airhockey_old``.
``--world NAME``: the world alone instead (``airhockey bench``'s scenario run: the robots hold
home, the puck served at 1-3 m/s), the two versions' worlds stepped in turn with the same seed;
their puck paths agree only where the two versions' physics do, so nothing is compared but time.
"""

import argparse
import importlib
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

FOLDERS = ("diagrams", "systems", "training", "models")


def import_old(root: Path) -> None:
    """Makes the package of the checkout at ``root`` importable as ``airhockey_old`` (and imports
    its agents once, so that a broken tree fails here)."""
    for folder in FOLDERS:
        if not (root / folder).is_dir():
            raise SystemExit(f"{root} is not a checkout of this project: it has no {folder}/")
    shadow = Path(tempfile.mkdtemp(prefix="speed_ab_")) / "airhockey_old"
    shadow.mkdir()
    (shadow / "__init__.py").write_text("")
    for folder in FOLDERS:
        (shadow / folder).symlink_to(root.resolve() / folder)
    sys.path.insert(0, str(shadow.parent))
    importlib.import_module("airhockey_old.diagrams.hierarchical_agent")


def make(module_root: str, agent: str):
    if agent == "baseline":
        return importlib.import_module(f"{module_root}.diagrams.baseline_agent").BaselineAgent("iiwa")
    return importlib.import_module(f"{module_root}.diagrams.hierarchical_agent").HierarchicalAgent("iiwa")


def world_ab(name: str, steps: int, seed: int) -> str:
    """Control steps per second of the two versions' worlds, stepped in turn."""
    sims = {}
    for label, root in (("old", "airhockey_old"), ("new", "airhockey")):
        scenario_module = importlib.import_module(f"{root}.diagrams.scenario")
        simulate = importlib.import_module(f"{root}.diagrams.simulate")
        world_module = importlib.import_module(f"{root}.diagrams.world")
        scenario = simulate.scenario_with_serve_speed(scenario_module.load_scenario(name), (1.0, 3.0))
        world = world_module.MakeWorld(scenario)
        sim = world_module.WorldSimulation(world, seed=seed)
        agents = {side: simulate.HoldHomeAgent(robot.hold_home_command) for side, robot in world.robots.items()}
        sims[label] = (sim, world, agents, simulate.AgentCommands)
    times = {"old": [], "new": []}
    for k in range(steps):
        for label in ("old", "new") if k % 2 == 0 else ("new", "old"):
            sim, world, agents, commands = sims[label]
            start = time.perf_counter()
            sim.step(commands(world, sim.context, agents))
            times[label].append(time.perf_counter() - start)
    a, b = np.array(times["old"][50:]), np.array(times["new"][50:])  # past the first calls' allocations
    return (
        f"world {name}, {len(a)} steps each: {1 / np.median(a):.0f} (old) and {1 / np.median(b):.0f} (new) control "
        f"steps/s by the median step, ratio new / old {np.median(a) / np.median(b):.3f}; by the mean "
        f"{len(a) / a.sum():.0f} and {len(b) / b.sum():.0f}"
    )


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--old", required=True, type=Path, help="a checkout of the older commit")
    parser.add_argument("--agent", choices=("hierarchical", "baseline"), default="hierarchical")
    parser.add_argument("--steps", type=int, default=1500, help="match steps recorded (default 1500)")
    parser.add_argument("--rounds", type=int, default=3, help="passes over the observations (default 3)")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--world", default=None, metavar="SCENARIO", help="time the world alone in this scenario")
    args = parser.parse_args(argv)
    import_old(args.old)
    if args.world is not None:
        print(world_ab(args.world, args.steps, args.seed))
        return 0
    from airhockey.diagrams.harness.benchmark import RecordMatchObservations, TimeInTurn

    observations = RecordMatchObservations(args.steps, args.seed)
    agents = {"old": make("airhockey_old", args.agent), "new": make("airhockey", args.agent)}
    times = {"old": [], "new": []}
    for _ in range(args.rounds):
        try:
            passed = TimeInTurn(agents, observations, same_commands=True)
        except ValueError as error:
            raise SystemExit(f"the two versions differ: {error}") from None
        for name in times:
            times[name] += passed[name]
    a, b = 1e3 * np.array(times["old"]), 1e3 * np.array(times["new"])
    print(
        f"{args.agent} agent, {len(a)} steps each, commands bit-identical: median {np.median(a):.3f} ms (old) "
        f"and {np.median(b):.3f} ms (new), ratio {np.median(b) / np.median(a):.3f}; mean {a.mean():.3f} and "
        f"{b.mean():.3f}; p99 {np.percentile(a, 99):.2f} and {np.percentile(b, 99):.2f}; median of the "
        f"step-by-step ratios {np.median(b / a):.3f}"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
