#!/usr/bin/env python
"""Harness for the challenge's 7dof-hit (with its default figure-8 opponent) and the baseline agent.

    venv/bin/python run_hit.py starts [--n 100] [--out ref_hit.json]      # our starts (starts.json: starts.hit)
    venv/bin/python run_hit.py sanity --seed 0 [--n 100] [--out ...]       # env's own random starts
Per episode: success (info["success"] at the last step), length, opponent touch (MuJoCo contact between the
"puck" and "robot_2/ee" collision groups at any 1 ms substep), our first mallet contact, peak planar ee speed
(finite difference over the 20 ms steps), and the puck planar speed exactly 100 substeps (0.1 s) after our first
mallet-puck contact. Per step the same fields as run_ref.py.
"""

import argparse
import json
import os
import sys
import time

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.join(HERE, "src"))
sys.path.insert(0, HERE)
import mujoco  # noqa
import numpy as np  # noqa
from air_hockey_challenge.environments.iiwas.env_double import AirHockeyDouble  # noqa
from air_hockey_challenge.framework.air_hockey_challenge_wrapper import AirHockeyChallengeWrapper  # noqa
from baseline.baseline_agent.baseline_agent import build_agent  # noqa
from common import install_start_hook, play_episode  # noqa: E402


def install_hooks(env):
    base = env.base_env

    def restart_opponent(base):
        # what IiwaPositionHit.setup does after super().setup(): restart the opponent's figure-8 generator
        base._opponent_agent_gen = base._default_opponent_action_gen()
        base._setup_count_override = getattr(base, "_setup_count_override", 0) + 1

    # the robot part of the setup chain: both robots' init joints, universal joint reset, mj_fwdPosition
    install_start_hook(env, AirHockeyDouble.setup, restart_opponent)

    # contact monitor at every 1 ms substep (observes only)
    ids_puck = base.collision_groups["puck"]
    ids_r1 = base.collision_groups["robot_1/ee"]
    ids_r2 = base.collision_groups["robot_2/ee"]
    base._mon = None

    def post_step():
        m = base._mon
        if m is None:
            return
        m["sub"] += 1
        d = base._data
        for i in range(d.ncon):
            c = d.contact[i]
            g = (c.geom1, c.geom2)
            if (g[0] in ids_puck and g[1] in ids_r2) or (g[1] in ids_puck and g[0] in ids_r2):
                m["opp_touch"] += 1
                if m["opp_first"] is None:
                    m["opp_first"] = m["sub"]
            if (g[0] in ids_puck and g[1] in ids_r1) or (g[1] in ids_puck and g[0] in ids_r1):
                if m["own_first"] is None:
                    m["own_first"] = m["sub"]
        if m["own_first"] is not None:
            m["puck_vmax"] = max(m["puck_vmax"], float(np.hypot(d.joint("puck_x").qvel[0], d.joint("puck_y").qvel[0])))
        if m["own_first"] is not None and m["sub"] == m["own_first"] + 100:
            m["puck_speed_01"] = float(np.hypot(d.joint("puck_x").qvel[0], d.joint("puck_y").qvel[0]))

    base._simulation_post_step = post_step


def run_episode(env, agent, start=None, record=True, horizon=None):
    base = env.base_env
    track = {}

    def on_start():
        base._mon = {
            "sub": 0,
            "opp_touch": 0,
            "opp_first": None,
            "own_first": None,
            "puck_speed_01": None,
            "puck_vmax": 0.0,
        }
        track["ee_prev"], track["peak_v"] = base.get_ee()[0][:2].copy(), 0.0

    def on_step(ee_world):
        v = float(np.linalg.norm(ee_world[:2] - track["ee_prev"]) / base.dt)
        track["peak_v"] = max(track["peak_v"], v)
        track["ee_prev"] = ee_world[:2].copy()
        return {"ee_speed_fd": v}

    result = play_episode(env, agent, start, record, horizon, on_start, on_step)
    m = base._mon
    base._mon = None
    steps = result.pop("steps")
    return result | {
        "opponent_touch": bool(m["opp_touch"] > 0),
        "opponent_touch_substeps": int(m["opp_touch"]),
        "opponent_first_touch_substep": m["opp_first"],
        "own_first_contact_substep": m["own_first"],
        "peak_ee_speed_planar": track["peak_v"],
        "puck_speed_0p1s_after_first_contact": m["puck_speed_01"],
        "puck_speed_max_after_first_contact": (m["puck_vmax"] if m["own_first"] is not None else None),
        "steps": steps,
    }


