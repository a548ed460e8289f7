"""Our side of the paired comparison with the challenge's own baseline in the challenge's world.

The reference side (``reference_side.py``, run in a separate environment with the challenge's
public code) plays the challenge's baseline on given puck starts and writes per-step traces. This
script plays our BaselineAgent in our world on the same starts and compares:

    python paired.py starts --out starts.json                    # our seeded starts (seed 7)
    python paired.py trace --task defend --out ours_defend.json  # ours on our starts ...
    python paired.py trace --task defend --starts ref_starts_defend.json --out ours_on_ref.json
                                                                 # ... or on the reference's starts
    python paired.py compare ref_defend.json ours_defend.json    # paired outcome and divergence
    python paired.py fit-drift ref_defend.json --values 0 0.25 0.35 0.5
                                                                 # the mallet law against the contacts
    python paired.py trace --task defend --robot planar --law '{"mallet_normal_drift": 0}' --out o.json
                                                                 # ours under another puck law
    python paired.py trace --task defend --robot planar --inject ref_planar_defend.json --out o.json
                                                                 # ours from the reference's puck state
                                                                 # 2 steps after the first divergence
    python paired.py game-trace --seed 0 --out ours_game0.npz    # our baseline against itself, traced
    python paired.py game-shots trace_seed0.npz [...]            # goals, own goals, shots on goal and the
                                                                 # back-band PREPARE runs of traced games
    python paired.py game-situations trace_seed4.npz --tactic SMASH --lead 10 --window 400
                                                                 # the reference's game states played on
                                                                 # in our world by our baselines

Frames: pucks in the table frame T (the reference's world frame), commands and ee in our
robot's frame R (x_R = x_T + 1.51). Steps are recorded after each control step, 1-based.
"""

import argparse
import dataclasses
import json
import math
import sys

import numpy as np

from airhockey.diagrams.baseline_agent import BaselineAgent, BaselineAgentConfig
from airhockey.diagrams.harness.evaluation import MakeTaskWorld, StartTaskEpisode, load_agent
from airhockey.diagrams.harness.task_episodes import HORIZON, TaskEpisodes, TaskStart
from airhockey.diagrams.simulate import WorldSimulation
from airhockey.systems.noise_injector import NoiseModel
from airhockey.systems.robot_kinematics import RobotKinematics
from airhockey.systems.table_geometry import TableGeometry

SEED = 7
TASKS = ("defend", "prepare", "hit")


class GivenStarts(TaskEpisodes):
    """A task's end and success rules with starts read from a file (x, y, yaw, vx, vy, yaw_rate in T)."""

    def __init__(self, task, rows, kind="iiwa"):
        super().__init__(task, kind, SEED)
        self.rows = rows

    def start(self, episode):
        r = self.rows[episode]
        return TaskStart(np.array([r["x"], r["y"], r.get("yaw", 0.0), r["vx"], r["vy"], r.get("yaw_rate", 0.0)]))


