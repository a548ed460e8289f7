"""What the reference-side scripts share: imposing a puck start on a challenge env."""


def write_puck_start(base, start) -> None:
    """Writes a start (x, y, yaw, vx, vy, yaw_rate in the world frame) into the puck's joints, with
    the env's own ``_write_data``, as its task ``setup()`` writes a random one."""
    base._write_data("puck_x_pos", float(start["x"]))
    base._write_data("puck_y_pos", float(start["y"]))
    base._write_data("puck_yaw_pos", float(start.get("yaw", 0.0)))
    base._write_data("puck_x_vel", float(start.get("vx", 0.0)))
    base._write_data("puck_y_vel", float(start.get("vy", 0.0)))
    base._write_data("puck_yaw_vel", float(start.get("yaw_rate", 0.0)))


def install_start_hook(env, robot_setup, after_robot_setup=None) -> None:
    """Replaces the base env's ``setup()``: with ``base._pending_start`` set, that puck start is
    written instead of the task's random one, then ``robot_setup(base, obs)`` (the robot part of
    the task's setup chain, unchanged) and ``after_robot_setup(base)`` run, and ``mj_forward``
    unless REF_NO_MJ_FORWARD=1; without one, the task's own setup. MuJoCo.reset() builds the
    first observation from ``_data`` after ``setup()``, so it reflects the imposed state."""
    import os

    import mujoco

    base = env.base_env
    task_setup = type(base).setup
    base._pending_start = None

    def setup(obs):
        start = base._pending_start
        if start is None:
            task_setup(base, obs)
            return
        write_puck_start(base, start)
        robot_setup(base, obs)
        if after_robot_setup is not None:
            after_robot_setup(base)
        if os.environ.get("REF_NO_MJ_FORWARD") != "1":
            mujoco.mj_forward(base._model, base._data)

    base.setup = setup


def step_record(base, agent, n, ee_world, info) -> dict:
    """One step's trace after ``env.step``: the puck [x, y, vx, vy] in the world frame, the
    agent's tactic, commanded ee and prediction, and the ee reached, in the robot frame (the
    world's shifted by the base) with world copies."""
    st = agent.state
    frame = base.env_info["robot"]["base_frame"][0]
    d = base._data
    puck = [float(d.joint("puck_x").qpos[0]), float(d.joint("puck_y").qpos[0])]
    puck += [float(d.joint("puck_x").qvel[0]), float(d.joint("puck_y").qvel[0])]
    return {
        "t": n,
        "puck": puck,
        "tactic": st.tactic_current.name,
        "x_cmd": [float(v) for v in st.x_cmd[:2]],
        "x_cmd_world": [float(st.x_cmd[0] + frame[0, 3]), float(st.x_cmd[1] + frame[1, 3])],
        "ee": [float(ee_world[0] - frame[0, 3]), float(ee_world[1] - frame[1, 3])],
        "ee_world": [float(ee_world[0]), float(ee_world[1])],
        "predicted_state": [float(v) for v in st.predicted_state[:2]],
        "predicted_time": float(st.predicted_time),
        "success_now": int(info["success"]),
    }


def play_episode(env, agent, start=None, record=True, horizon=None, on_start=None, on_step=None) -> dict:
    """One episode from ``start`` (None: the task's own random start; the script's setup override
    reads ``base._pending_start``) until the env ends it or ``horizon`` steps. ``on_start()`` runs
    after the agent's episode start; ``on_step(ee_world)`` after each step returns fields added to
    that step's record. Success is the wrapper's at the last step, as the evaluator scores it."""
    import time

    import numpy as np

    base = env.base_env
    base._pending_start = start
    obs = env.reset()
    base._pending_start = None
    agent.episode_start()
    if on_start is not None:
        on_start()
    horizon = horizon or env.info.horizon
    steps, step_times = [], []
    info = {"success": 0}
    first_obs_puck = obs[:3].copy()
    n, done = 0, False
    while True:
        t0 = time.perf_counter()
        action = agent.draw_action(obs)
        step_times.append(time.perf_counter() - t0)
        obs, _, done, info = env.step(action)
        n += 1
        ee_world = base.get_ee()[0]
        extra = on_step(ee_world) if on_step is not None else {}
        if record:
            steps.append(step_record(base, agent, n, ee_world, info) | extra)
        if done or n >= horizon:
            break
    return {
        "success": int(info["success"]),
        "length": n,
        "absorbing": bool(done),
        "first_obs_puck_robot_frame": [float(v) for v in first_obs_puck],
        "mean_step_time": float(np.mean(step_times)),
        "max_step_time": float(np.max(step_times)),
        "steps": steps,
    }
