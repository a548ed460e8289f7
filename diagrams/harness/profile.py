"""The match step's profile: time per control step for each Python system callback, by rate and region.

While :func:`ProfileMatch` builds and plays a match, every Python LeafSystem's output calculations
and periodic updates are wrapped with a timer (exclusive time: a callback's time minus that of
the callbacks it evaluates through its inputs). Each call is charged to the region it ran in: the
world's step (``WorldSimulation.step``: the 1 kHz plant loop and the 50 Hz world updates), one
side's agent step (``draw_action``), or the match loop itself (observation reads, shot counting,
bookkeeping). What a region spends outside Python callbacks is C++ (the plant, the primitives,
Drake's event dispatch) and Python glue, reported as ``other``.
"""

import contextlib
import time
from collections import defaultdict

from pydrake.systems.framework import LeafSystem

# The declarations whose callable (argument 2, or the keyword) is wrapped, and its rate label.
_DECLARATIONS = {
    "DeclareVectorOutputPort": ("calc", None),
    "DeclareAbstractOutputPort": ("calc", None),
    "DeclarePeriodicDiscreteUpdateEvent": ("update", "period"),
    "DeclarePeriodicUnrestrictedUpdateEvent": ("update", "period"),
}


def rate_label(period: float | None) -> str:
    if period is None:
        return "on demand"
    hz = 1.0 / period
    return f"{hz / 1000:g} kHz" if hz >= 1000 else f"{hz:g} Hz"


def effective_rate(calls_per_step: float) -> str:
    """The rate an output calculation runs at, from its calls per 20 ms control step."""
    if calls_per_step >= 10:
        return "1 kHz"
    return "50 Hz" if calls_per_step >= 0.5 else "< 25 Hz"


class CallbackProfiler:
    """Wraps the callbacks of the LeafSystems constructed while :meth:`instrument` is active."""

    def __init__(self):
        self.region = "match loop"
        self._stack = []
        self._systems = {}  # id -> system
        # (region, system id, callback, rate) -> [calls, exclusive seconds]
        self.records = defaultdict(lambda: [0, 0.0])
        self.region_time = defaultdict(float)

    def _wrap(self, system, callback, rate, fn):
        self._systems[id(system)] = system
        key_tail = (id(system), getattr(fn, "__name__", "callback"), rate)
        stack, records, clock = self._stack, self.records, time.perf_counter

        def timed(*args):
            t0 = clock()
            stack.append(0.0)
            try:
                return fn(*args)
            finally:
                dt = clock() - t0
                child = stack.pop()
                if stack:
                    stack[-1] += dt
                record = records[(self.region,) + key_tail]
                record[0] += 1
                record[1] += dt - child

        return timed

    @contextlib.contextmanager
    def instrument(self):
        originals = {name: getattr(LeafSystem, name) for name in _DECLARATIONS}

        def patched(name, original):
            keyword, period_keyword = _DECLARATIONS[name]

            def declare(system, *args, **kwargs):
                args = list(args)
                period = None
                if period_keyword is not None:
                    period = args[0] if args else kwargs.get(period_keyword)
                rate = rate_label(period)
                if len(args) > 2 and callable(args[2]):
                    args[2] = self._wrap(system, keyword, rate, args[2])
                elif callable(kwargs.get(keyword)):
                    kwargs[keyword] = self._wrap(system, keyword, rate, kwargs[keyword])
                return original(system, *args, **kwargs)

            return declare

        for name, original in originals.items():
            setattr(LeafSystem, name, patched(name, original))
        try:
            yield self
        finally:
            for name, original in originals.items():
                setattr(LeafSystem, name, original)

    @contextlib.contextmanager
    def in_region(self, region: str):
        previous, self.region = self.region, region
        t0 = time.perf_counter()
        try:
            yield
        finally:
            self.region_time[region] += time.perf_counter() - t0
            self.region = previous

    def system_name(self, system_id: int) -> str:
        system = self._systems[system_id]
        return f"{system.get_name()} ({type(system).__name__})"