class Player:
    """Our BaselineAgent in our world (noise off, the agent's step taken as 1 ms), one task."""

    def __init__(self, task, starts=None, kind="iiwa", qp=None):
        self.task = task
        self.world, self.chain = MakeTaskWorld(kind, NoiseModel.off(), task == "hit" and kind == "iiwa")
        self.sim = WorldSimulation(self.world, seed=SEED)
        if qp:  # the task's baseline with AnchoredQpConfig fields replaced
            config = BaselineAgentConfig.for_task(task)
            config = dataclasses.replace(config, qp=dataclasses.replace(config.qp, **json.loads(qp)))
            self.agent = BaselineAgent(kind, self.world.control_period, config)
        else:
            self.agent = load_agent("baseline", kind, self.world.control_period, task)
        self.episodes = GivenStarts(task, starts, kind) if starts is not None else TaskEpisodes(task, kind, SEED)
        self.kin = RobotKinematics(kind)
        self.n = self.kin.n
        impacts = self.world.puck_impacts
        self.defaults = impacts.GetParameters(impacts.GetMyContextFromRoot(self.sim.context))

    def play(self, k, steps=HORIZON, law=None, record=True, inject=None, lag=2):
        """(success, steps) of episode k; ``law``: puck physics parameters replacing the defaults.
        ``inject``: the reference's steps of episode k; ``lag`` steps after the puck's first
        divergence from them (2 mm, 0.05 m/s) the puck takes the reference's x, y, vx, vy there."""
        w, sim = self.world, self.sim
        StartTaskEpisode(sim, self.chain, self.episodes.start(k), SEED * 100_003 + k)
        ctx = sim.context
        impacts = w.puck_impacts
        impacts.SetParameters(impacts.GetMyMutableContextFromRoot(ctx), **{**self.defaults, **(law or {})})
        self.agent.reset()
        observation = w.diagram.GetOutputPort("home_noisy_observation")
        w.diagram.GetInputPort("home_agent_step_time").FixValue(ctx, [0.001])
        serves = w.referee_status(ctx)["serves"]
        out, success, diverged = [], False, None
        for step in range(1, steps + 1):
            sim.step({"home": np.asarray(self.agent.draw_action(observation.Eval(ctx)), float)})
            puck = w.puck_state(ctx)
            if inject is not None and step <= len(inject):
                ref = np.asarray(inject[step - 1]["puck"], float)
                ours = puck[[0, 1, 3, 4]]
                if diverged is None and (
                    np.max(np.abs(ref[:2] - ours[:2])) > 0.002 or np.max(np.abs(ref[2:] - ours[2:])) > 0.05
                ):
                    diverged = step
                if diverged is not None and step == diverged + lag:
                    w.SetPuckState(ctx, [ref[0], ref[1], puck[2], ref[2], ref[3], puck[5]])
                    puck = w.puck_state(ctx)
            counts = w.contact_counts(ctx)
            m = self.agent.memory
            row = {"puck": [float(puck[i]) for i in (0, 1, 3, 4)], "rim": counts["rim_bounces"]}
            row["hits"] = counts["mallet_hits_by_side"].get("home", 0)
            if record:
                q = w.robot_state(ctx, "home")[: self.n]
                row |= {"tactic": m.tactic.name, "x_cmd": [float(a) for a in m.x_cmd[:2]]}
                row |= {"ee": [float(a) for a in self.kin.ee_position(q)[:2]]}
            out.append(row)
            status = w.referee_status(ctx)
            ended, success = self.episodes.status(
                puck,
                goals_for=status["goals_home"],
                goals_against=status["goals_away"],
                reset=status["serves"] > serves,
                steps=step,
            )
            if ended:
                break
        return bool(success), out


def first_divergence(ref_steps, our_steps, key, tol, velocity_tol=None):
    """0-based index of the first step where ``key`` differs by more than ``tol`` (positions) or,
    for the puck, its velocity by more than ``velocity_tol``; None when they agree throughout."""
    for i in range(min(len(ref_steps), len(our_steps))):
        a, b = np.asarray(ref_steps[i][key], float), np.asarray(our_steps[i][key], float)
        if np.max(np.abs(a[:2] - b[:2])) > tol:
            return i
        if velocity_tol is not None and np.max(np.abs(a[2:] - b[2:])) > velocity_tol:
            return i
    return None


def cmd_starts(args):
    out = {}
    for task in TASKS:
        e = TaskEpisodes(task, "iiwa", SEED)
        rows = []
        for k in range(args.episodes):
            p = e.start(k).puck
            rows.append(dict(episode=k, x=p[0], y=p[1], yaw=p[2], vx=p[3], vy=p[4], yaw_rate=p[5]))
        out[task] = rows
    json.dump({"frame": "T", "seed": SEED, "starts": out}, open(args.out, "w"), indent=1)


def cmd_trace(args):
    starts = None
    if args.starts:
        data = json.load(open(args.starts))
        starts = data["starts"][args.task] if "starts" in data else data
    player = Player(args.task, starts, args.robot, args.qp)
    n = args.episodes if starts is None else min(args.episodes, len(starts))
    law = json.loads(args.law) if args.law else None
    inject = {e["episode"]: e["steps"] for e in json.load(open(args.inject))["episodes"]} if args.inject else {}
    episodes = []
    for k in range(n):
        success, steps = player.play(k, law=law, inject=inject.get(k))
        episodes.append({"episode": k, "success": int(success), "length": len(steps), "steps": steps})
        print(f"\r{args.task} {k + 1}/{n}", end="", file=sys.stderr, flush=True)
    print(file=sys.stderr)
    rate = float(np.mean([e["success"] for e in episodes]))
    json.dump({"success_rate": rate, "episodes": episodes}, open(args.out, "w"))
    print(f"{args.task}: ours {rate:.3f} over {n} episodes -> {args.out}")


