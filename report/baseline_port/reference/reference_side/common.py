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
