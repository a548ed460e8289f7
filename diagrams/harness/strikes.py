"""Strike speeds of one robot in task episodes: how fast its mallet meets the puck, and how fast the puck leaves."""

import math

import numpy as np

from ...systems.table_geometry import TableGeometry


def percentiles(values) -> dict | None:
    """median, p90 and max of ``values`` (None when there are none)."""
    if len(values) == 0:
        return None
    a = np.asarray(values, float)
    return {"median": float(np.median(a)), "p90": float(np.percentile(a, 90)), "max": float(a.max())}


class StrikeRecorder:
    """Watches one robot through an episode, once per control step.

    - ``peak_ee_speed``: the largest planar ee speed of the episode [m/s];
    - the first strike: the first step in which the world counts an impact of this robot's
      mallet (with its ee near the puck: within the two radii plus ``margin`` plus the step's
      travel of both, since a fast puck is not sampled at the touch), the ee speed then, and the puck
      speed ``after_steps`` control steps later (0.1 s at 50 Hz: the puck has left a soft
      contact by then).
    """

    def __init__(
        self,
        world,
        side: str,
        context=None,
        after_steps: int = 5,
        margin: float = 0.005,
        table: TableGeometry = TableGeometry(),
    ):
        self._world, self._side = world, side
        robot = world.robot(side)
        self._frame = robot.frame
        self._reach = table.puck_radius + robot.spec.mallet_radius + margin
        self._dt = world.control_period
        self._after = after_steps
        self._plant = world.plant
        self._ee = world.plant.GetFrameByName(robot.spec.ee_frame, robot.model_instance)
        self.reset(context)

    def reset(self, context=None) -> None:
        """Starts an episode; ``context``: the world's, at the start (its impact count)."""
        self._step = 0
        self._peak = 0.0
        self._strike_step = None
        self._ee_at_contact = None
        self._puck_after = None
        self._hits = None if context is None else self._count(context)

    def _count(self, context) -> int:
        return self._world.contact_counts(context)["mallet_hits_by_side"][self._side]

    def observe(self, context) -> None:
        self._step += 1
        plant_context = self._plant.GetMyContextFromRoot(context)
        v_ee = self._ee.CalcSpatialVelocityInWorld(plant_context).translational()
        speed = math.hypot(v_ee[0], v_ee[1])
        self._peak = max(self._peak, speed)
        puck = self._world.puck_state(context)
        hits = self._count(context)
        if self._hits is None:
            self._hits = hits
        if self._strike_step is None and hits > self._hits:
            p_ee = self._ee.CalcPoseInWorld(plant_context).translation()
            reach = self._reach + self._dt * (speed + math.hypot(puck[3], puck[4]))
            if math.hypot(p_ee[0] - puck[0], p_ee[1] - puck[1]) <= reach:
                self._strike_step, self._ee_at_contact = self._step, speed
        self._hits = hits
        if self._strike_step is not None and self._puck_after is None and self._step >= self._strike_step + self._after:
            self._puck_after = math.hypot(puck[3], puck[4])

    def record(self) -> dict:
        return {
            "peak_ee_speed": self._peak,
            "strike_step": self._strike_step,
            "ee_speed_at_contact": self._ee_at_contact,
            "puck_speed_after": self._puck_after,
        }


def strike_summary(records) -> dict:
    """Over episode records of StrikeRecorder: how many struck, and the speed percentiles."""
    struck = [r for r in records if r.get("strike_step") is not None]
    return {
        "episodes_struck": len(struck),
        "peak_ee_speed": percentiles([r["peak_ee_speed"] for r in records]),
        "peak_ee_speed_struck": percentiles([r["peak_ee_speed"] for r in struck]),
        "ee_speed_at_contact": percentiles([r["ee_speed_at_contact"] for r in struck]),
        "puck_speed_after": percentiles([r["puck_speed_after"] for r in struck if r["puck_speed_after"] is not None]),
    }
