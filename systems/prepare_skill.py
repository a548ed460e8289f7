"""PrepareSkill: RL3 Polimi's polar ee controller that moves a puck off the wall, ready for a hit."""

import dataclasses
import math

import numpy as np

from .robot_frame import BASE_X
from .skill import Skill
from .skill_controller import SkillController
from .table_geometry import TableGeometry

# The reference's hand-set constants (SPEC section 11), in theta form so that PGPE can tune them.
DEFAULT_PREPARE_THETA = (0.01, 0.03, 5e-3, 3.5e-3)
ADJUST, ACCELERATE, FINAL = 0, 1, 2


@dataclasses.dataclass(frozen=True)
class PrepareConfig:
    """The prepare law's parameters; units as in HitConfig (per control step, degrees, metres).
    The runs behind the fixed rules are in docs/experiments.md ("systems/prepare_skill.py")."""

    theta: tuple = DEFAULT_PREPARE_THETA
    aligned_deg: float = 2.5  # adjustment ends at a correction this small
    # The aim angle is tilted toward our own goal (beta* = 90 + tilt for y <= 0), so that the push
    # has a component along +x: a little for a puck at a long wall (it should come off the wall, not
    # slide along it), more for one in the back band by our short wall (it must come forward).
    tilt_deg: float = 10.0
    back_tilt_deg: float = 45.0
    back_band_x: float = 0.71  # [m, R] pucks below this x are in the back band (SPEC section 7: x_T < -0.8)
    # The mallet cannot get behind a back-band puck: at back_tilt_deg its centre would lie nearer
    # our end wall than the push may go (x_R 0.652: a puck diameter, the mallet radius and
    # rim_clearance off the rim), so it came in from the side and pushed the puck into the
    # corner. With ``end_wall_push`` it sits on the puck's forward side instead and pushes it into
    # our end wall, whose rebound brings it forward out of the band; a puck more than
    # ``end_tilt_y`` [m] off the centre line is pushed ``end_tilt_deg`` toward the centre, so that
    # it also leaves the long wall. The push stays clipped at the rim clearance and the mallet
    # backs off straight away from the puck: a steeper tilt, an unclipped push and sideways or
    # diagonal retreats all did worse.
    end_wall_push: bool = True
    end_tilt_deg: float = 15.0
    end_tilt_y: float = 0.30  # [m]
    # A puck this close [m] to a long rim (centre to rim line, minus its radius) cannot be pushed
    # off it from the centre side without pinching it: it is pushed along the wall instead.
    hug_distance: float = 0.035
    hug_tilt_deg: float = 60.0
    # [m per control step] how fast the push point runs through such a hugging puck outside the
    # back band (None: theta's ds_push). At ds_push the point closes on a puck that slides on
    # along the rim, and it leaves at about 0.1-0.2 m/s: in a game it stops short of the centre
    # line push after push until the 15 s fault. The game agent pushes it along the rim faster.
    hug_push_step: float | None = None
    circle_clearance: float = 0.02  # [m] while adjusting, the ee keeps at least this far off the puck
    push_through: float = 0.01  # [m] the aim point runs at most this far past the puck centre
    retreat: float = 0.12  # [m] after contact the mallet backs off this far, away from the puck
    final_steps: int = 8  # retreat steps after contact, then done
    # Contact, for this skill, is the (filtered) puck having moved this far [m] from where it was
    # when the skill started: the agent state's flag has a 2 cm margin and would end the push
    # before it starts, and a filtered velocity is too noisy at rest.
    moved_distance: float = 0.025
    # [m] the same for a back-band puck (None: moved_distance). The end-wall push drives the puck
    # into our end wall; a puck starting within a few cm of it rebounds before it has moved
    # 2.5 cm, into a mallet still pushing, and is squeezed against the wall, where it stays (the
    # world's squeeze law). Backing off after 1 cm leaves the rebound free; side pucks keep the
    # longer distance. A puck starting within about 1 cm of the wall still meets the mallet (see
    # ``end_touch_gap``).
    back_moved_distance: float | None = 0.01
    # A back-band puck starting within ``end_touch_gap`` [m] of our end wall (its centre to where
    # it would rest against the wall) cannot move ``back_moved_distance`` before it meets the wall:
    # the mallet kept pushing and squeezed it there. For such a puck the push also ends once the
    # ee comes within the contact distance plus ``end_touch_margin`` [m] of it, so that the mallet
    # backs off at the touch and the wall's rebound is free. None: the moved distance alone (the
    # shipped PGPE tuning, models/theta/iiwa/prepare.json, sets about 3 cm). A larger margin
    # backs off before the mallet touches; a larger gap takes over pucks the moved distance
    # already serves.
    end_touch_gap: float | None = None
    end_touch_margin: float = 0.0025
    # The target stays this far [m] beyond a puck's diameter plus the mallet radius from the rims:
    # the mallet never pins the puck against a rim (the pushed puck runs ahead of the mallet and
    # bounces off the rim on its own).
    rim_clearance: float = 0.005
    # A back-band puck in a corner lies so near both rims that the clipped push target never
    # comes within reach of it (the mallet stopped 1 mm short). For a back-band puck, when the law
    # wants contact (its target within ``contact - rim_touch_depth`` of the puck) and the clip
    # keeps the target farther, the clipped target is drawn toward the puck to that distance: a
    # touch this deep [m], past the clearance (None: the clip alone). Side pucks keep the clip:
    # with the touch their pushes, pinned to the long rim, sent more pucks across the centre.
    rim_touch_depth: float | None = 0.015
    # A side puck that the clip keeps out of reach altogether (nearer a long rim than the clipped
    # target's line plus the contact distance) gets the touch as well: with the clip alone the
    # skill timed out, went home and came back, and the puck stayed on our half until the fault.
    side_rim_touch: bool = True
    adjust_timeout_steps: int = 100
    accelerate_timeout_steps: int = 75

    def __post_init__(self):
        if len(self.theta) != 4 or not all(math.isfinite(v) for v in self.theta):
            raise ValueError(f"prepare theta must be 4 finite numbers, got {self.theta!r}")
        for name in ("tilt_deg", "back_tilt_deg", "end_tilt_deg"):
            if not 0.0 <= getattr(self, name) < 90.0:
                raise ValueError(f"{name} must be in [0, 90), got {getattr(self, name)!r}")
        if self.rim_touch_depth is not None and not (
            math.isfinite(self.rim_touch_depth) and self.rim_touch_depth >= 0.0
        ):
            raise ValueError(f"rim_touch_depth must be None or finite and >= 0, got {self.rim_touch_depth!r}")
        if not (math.isfinite(self.moved_distance) and self.moved_distance > 0.0):
            raise ValueError(f"moved_distance must be finite and > 0, got {self.moved_distance!r}")
        if self.back_moved_distance is not None and not (
            math.isfinite(self.back_moved_distance) and self.back_moved_distance > 0.0
        ):
            raise ValueError(f"back_moved_distance must be None or finite and > 0, got {self.back_moved_distance!r}")
        if self.end_touch_gap is not None and not (math.isfinite(self.end_touch_gap) and self.end_touch_gap >= 0.0):
            raise ValueError(f"end_touch_gap must be None or finite and >= 0, got {self.end_touch_gap!r}")
        if self.hug_push_step is not None and not (math.isfinite(self.hug_push_step) and self.hug_push_step > 0.0):
            raise ValueError(f"hug_push_step must be None or finite and > 0, got {self.hug_push_step!r}")
        if not math.isfinite(self.end_touch_margin):
            raise ValueError(f"end_touch_margin must be finite, got {self.end_touch_margin!r}")
        if not (math.isfinite(self.end_tilt_y) and self.end_tilt_y >= 0.0):
            raise ValueError(f"end_tilt_y must be finite and >= 0, got {self.end_tilt_y!r}")