def cmd_compare(args):
    ref = {e["episode"]: e for e in json.load(open(args.ref))["episodes"]}
    ours = {e["episode"]: e for e in json.load(open(args.ours))["episodes"]}
    ks = sorted(set(ref) & set(ours))
    r = np.array([int(ref[k]["success"]) for k in ks])
    o = np.array([int(ours[k]["success"]) for k in ks])
    both, ref_only, ours_only = int(np.sum(r & o)), int(np.sum(r & (1 - o))), int(np.sum(o & (1 - r)))
    result = {"episodes": len(ks), "reference": float(r.mean()), "ours": float(o.mean())}
    result |= {"both": both, "reference_only": ref_only, "ours_only": ours_only}
    # an exact two-sided sign test on the discordant pairs (McNemar)
    n = ref_only + ours_only
    tail = sum(math.comb(n, i) for i in range(min(ref_only, ours_only) + 1)) / 2**n if n else 1.0
    result["discordant_p"] = min(1.0, 2 * tail)
    if all(ref[k]["steps"] and "x_cmd" in ref[k]["steps"][0] for k in ks):
        puck_div, cmd_first = [], 0
        for k in ks:
            a, b = ref[k]["steps"], ours[k]["steps"]
            dp = first_divergence(a, b, "puck", 0.005)
            dc = first_divergence(a, b, "x_cmd", 0.005)
            puck_div.append(dp)
            cmd_first += dc is not None and (dp is None or dc < dp)
        steps = [d + 1 for d in puck_div if d is not None]
        result["puck_divergence_step_median"] = float(np.median(steps)) if steps else None
        result["commands_diverged_before_the_puck"] = int(cmd_first)
    print(json.dumps(result, indent=1))
    if args.json:
        json.dump(result, open(args.json, "w"), indent=1)


def contact_events(player, ref_episodes):
    """(episode, index, reference puck velocity) of every paired episode whose first divergence
    is our mallet's first hit with no rim bounce from two steps before it to two steps after, the
    reference's puck then clear of the rims: the reference's velocity two steps on is the label."""
    table = TableGeometry()
    rim_y, end_x = table.half_width - table.puck_radius, table.half_length - table.puck_radius
    events = []
    for e in ref_episodes:
        k, ref_steps = e["episode"], e["steps"]
        _, ours = player.play(k, min(len(ref_steps), 120), record=False)
        i0 = first_divergence(ref_steps, ours, "puck", 0.002, 0.05)
        if i0 is None or i0 < 2 or i0 + 2 >= min(len(ours), len(ref_steps)):
            continue
        if not ours[i0]["hits"] > ours[i0 - 2]["hits"] or ours[i0 + 2]["rim"] != ours[i0 - 2]["rim"]:
            continue
        after = ref_steps[i0 + 2]["puck"]
        if abs(after[1]) > rim_y - 0.01 or abs(after[0]) > end_x - 0.01:
            continue
        events.append((k, i0, np.array(after[2:4])))
    return events


def cmd_fit_drift(args):
    data = json.load(open(args.ref))
    player = Player(args.task, kind=args.robot)
    events = contact_events(player, data["episodes"])
    print(f"{len(events)} contact events", file=sys.stderr)
    rows = []
    for value in args.values:
        errors = []
        for k, i0, v_ref in events:
            _, ours = player.play(k, i0 + 3, law={"mallet_normal_drift": value}, record=False)
            errors.append(np.array(ours[i0 + 2]["puck"][2:4]) - v_ref)
        e = np.array(errors)
        rows.append({"mallet_normal_drift": value, "rms": float(np.sqrt(np.mean(np.sum(e * e, axis=1))))})
        rows[-1]["mean_error"] = [float(x) for x in e.mean(axis=0)]
        print(json.dumps(rows[-1]))
    if args.json:
        json.dump({"task": args.task, "events": len(events), "fit": rows}, open(args.json, "w"), indent=1)


