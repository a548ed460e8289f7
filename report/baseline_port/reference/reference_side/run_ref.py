#!/usr/bin/env python
"""Measurement harness: run the public Air Hockey Challenge 2023 baseline agent on 7dof-defend / 7dof-prepare.

Usage (from anywhere):
    /tmp/ref/venv/bin/python /tmp/ref/run_ref.py sanity  [--task defend] [--n 20] [--seed 0]
    /tmp/ref/venv/bin/python /tmp/ref/run_ref.py starts  --task defend|prepare [--n 100] [--out PATH]

'sanity' uses the env's own random setup(); 'starts' imposes the puck states from /tmp/ref/starts.json.
"""

import argparse
import json
import os
import sys
import time

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.join(HERE, "src"))
sys.path.insert(0, HERE)

import numpy as np  # noqa: E402
from air_hockey_challenge.framework.air_hockey_challenge_wrapper import AirHockeyChallengeWrapper  # noqa: E402
from baseline.baseline_agent.baseline_agent import build_agent  # noqa: E402
from common import install_start_hook, play_episode  # noqa: E402

ENV_NAMES = {
    ("iiwa", "defend"): "7dof-defend",
    ("iiwa", "prepare"): "7dof-prepare",
    ("planar", "defend"): "3dof-defend",
}


def install_start_override(env):
    """``common.install_start_hook`` with the single-robot env's robot setup (AirHockeySingle.setup)."""
    if env.env_info["robot"]["n_joints"] == 3:
        from air_hockey_challenge.environments.planar.single import AirHockeySingle
    else:
        from air_hockey_challenge.environments.iiwas.env_single import AirHockeySingle
    install_start_hook(env, AirHockeySingle.setup)  # robot init + universal joint + mj_fwdPosition


def run_episode(env, agent, start=None, record=True, horizon=None):
    return play_episode(env, agent, start, record, horizon)


def main():
    p = argparse.ArgumentParser()
    p.add_argument("mode", choices=["sanity", "starts"])
    p.add_argument("--task", default="defend", choices=["defend", "prepare"])
    p.add_argument("--robot", default="iiwa", choices=["iiwa", "planar"])
    p.add_argument("--n", type=int, default=None)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--out", default=None)
    p.add_argument("--starts", default=os.path.join(HERE, "starts.json"))
    args = p.parse_args()

    np.random.seed(args.seed)
    env = AirHockeyChallengeWrapper(ENV_NAMES[(args.robot, args.task)], interpolation_order=3)
    agent = build_agent(env.env_info)
    install_start_override(env)

    t_all = time.time()
    episodes = []
    if args.mode == "sanity":
        n = args.n or 20
        for i in range(n):
            ep = run_episode(env, agent, None, record=False)
            ep["episode"] = i
            episodes.append(ep)
            print(
                f"[{args.task} random] ep {i:3d} success={ep['success']} len={ep['length']:3d} "
                f"absorbing={ep['absorbing']} mean_step={ep['mean_step_time'] * 1e3:.1f}ms",
                flush=True,
            )
    else:
        starts = json.load(open(args.starts))["starts"][args.task]
        if args.n:
            starts = starts[: args.n]
        for s in starts:
            ep = run_episode(env, agent, s, record=True)
            ep["episode"] = int(s["episode"])
            ep["start"] = s
            fx, fy = ep["first_obs_puck_robot_frame"][:2]
            print(
                f"[{args.task} starts] ep {ep['episode']:3d} start=({s['x']:+.3f},{s['y']:+.3f}) "
                f"first_obs_robot=({fx:.3f},{fy:+.3f}) [expect x+1.51={s['x'] + 1.51:.3f}] "
                f"success={ep['success']} len={ep['length']:3d} absorbing={ep['absorbing']} "
                f"mean_step={ep['mean_step_time'] * 1e3:.1f}ms",
                flush=True,
            )
            episodes.append(ep)

    sr = float(np.mean([e["success"] for e in episodes]))
    mst = float(np.mean([e["mean_step_time"] for e in episodes]))
    print(
        f"== {args.mode} {args.task}: success_rate={sr:.3f} over {len(episodes)} episodes; "
        f"agent mean draw_action time={mst * 1e3:.2f} ms; wall={time.time() - t_all:.0f}s",
        flush=True,
    )
    result = {
        "task": ENV_NAMES[(args.robot, args.task)],
        "mode": args.mode,
        "success_rate": sr,
        "n_episodes": len(episodes),
        "agent_mean_step_time_s": mst,
        "frames": {
            "puck": "world/table frame (origin table centre), [x, y, vx, vy] after the step",
            "x_cmd, ee, predicted_state": "robot base frame (world x + 1.51); *_world = world frame",
            "predicted_time": "agent.state.predicted_time (s)",
        },
        "episodes": episodes,
    }
    out = args.out or (
        os.path.join(HERE, f"ref_{'planar_' if args.robot == 'planar' else ''}{args.task}.json")
        if args.mode == "starts"
        else os.path.join(HERE, f"sanity_{args.task}.json")
    )
    with open(out, "w") as f:
        json.dump(result, f)
    print("wrote", out)


if __name__ == "__main__":
    main()