class PrepareSkill(SkillController):
    """Outputs ``ee_target`` that brings the mallet to the centre side of a wall puck and pushes it.

    beta is the angle of puck->point from +x (degrees). The aim is beta* = 90 + tilt for a puck at
    y <= 0 and 270 - tilt for y > 0 (the centre side, a little toward our goal); for a puck in the
    back band, by our end wall, the forward side (beta* = 0, turned by ``end_tilt_deg`` toward
    the puck's long wall when it lies more than ``end_tilt_y`` off the centre line), so that the
    push sends it into the end wall and the rebound brings it forward. correction =
    beta - beta*. Each control step (SPEC section 11's structure, theta = (a, b, ds_adjust,
    ds_push)):

    - adjustment: dbeta = a t + b correction (bounded by the correction), ds = ds_adjust, until
      |correction| <= ``aligned_deg``;
    - acceleration: dbeta = correction, ds = ds_push: the point moves through the puck, pushing it
      toward the wall, which sends it back toward the centre;
    - final: after contact (the puck ``moved_distance`` from its start, ``back_moved_distance``
      for a back-band puck) the mallet backs off along the puck->mallet direction, out of the
      puck's way; ``done`` after ``final_steps``.

    .. pydrake_system::

        name: PrepareSkill
        input_ports:
        - agent_state
        - active_skill
        output_ports:
        - ee_target
        - done
    """

    def __init__(
        self,
        num_joints: int,
        mallet_radius: float,
        control_period: float,
        config: PrepareConfig = PrepareConfig(),
        table: TableGeometry = TableGeometry(),
        name: str = "prepare_skill",
    ):
        # memory: [phase, r, phi, retreat_x, retreat_y, puck_start_x, puck_start_y]
        super().__init__(
            Skill.PREPARE,
            num_joints=num_joints,
            output_name="ee_target",
            output_size=2,
            memory_size=7,
            control_period=control_period,
            name=name,
        )
        self.config = config
        self._contact = table.puck_radius + mallet_radius
        gap = 2 * table.puck_radius + mallet_radius + config.rim_clearance
        self._y_max = table.half_width - gap
        self._x_min = BASE_X - table.half_length + gap
        self._half_width, self._puck_radius = table.half_width, table.puck_radius
        self._end_rest_x = BASE_X - table.half_length + table.puck_radius  # a puck against our end wall

    def start(self, s):
        d = self.view.ee(s) - self.view.puck(s)
        p = self.view.puck(s)
        return np.array([ADJUST, math.hypot(d[0], d[1]), math.atan2(d[1], d[0]), 0.0, 0.0, p[0], p[1]])

    def idle_output(self, s):
        return self.view.ee(s).copy()

    def aim_angle(self, puck) -> float:
        """beta* in degrees: where the mallet should sit, seen from the puck."""
        c = self.config
        if puck[0] < c.back_band_x and c.end_wall_push:
            # the forward side (beta 0), turned toward the puck's long wall so that the push, from
            # the mallet through the puck, leans toward the centre
            tilt = c.end_tilt_deg if abs(puck[1]) > c.end_tilt_y else 0.0
            return -tilt if puck[1] <= 0.0 else tilt
        if puck[0] < c.back_band_x:
            tilt = c.back_tilt_deg
        elif self.pushes_along_rim(puck):
            tilt = c.hug_tilt_deg
        else:
            tilt = c.tilt_deg
        return 90.0 + tilt if puck[1] <= 0.0 else 270.0 - tilt

    def pushes_along_rim(self, puck) -> bool:
        """Whether the push runs along a long rim: a puck within ``hug_distance`` of it outside
        the back band (the hug tilt of ``aim_angle`` and the game agent's ``hug_push_step`` both
        hang on it)."""
        gap = self._half_width - abs(puck[1]) - self._puck_radius
        return puck[0] >= self.config.back_band_x and gap < self.config.hug_distance

    def correction(self, puck, phi: float) -> float:
        """beta - beta*, in (-180, 180] (positive: phi must decrease)."""
        return (math.degrees(phi) - self.aim_angle(puck) + 180.0) % 360.0 - 180.0

    def act(self, memory, steps, s):
        c = self.config
        a, b, ds_adjust, ds_push = c.theta
        phase, r, phi = memory[0], memory[1], memory[2]
        puck, ee = self.view.puck(s), self.view.ee(s)
        moved = c.moved_distance  # contact: the puck has moved this far from its start
        if c.back_moved_distance is not None and memory[5] < c.back_band_x:  # a back-band start
            moved = c.back_moved_distance
        touched = False
        if c.end_touch_gap is not None and memory[5] < c.back_band_x and memory[5] - self._end_rest_x < c.end_touch_gap:
            touched = np.linalg.norm(ee - puck) < self._contact + c.end_touch_margin
        if phase != FINAL and (touched or np.linalg.norm(puck - memory[5:7]) > moved):
            away = ee - puck
            away /= max(np.linalg.norm(away), 1e-9)
            point = ee + c.retreat * away
            phase, steps, memory = FINAL, 0, np.array([FINAL, r, phi, point[0], point[1], *memory[5:7]])
        if phase == FINAL:
            return memory, steps + 1, memory[3:5].copy()
        correction = self.correction(puck, phi)
        if phase == ADJUST:
            dbeta = min(a * steps + b * abs(correction), abs(correction))
            phi -= math.copysign(math.radians(dbeta), correction)
            r = max(r - ds_adjust, self._contact + c.circle_clearance)
            if abs(correction) - dbeta <= c.aligned_deg or steps + 1 >= c.adjust_timeout_steps:
                phase, steps = ACCELERATE, -1
        else:
            if r > self._contact:
                phi -= math.radians(correction)
            if c.hug_push_step is not None and self.pushes_along_rim(puck):
                ds_push = c.hug_push_step
            r = max(r - ds_push, -c.push_through)
        target = puck + r * np.array([math.cos(phi), math.sin(phi)])
        if phase == ACCELERATE:
            target = self.clip_push_target(puck, target)
        return np.array([phase, r, phi, 0.0, 0.0, *memory[5:7]]), steps + 1, target

    def clip_push_target(self, puck, target):
        """The push target kept ``rim_clearance`` off the rims, unless that keeps it out of reach
        of a back-band puck it should touch (see ``rim_touch_depth``)."""
        clipped = np.array([max(target[0], self._x_min), np.clip(target[1], -self._y_max, self._y_max)])
        depth = self.config.rim_touch_depth
        out_of_reach = self.config.side_rim_touch and abs(puck[1]) - self._y_max > self._contact
        if depth is None or (puck[0] >= self.config.back_band_x and not out_of_reach):
            return clipped
        reach = self._contact - depth
        off = clipped - puck
        distance = float(np.hypot(off[0], off[1]))
        if np.hypot(*(target - puck)) <= reach < distance:
            clipped = puck + off * (reach / distance)
        return clipped

    def finished(self, memory, steps, s):
        phase = memory[0]
        if phase == FINAL:
            return steps >= self.config.final_steps
        return phase == ACCELERATE and steps >= self.config.accelerate_timeout_steps