def cmd_game_trace(args):
    """Our baseline against itself in our world, noise off, traced per control step in the format of
    reference_side/run_tournament.py --trace, with the goals from our referee (its serve has
    already replaced the puck when a step ends an episode)."""
    from airhockey.diagrams.harness.match import RunMatch, agent_mode
    from airhockey.diagrams.scenario import load_scenario

    keys = (
        "puck",
        "mallet_contacts",
        "episode_end",
        "goal",
        "tactic_home",
        "tactic_away",
        "ee_home",
        "ee_away",
        "puck_yaw_rate",
    )
    trace = {k: [] for k in keys}
    last = {"goals_home": 0.0, "goals_away": 0.0, "serves": 0.0}

    def on_step(step, sim, players):
        world = sim.world
        puck = world.puck_state(sim.context)
        status = world.referee_status(sim.context)
        goal = int(status["goals_home"] > last["goals_home"]) - int(status["goals_away"] > last["goals_away"])
        trace["puck"].append([float(puck[i]) for i in (0, 1, 3, 4)])
        trace["puck_yaw_rate"].append(float(puck[5]))
        trace["mallet_contacts"].append(int(world.mallet_hit_count(sim.context)))
        trace["episode_end"].append(bool(status["serves"] > last["serves"]))
        trace["goal"].append(goal)
        for side in ("home", "away"):
            trace[f"tactic_{side}"].append(agent_mode(players[side]))
            ee_T = world.robot(side).frame.point_to_table(world.ee_position(sim.context, side))
            trace[f"ee_{side}"].append([float(v) for v in ee_T[:2]])
        last.update({k: status[k] for k in last})

    summary = RunMatch(
        load_scenario("iiwa_vs_iiwa"),
        {"home": "baseline", "away": "baseline"},
        steps=args.steps,
        seed=args.seed,
        noise=NoiseModel.off(),
        on_step=on_step,
    )
    np.savez_compressed(args.out, **{k: np.asarray(v) for k, v in trace.items()})
    print(json.dumps({k: summary[k] for k in ("goals", "shots_on_goal", "faults")}))


BACK_BAND = 0.71  # [m] from the centre line (T): x_R < 0.8, where PREPARE pushes toward the end wall
DEPTH_SIGN = {"home": -1.0, "away": 1.0}  # x (T) times this: the depth into that side's half


def _goal_sign(d, k, table) -> int:
    """+1 home scored, -1 away scored, 0 no goal at step k of a game trace."""
    if "goal" in d:
        return int(d["goal"][k])
    x, y = d["puck"][k][:2]
    return (1 if x > 0 else -1) if abs(y) <= table.goal_half_width and abs(x) > table.half_length else 0


