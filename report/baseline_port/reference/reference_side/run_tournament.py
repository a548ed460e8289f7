#!/usr/bin/env python
"""Baseline vs baseline in the challenge's "tournament" env, following evaluate_tournament._run_single_tournament:
agent_1 = build_agent(env_info) (BaselineAgent, agent_id=1), agent_2 = BaselineAgent(env_info, 2), each fed its half of
the observation (SimpleTournamentAgentWrapper), and ChallengeCore._step's 0.02 s time limit (an action that took longer is
replaced by the previous action with zeroed velocity). Episodes reset on absorbing or at the 45000-step horizon
(mushroom Core.evaluate(n_steps=...)).

    venv/bin/python run_tournament.py --seed 0 --steps 15000 [--out tournament_seed0.json] [--no-time-limit]
        [--trace trace_seed0.npz]

--trace writes, per control step, the puck [x, y, vx, vy] (world frame = the table's centre) after the
step, the running count of 1 ms substeps with a puck/mallet contact (either robot), whether the step
ended an episode, both agents' tactics, both mallets' [x, y], the puck's yaw rate and both arms' joints, for ``paired.py game-shots`` to count shots on goal with our match's ShotCounter.
"""

import argparse
import json
import os
import sys
import time

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.join(HERE, "src"))
import numpy as np  # noqa
from air_hockey_challenge.framework.air_hockey_challenge_wrapper import AirHockeyChallengeWrapper  # noqa
from baseline.baseline_agent.baseline_agent import build_agent, BaselineAgent  # noqa


