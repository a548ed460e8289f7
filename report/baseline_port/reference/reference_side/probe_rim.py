#!/usr/bin/env python
"""The challenge's rim bounce over the impact phase: a free puck (the table's own XML, no robot)
sent straight at the long rim, its arrival time moved through one 1 ms step in equal parts.

    /tmp/ref/venv/bin/python probe_rim.py [--phases 40] [--speeds 0.1 0.5 1 2 3]

e_n is the normal speed 54 ms after over the normal speed 5 ms before the touch, the puck's
damping over that time divided out; one line per speed, then e_n by phase at 1.3 m/s.
"""

import argparse
import os
import sys

import mujoco
import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
TABLE = os.path.join(HERE, "src", "air_hockey_challenge", "environments", "data", "table.xml")
PUCK_RADIUS, HALF_WIDTH, DT = 0.03165, 0.519, 0.001


def bounce(model, data, v_n, v_t, phase):
    """(e_n, tangential ratio) of one bounce whose touch falls ``phase`` of a step after step 30."""
    mujoco.mj_resetData(model, data)
    x, y = (model.joint(n).dofadr[0] for n in ("puck_x", "puck_y"))
    data.qpos[model.joint("puck_y").qposadr[0]] = HALF_WIDTH - PUCK_RADIUS - v_n * (30 + phase) * DT
    data.qvel[x], data.qvel[y] = v_t, v_n
    mujoco.mj_forward(model, data)
    for i in range(80):
        mujoco.mj_step(model, data)
        if i == 25:
            before = data.qvel[[x, y]].copy()
    after = data.qvel[[x, y]].copy()
    damping = np.exp(-0.5 * 54 * DT)
    ratio = after[0] / before[0] / damping if before[0] != 0 else np.nan
    return -after[1] / before[1] / damping, ratio


def main():
    p = argparse.ArgumentParser()
    p.add_argument("--phases", type=int, default=40)
    p.add_argument("--speeds", type=float, nargs="+", default=[0.1, 0.5, 1.0, 2.0, 3.0])
    args = p.parse_args()
    model = mujoco.MjModel.from_xml_path(os.environ.get("TABLE_XML", TABLE))
    data = mujoco.MjData(model)
    phases = np.arange(args.phases) / args.phases
    for v_n in args.speeds:
        e = np.array([bounce(model, data, v_n, -0.1, ph) for ph in phases])
        q = np.percentile(e[:, 0], [10, 25, 50, 75, 90])
        print(
            f"normal speed {v_n:.2f} m/s: e_n mean {e[:, 0].mean():.3f}, percentiles 10/25/50/75/90 "
            f"{' '.join(f'{v:.3f}' for v in q)}, range {e[:, 0].min():.3f}-{e[:, 0].max():.3f}; "
            f"tangential ratio {np.nanmean(e[:, 1]):.3f}",
            flush=True,
        )
    by_phase = [bounce(model, data, 1.3, -0.1, ph)[0] for ph in phases[:: max(1, args.phases // 20)]]
    print("e_n by phase at 1.3 m/s:", " ".join(f"{v:.3f}" for v in by_phase))


if __name__ == "__main__":
    sys.exit(main())