def summarize(episodes):
    def med(k):
        v = [e[k] for e in episodes if e[k] is not None]
        return (float(np.median(v)) if v else None), len(v)

    pv, _ = med("peak_ee_speed_planar")
    ps, nps = med("puck_speed_0p1s_after_first_contact")
    pm, _ = med("puck_speed_max_after_first_contact")
    return {
        "success_rate": float(np.mean([e["success"] for e in episodes])),
        "n_episodes": len(episodes),
        "n_opponent_touch": int(sum(e["opponent_touch"] for e in episodes)),
        "n_own_contact": int(sum(e["own_first_contact_substep"] is not None for e in episodes)),
        "median_peak_ee_speed_planar": pv,
        "median_puck_speed_0p1s_after_first_contact": ps,
        "n_puck_speed": nps,
        "median_puck_speed_max_after_first_contact": pm,
        "agent_mean_step_time_s": float(np.mean([e["mean_step_time"] for e in episodes])),
    }


def main():
    p = argparse.ArgumentParser()
    p.add_argument("mode", choices=["sanity", "starts"])
    p.add_argument("--n", type=int, default=100)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--out", default=None)
    p.add_argument("--starts", default=os.path.join(HERE, "starts.json"))
    args = p.parse_args()
    np.random.seed(args.seed)
    env = AirHockeyChallengeWrapper("7dof-hit", interpolation_order=3)
    agent = build_agent(env.env_info)
    install_hooks(env)
    out = args.out or (
        os.path.join(HERE, "ref_hit.json")
        if args.mode == "starts"
        else os.path.join(HERE, f"sanity_hit_seed{args.seed}.json")
    )
    t_all = time.time()
    episodes = []
    items = [None] * args.n if args.mode == "sanity" else json.load(open(args.starts))["starts"]["hit"][: args.n]
    for i, s in enumerate(items):
        ep = run_episode(env, agent, s, record=(args.mode == "starts"))
        ep["episode"] = int(s["episode"]) if s else i
        if s:
            ep["start"] = s
        fx, fy = ep["first_obs_puck_robot_frame"][:2]
        chk = (
            f" start=({s['x']:+.3f},{s['y']:+.3f}) first_obs_robot=({fx:.4f},{fy:+.4f}) dx={fx - s['x'] - 1.51:+.1e} dy={fy - s['y']:+.1e}"
            if s
            else ""
        )
        print(
            f"[hit {args.mode} seed{args.seed}] ep {ep['episode']:3d}{chk} success={ep['success']} len={ep['length']:3d} "
            f"opp_touch={ep['opponent_touch']} own_contact={ep['own_first_contact_substep']} "
            f"peak_ee={ep['peak_ee_speed_planar']:.2f} puck_v01={ep['puck_speed_0p1s_after_first_contact']} "
            f"t={time.time() - t_all:.0f}s",
            flush=True,
        )
        episodes.append(ep)
        if (i + 1) % 10 == 0 or i + 1 == len(items):
            res = {
                "task": "7dof-hit",
                "mode": args.mode,
                "seed": args.seed,
                **summarize(episodes),
                "frames": {
                    "puck": "world/table frame (origin table centre), [x, y, vx, vy] after the step",
                    "x_cmd, ee, predicted_state": "robot base frame (world x + 1.51); *_world = world frame",
                    "predicted_time": "agent.state.predicted_time (s)",
                    "ee_speed_fd": "planar |d ee_world| / 0.02 s over this step (m/s)",
                    "puck_speed_0p1s_after_first_contact": "planar puck speed 100 substeps (0.1 s) after the first "
                    "1 ms substep with a puck/iiwa_1-ee contact (m/s)",
                },
                "episodes": episodes,
            }
            with open(out, "w") as f:
                json.dump(res, f)
    sm = summarize(episodes)
    print(f"== hit {args.mode} seed{args.seed}: {json.dumps(sm)} wall={time.time() - t_all:.0f}s", flush=True)
    print("wrote", out)


if __name__ == "__main__":
    main()