def cmd_game_shots(args):
    """Per game trace: goals, own goals (the last mallet contact before the goal by the conceding
    side's mallet, the nearer of the two mallets, where the trace has them), shots on goal by our
    match's ShotCounter (the same rule and nominal rim law as `airhockey tournament`), and the
    PREPARE runs that start with the puck in the own back band (deeper than BACK_BAND from the
    centre line) and how each ends within 4 s: an own goal, the puck out forward (shallower than
    0.5 m), the other goal, a reset, or still there."""
    from airhockey.diagrams.harness.match import ShotCounter
    from airhockey.diagrams.scenario import load_scenario
    from airhockey.diagrams.world import MakeWorld

    scenario = load_scenario("iiwa_vs_iiwa")
    world = MakeWorld(scenario)
    table = scenario.table.geometry()
    context = world.diagram.CreateDefaultContext()
    new_counter = lambda: ShotCounter.for_world(world, context, table)  # noqa: E731
    rows = []
    for path in args.traces:
        d = dict(np.load(path))  # an NpzFile reads an array again at every lookup
        P, C, E = d["puck"], d["mallet_contacts"], d["episode_end"]
        counter = new_counter()
        shots = {"home": 0, "away": 0}
        goals = {"home": 0, "away": 0}
        own_goals = {"home": 0, "away": 0}  # conceded by that side's own last touch
        for k, (x, y, vx, vy) in enumerate(P):
            counter.update([x, y, 0.0, vx, vy, 0.0], int(C[k]))
            g = _goal_sign(d, k, table)
            if g:
                scorer = "home" if g > 0 else "away"
                goals[scorer] += 1
                conceding = "away" if g > 0 else "home"
                j = k - 1 if "goal" in d else k  # our trace's last step already holds the serve
                while j > 0 and C[j] == C[j - 1]:
                    j -= 1
                if f"ee_{conceding}" in d and j > 0:
                    near = {s: float(np.hypot(*(d[f"ee_{s}"][j] - P[j][:2]))) for s in DEPTH_SIGN}
                    own_goals[conceding] += int(near[conceding] < near[scorer])
            if E[k]:
                for side in shots:
                    shots[side] += counter.shots[side]
                counter = new_counter()
        for side in shots:
            shots[side] += counter.shots[side]
        prepare = {}
        if "tactic_home" in d:
            for side, sign in DEPTH_SIGN.items():
                tactic, depth = d[f"tactic_{side}"], P[:, 0] * sign
                k, free_from = 1, 0
                while k < len(P):
                    if (
                        k >= free_from
                        and tactic[k] == "PREPARE"
                        and tactic[k - 1] != "PREPARE"
                        and depth[k] > BACK_BAND
                    ):
                        end, j = "stays", k
                        for j in range(k, min(len(P), k + 200)):
                            g = _goal_sign(d, j, table)
                            if g:
                                end = "own_goal" if (g > 0) == (side == "away") else "other_goal"
                                break
                            if E[j]:
                                end = "reset"
                                break
                            if depth[j] < 0.5:
                                end = "out_forward"
                                break
                        prepare[end] = prepare.get(end, 0) + 1
                        free_from = j + 1
                    k += 1
        rows.append(
            {
                "trace": path,
                "steps": int(len(P)),
                "goals": goals,
                "own_goals_conceded": own_goals if "ee_home" in d else None,
                "shots_on_goal": shots,
                "back_band_prepare": prepare or None,
            }
        )
        print(json.dumps(rows[-1]))
    if args.json:
        json.dump(
            {"shot_law": new_counter().law, "back_band": BACK_BAND, "games": rows}, open(args.json, "w"), indent=1
        )


def _tactic_starts(d, side: str, tactic: str, lead: int):
    """Steps k where ``side`` starts ``tactic`` with no mallet contact and no reset in the ``lead``
    steps before; a PREPARE only with the puck in the side's back band."""
    sign = DEPTH_SIGN[side]
    P, C, tactics = d["puck"], d["mallet_contacts"], d[f"tactic_{side}"]
    for k in range(lead + 1, len(P)):
        if tactics[k] == tactic and tactics[k - 1] != tactic:
            if tactic == "PREPARE" and P[k][0] * sign <= BACK_BAND:
                continue
            if C[k] == C[k - lead] and not np.any(d["episode_end"][k - lead : k]):
                yield k


def _situation_end(P, goal, ends, sign: float, start: int, steps: int, forward: bool = True) -> str:
    """How a situation of the side with depth sign ``sign`` ended from ``start`` on: a goal either
    way, a reset, (with ``forward``) the puck out of the back band forward, or none of them."""
    for j in range(start, min(len(P), start + steps)):
        if goal[j]:
            return "own_goal" if (goal[j] > 0) == (sign > 0) else "other_goal"
        if ends[j]:
            return "reset"
        if forward and P[j][0] * sign < 0.5:
            return "out_forward"
    return "stays" if forward else "no_goal"


def _speed_before(ee, hit) -> float:
    """The mallet's largest speed over the 3 control steps up to a contact step (20 ms
    differences), NaN without a contact."""
    if hit is None or hit < 1:
        return float("nan")
    ee = np.asarray(ee, float)
    return float(max(np.linalg.norm(ee[i] - ee[i - 1]) / 0.02 for i in range(max(1, hit - 3), hit + 1)))


def _percentiles(values) -> dict:
    v = np.asarray([x for x in values if np.isfinite(x)], float)
    if not len(v):
        return {"n": 0}
    q = np.percentile(v, [25, 50, 75])
    return {
        "n": int(len(v)),
        "p25": float(q[0]),
        "median": float(q[1]),
        "p75": float(q[2]),
        "above_1_2": int(np.sum(v > 1.2)),
    }