def main():
    p = argparse.ArgumentParser()
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--steps", type=int, default=15000)
    p.add_argument("--out", default=None)
    p.add_argument("--no-time-limit", action="store_true")
    p.add_argument("--trace", default=None)
    args = p.parse_args()
    time_limit = None if args.no_time_limit else 0.02

    np.random.seed(args.seed)  # before the env: AirHockeyTournament.__init__ draws start_side
    env = AirHockeyChallengeWrapper("tournament", interpolation_order=(3, 3))
    base = env.base_env
    a1 = build_agent(env.env_info)
    a2 = BaselineAgent(env.env_info, 2)
    L, G = env.env_info["table"]["length"], env.env_info["table"]["goal_width"]
    init = base.init_state
    trace = {
        "puck": [],
        "mallet_contacts": [],
        "episode_end": [],
        "tactic_home": [],
        "tactic_away": [],
        "ee_home": [],
        "ee_away": [],
        "puck_yaw_rate": [],
        "q_home": [],
        "q_away": [],
    }
    contacts = [0]
    if args.trace:
        ids_puck = base.collision_groups["puck"]
        ids_ee = set(base.collision_groups["robot_1/ee"]) | set(base.collision_groups["robot_2/ee"])

        def post_step():  # observes only: counts substeps with a puck/mallet contact
            d = base._data
            for i in range(d.ncon):
                g1, g2 = d.contact[i].geom1, d.contact[i].geom2
                if (g1 in ids_puck and g2 in ids_ee) or (g2 in ids_puck and g1 in ids_ee):
                    contacts[0] += 1
                    return

        base._simulation_post_step = post_step

    def reset():
        a1.episode_start()
        a2.episode_start()
        o = env.reset()
        prev = [np.vstack([init, np.zeros_like(init)]), np.vstack([init, np.zeros_like(init)])]
        return o, prev

    # mushroom Core.reset: agent.episode_start() then mdp.reset()
    obs, prev = reset()
    ep_steps = 0
    n_eps = 1
    events = []  # per absorbing/horizon end
    counts = {
        "goal_in_away_goal(agent1_scores)": 0,
        "goal_in_home_goal(agent2_scores)": 0,
        "fault_home": 0,
        "fault_away": 0,
        "stuck_middle": 0,
        "other_absorbing": 0,
        "horizon": 0,
    }
    overtime = [0, 0]
    tmax = [0.0, 0.0]
    tsum = [0.0, 0.0]
    info = {"score": [0, 0], "faults": [0, 0]}
    t_all = time.time()
    for step in range(1, args.steps + 1):
        o1, o2 = np.split(obs, 2)
        t0 = time.time()
        act1 = a1.draw_action(o1)
        t1 = time.time() - t0
        t0 = time.time()
        act2 = a2.draw_action(o2)
        t2 = time.time() - t0
        for k, t in enumerate((t1, t2)):
            tmax[k] = max(tmax[k], t)
            tsum[k] += t
        if time_limit:
            if t1 > time_limit:
                act1 = prev[0]
                act1[1] = 0
                overtime[0] += 1
            if t2 > time_limit:
                act2 = prev[1]
                act2[1] = 0
                overtime[1] += 1
        prev = [act1.copy(), act2.copy()]
        faults_b = list(info["faults"])
        obs, r, absorbing, info = env.step((act1, act2))
        ep_steps += 1
        last = absorbing or ep_steps >= env.info.horizon
        if args.trace:
            d = base._data
            trace["puck"].append(
                [float(d.joint(j).qpos[0]) for j in ("puck_x", "puck_y")]
                + [float(d.joint(j).qvel[0]) for j in ("puck_x", "puck_y")]
            )
            trace["puck_yaw_rate"].append(float(d.joint("puck_yaw").qvel[0]))
            for key, robot in (("q_home", "iiwa_1"), ("q_away", "iiwa_2")):
                trace[key].append([float(d.joint(f"{robot}/joint_{i}").qpos[0]) for i in range(1, 8)])
            trace["mallet_contacts"].append(contacts[0])
            trace["episode_end"].append(bool(last))
            trace["tactic_home"].append(a1.state.tactic_current.name)
            trace["tactic_away"].append(a2.state.tactic_current.name)
            trace["ee_home"].append([float(v) for v in base.get_ee(robot=1)[0][:2]])
            trace["ee_away"].append([float(v) for v in base.get_ee(robot=2)[0][:2]])
        if last:
            px, py = float(base._data.joint("puck_x").qpos[0]), float(base._data.joint("puck_y").qpos[0])
            vx, vy = float(base._data.joint("puck_x").qvel[0]), float(base._data.joint("puck_y").qvel[0])
            if not absorbing:
                why = "horizon"
            elif info["faults"][0] > faults_b[0]:
                why = "fault_home"
            elif info["faults"][1] > faults_b[1]:
                why = "fault_away"
            elif abs(py) - G / 2 <= 0 and px > L / 2:
                why = "goal_in_away_goal(agent1_scores)"
            elif abs(py) - G / 2 <= 0 and px < -L / 2:
                why = "goal_in_home_goal(agent2_scores)"
            elif abs(px) < 0.15 and abs(vx) < 0.025:
                why = "stuck_middle"
            else:
                why = "other_absorbing"
            counts[why] += 1
            events.append(
                {
                    "step": step,
                    "episode_steps": ep_steps,
                    "why": why,
                    "puck": [px, py, vx, vy],
                    "score": list(info["score"]),
                    "faults": list(info["faults"]),
                }
            )
            print(
                f"  [seed{args.seed}] step {step}: episode {n_eps} ended after {ep_steps} steps: {why} "
                f"puck=({px:+.3f},{py:+.3f}) score={info['score']} faults={info['faults']}",
                flush=True,
            )
            obs, prev = reset()
            ep_steps = 0
            n_eps += 1
        if step % 1000 == 0:
            print(
                f"[seed{args.seed}] step {step}/{args.steps} score={info['score']} faults={info['faults']} "
                f"episodes={n_eps} overtime={overtime} wall={time.time() - t_all:.0f}s",
                flush=True,
            )
    res = {
        "env": "tournament",
        "seed": args.seed,
        "steps": args.steps,
        "time_limit": time_limit,
        "score": list(info["score"]),
        "faults": list(info["faults"]),
        "goals_scored": {
            "agent1": counts["goal_in_away_goal(agent1_scores)"],
            "agent2": counts["goal_in_home_goal(agent2_scores)"],
        },
        "episode_end_counts": counts,
        "n_episodes_started": n_eps,
        "overtime_actions_replaced": overtime,
        "draw_action_max_s": tmax,
        "draw_action_mean_s": [s / args.steps for s in tsum],
        "wall_s": time.time() - t_all,
        "events": events,
    }
    out = args.out or os.path.join(HERE, f"tournament_seed{args.seed}.json")
    json.dump(res, open(out, "w"), indent=1)
    print("== tournament", json.dumps({k: v for k, v in res.items() if k != "events"}), flush=True)
    print("wrote", out)
    if args.trace:
        np.savez_compressed(args.trace, **{k: np.asarray(v) for k, v in trace.items()})
        print("wrote", args.trace)


if __name__ == "__main__":
    main()
