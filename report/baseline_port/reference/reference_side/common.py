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