def cmd_game_situations(args):
    """Replays the reference's game situations in our world: the reference's puck state (with its
    yaw rate where the trace has it) ``lead`` steps before one of its baselines started ``tactic``
    (PREPARE: with the puck in that side's back band), both of our robots at home at rest (with
    ``--reference-joints``: at the reference's joints and their velocities) and our baselines
    fresh (READY),
    noise off; each situation's outcome for that side within ``window`` steps of the reference's
    tactic start, beside the reference's, and the side's mallet speed at its first contact.
    PREPARE's outcomes include the puck leaving the back band."""
    from airhockey.diagrams.agent_chain import MakeNoisyWorld
    from airhockey.diagrams.harness.match import agent_mode
    from airhockey.diagrams.scenario import load_scenario

    scenario = load_scenario("iiwa_vs_iiwa")
    world, _ = MakeNoisyWorld(scenario, NoiseModel.off(), agent_state=False)
    table = scenario.table.geometry()
    observation = {side: world.diagram.GetOutputPort(f"{side}_noisy_observation") for side in world.sides}
    step_time = {side: world.diagram.GetInputPort(f"{side}_agent_step_time") for side in world.sides}
    config = BaselineAgentConfig()
    if args.qp:
        config = dataclasses.replace(config, qp=dataclasses.replace(config.qp, **json.loads(args.qp)))
    agents = {side: BaselineAgent(world.robot(side).spec.kind, world.control_period, config) for side in world.sides}
    sim = WorldSimulation(world, seed=0)
    rows, pairs = [], {}
    ee_speeds = {"reference": [], "ours": []}  # the side's mallet speed at its first contact
    for path in args.traces:
        d = dict(np.load(path))  # an NpzFile reads an array again at every lookup
        needed = {"puck", "mallet_contacts", "episode_end", "tactic_home", "tactic_away"}
        needed |= {"ee_home", "ee_away", "q_home", "q_away"} if args.reference_joints else set()
        if needed - set(d):
            raise SystemExit(f"{path} lacks {sorted(needed - set(d))}: trace it with run_tournament.py --trace")
        ref_goal = np.array([_goal_sign(d, k, table) for k in range(len(d["puck"]))])
        spin = d["puck_yaw_rate"] if "puck_yaw_rate" in d else np.zeros(len(d["puck"]))
        for side, sign in DEPTH_SIGN.items():
            forward = args.tactic == "PREPARE"
            for k in _tactic_starts(d, side, args.tactic, args.lead):
                ref_end = _situation_end(d["puck"], ref_goal, d["episode_end"], sign, k, args.window, forward)
                sim.reset(0)
                for agent in agents.values():
                    agent.reset()
                x, y, vx, vy = d["puck"][k - args.lead]
                world.SetPuckState(sim.context, [x, y, 0.0, vx, vy, float(spin[k - args.lead])])
                if args.reference_joints:  # at its joints, moving at their central difference
                    j = k - args.lead
                    for s in world.sides:
                        q = d[f"q_{s}"]
                        world.SetRobotState(sim.context, s, q[j], (q[j + 1] - q[j - 1]) / (2 * world.control_period))
                P, goal, ends, tactics, ee = [], [], [], [], []
                hits = world.mallet_hit_count(sim.context)
                first_hit = None
                scored = {"goals_home": 0.0, "goals_away": 0.0}
                for _ in range(args.lead + args.window):
                    commands = {}
                    for s in world.sides:
                        step_time[s].FixValue(sim.context, [0.0])
                        commands[s] = agents[s].draw_action(observation[s].Eval(sim.context))
                    _, serve = sim.step(commands)
                    status = world.referee_status(sim.context)
                    g = int(status["goals_home"] > scored["goals_home"]) - int(
                        status["goals_away"] > scored["goals_away"]
                    )
                    scored = {key: status[key] for key in scored}
                    puck = world.puck_state(sim.context)
                    P.append([puck[0], puck[1]])
                    goal.append(g)
                    ends.append(serve is not None)
                    tactics.append(agent_mode(agents[side]))
                    ee.append(world.robot(side).frame.point_to_table(world.ee_position(sim.context, side))[:2])
                    if first_hit is None and world.mallet_hit_count(sim.context) > hits:
                        first_hit = len(ee) - 1
                    if serve is not None:
                        break
                ours = _situation_end(np.array(P), goal, ends, sign, args.lead, args.window, forward)
                took = args.tactic in tactics
                rows.append(
                    {
                        "trace": path,
                        "step": int(k),
                        "side": side,
                        "reference": ref_end,
                        "ours": ours,
                        "ours_took_it": took,
                    }
                )
                if "ee_home" in d:
                    ref_ee = d[f"ee_{side}"][k - args.lead : k + args.window]
                    C = d["mallet_contacts"][k - args.lead : k + args.window]
                    ref_hit = next((i for i in range(1, len(C)) if C[i] > C[0]), None)
                    ee_speeds["reference"].append(_speed_before(ref_ee, ref_hit))
                    ee_speeds["ours"].append(_speed_before(ee, first_hit))
                    rows[-1]["ee_speed_at_first_contact"] = {w: ee_speeds[w][-1] for w in ee_speeds}
                pairs[(ref_end, ours)] = pairs.get((ref_end, ours), 0) + 1
                print(json.dumps(rows[-1]), flush=True)
    table_rows = {f"{a} / {b}": n for (a, b), n in sorted(pairs.items())}
    speeds = {who: _percentiles(v) for who, v in ee_speeds.items()}
    print(json.dumps({"reference / ours": table_rows, "ee_speed_at_first_contact": speeds}))
    if args.json:
        record = {"tactic": args.tactic, "lead": args.lead, "window": args.window, "qp": args.qp}
        record |= {"reference_joints": args.reference_joints, "pairs": table_rows}
        record["ee_speed_at_first_contact"] = speeds
        json.dump(record | {"situations": rows}, open(args.json, "w"), indent=1)


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", required=True)
    p = sub.add_parser("starts")
    p.add_argument("--episodes", type=int, default=100)
    p.add_argument("--out", required=True)
    p = sub.add_parser("trace")
    p.add_argument("--task", choices=TASKS, required=True)
    p.add_argument("--episodes", type=int, default=100)
    p.add_argument("--starts")
    p.add_argument("--robot", choices=("iiwa", "planar"), default="iiwa")
    p.add_argument("--law", help="JSON of puck physics parameters, e.g. '{\"mallet_normal_drift\": 0}'")
    p.add_argument("--inject", help="a reference trace: its puck state replaces ours 2 steps after they part")
    p.add_argument("--qp", help="JSON of AnchoredQpConfig fields for our baseline, e.g. '{\"posture_iterations\": 26}'")
    p.add_argument("--out", required=True)
    p = sub.add_parser("compare")
    p.add_argument("ref")
    p.add_argument("ours")
    p.add_argument("--json")
    p = sub.add_parser("fit-drift")
    p.add_argument("ref")
    p.add_argument("--task", choices=TASKS, default="defend")
    p.add_argument("--values", type=float, nargs="+", default=[0.0, 0.25, 0.35, 0.5])
    p.add_argument("--robot", choices=("iiwa", "planar"), default="iiwa")
    p.add_argument("--json")
    p = sub.add_parser("game-trace")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--steps", type=int, default=15000)
    p.add_argument("--out", required=True)
    p = sub.add_parser("game-situations")
    p.add_argument("traces", nargs="+", help="npz traces of reference_side/run_tournament.py --trace")
    p.add_argument("--tactic", choices=("PREPARE", "DEFEND", "SMASH", "READY"), default="PREPARE")
    p.add_argument("--lead", type=int, default=40, help="steps before the reference's tactic to start from")
    p.add_argument("--window", type=int, default=200, help="steps from the reference's tactic start on")
    p.add_argument("--reference-joints", action="store_true", help="start our arms at the reference's joints, moving")
    p.add_argument("--qp", help="JSON of AnchoredQpConfig fields for our baselines, e.g. '{\"posture_iterations\": 8}'")
    p.add_argument("--json")
    p = sub.add_parser("game-shots")
    p.add_argument("traces", nargs="+", help="npz traces of reference_side/run_tournament.py --trace")
    p.add_argument("--json")
    args = parser.parse_args(argv)
    commands = {"starts": cmd_starts, "trace": cmd_trace, "compare": cmd_compare, "fit-drift": cmd_fit_drift}
    commands.update(
        {"game-trace": cmd_game_trace, "game-shots": cmd_game_shots, "game-situations": cmd_game_situations}
    )
    commands[args.command](args)


if __name__ == "__main__":
    main()