def ProfileMatch(steps: int = 1000, seed: int = 0) -> dict:
    """Profiles the bench's match (hierarchical at home against baseline, iiwa_vs_iiwa, noise on).

    Returns the match rate without and with the instrumentation (same run), the milliseconds per
    control step of each region and, per region, each system callback's rate, calls and
    exclusive milliseconds per control step, largest first.
    """
    from ..scenario import load_scenario
    from ..world import WorldSimulation
    from . import match as match_module

    if steps < 1:
        raise ValueError(f"profile needs steps >= 1, got {steps}")
    scenario = load_scenario("iiwa_vs_iiwa")
    agents = {"home": "hierarchical", "away": "baseline"}
    plain = match_module.RunMatch(scenario, agents, steps=steps, seed=seed, show_progress=False)
    profiler = CallbackProfiler()
    sides = {}
    original_draw, original_step = match_module.draw_checked, WorldSimulation.step

    def draw_checked(agent, observation, size):
        with profiler.in_region(f"agent {sides.get(id(agent), '?')}"):
            return original_draw(agent, observation, size)

    def step(sim, *args, **kwargs):
        with profiler.in_region("world step"):
            return original_step(sim, *args, **kwargs)

    original_make = match_module.MakeAgent
    order = iter(agents)

    def make_agent(*args, **kwargs):  # RunMatch makes the agents in the order of ``agents``
        agent = original_make(*args, **kwargs)
        side = next(order)
        sides[id(agent)] = f"{side} ({agents[side]})"
        return agent

    match_module.draw_checked, WorldSimulation.step, match_module.MakeAgent = draw_checked, step, make_agent
    try:
        with profiler.instrument():
            summary = match_module.RunMatch(scenario, agents, steps=steps, seed=seed, show_progress=False)
    finally:
        match_module.draw_checked, WorldSimulation.step = original_draw, original_step
        match_module.MakeAgent = original_make
    played = summary["steps"]
    wall_ms = 1e3 * summary["wall_time_s"] / played
    regions = {name: 1e3 * t / played for name, t in profiler.region_time.items()}
    regions["match loop"] = wall_ms - sum(regions.values())
    rows = defaultdict(list)
    callback_ms = defaultdict(float)
    for (region, system_id, callback, rate), (calls, seconds) in profiler.records.items():
        ms = 1e3 * seconds / played
        callback_ms[region] += ms
        per_step = calls / played
        rows[region].append(
            {
                "system": profiler.system_name(system_id),
                "callback": callback,
                "rate": rate,
                "effective_rate": rate if rate != "on demand" else effective_rate(per_step),
                "calls_per_step": per_step,
                "ms_per_step": ms,
            }
        )
    by_rate = defaultdict(float)
    for region_rows in rows.values():
        for row in region_rows:
            by_rate[row["effective_rate"]] += row["ms_per_step"]
    result = {
        "steps": played,
        "match_control_steps_per_s": plain["control_steps_per_s"],
        "profiled_control_steps_per_s": summary["control_steps_per_s"],
        "ms_per_step": wall_ms,
        "regions": {},
        "python_callbacks_ms_per_step_by_rate": dict(by_rate),
    }
    for region in sorted(regions, key=regions.get, reverse=True):
        region_rows = sorted(rows.get(region, []), key=lambda r: r["ms_per_step"], reverse=True)
        result["regions"][region] = {
            "ms_per_step": regions[region],
            "python_callbacks_ms_per_step": callback_ms[region],
            "other_ms_per_step": regions[region] - callback_ms[region],
            "callbacks": region_rows,
        }
    return result


def PrintProfile(profile: dict, top: int = 12) -> None:
    print(
        f"\nmatch step profile ({profile['steps']} steps, hierarchical vs baseline, noise on): "
        f"{profile['ms_per_step']:.3f} ms a step instrumented "
        f"({profile['profiled_control_steps_per_s']:.0f} steps/s; "
        f"{profile['match_control_steps_per_s']:.0f} without the timers)"
    )
    for region, r in profile["regions"].items():
        print(
            f"  {region:<34} {r['ms_per_step']:7.3f} ms  (python callbacks {r['python_callbacks_ms_per_step']:.3f}, "
            f"C++ and glue {r['other_ms_per_step']:.3f})"
        )
        for row in r["callbacks"][:top]:
            print(
                f"      {row['system'][:48]:<48} {row['callback'][:22]:<22} {row['rate']:>9} "
                f"{row['calls_per_step']:6.2f}/step {row['ms_per_step']:7.3f} ms"
            )
    print(
        "  python callbacks by rate: "
        + ", ".join(
            f"{rate} {ms:.3f} ms" for rate, ms in sorted(profile["python_callbacks_ms_per_step_by_rate"].items())
        )
        + " (output calculations by their calls per step)"
    )
