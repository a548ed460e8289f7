"""TableGeometry: the rims, goal mouths and puck size that the impact law and the referee share."""

import dataclasses
import math

import numpy as np


@dataclasses.dataclass(frozen=True)
class TableGeometry:
    """Rim and goal geometry in the table frame T, with the puck's radius (all in metres)."""

    half_length: float = 0.974
    half_width: float = 0.519
    goal_half_width: float = 0.125
    puck_radius: float = 0.03165

    @property
    def posts(self) -> np.ndarray:
        """The four ends of the short rims at the goal mouths, shape (4, 2)."""
        L, G = self.half_length, self.goal_half_width
        return np.array([[L, G], [L, -G], [-L, G], [-L, -G]])


def fold_between_rims(y_free: float, half: float) -> tuple[float, int]:
    """A straight path's y ``y_free`` folded back between the side rims at +-``half`` (the puck
    centre's limit): (y, number of reflections on the way); an odd count flips the y velocity."""
    y = (y_free + half) % (4 * half)
    y = y - half if y <= 2 * half else 3 * half - y
    return y, math.floor((y_free + half) / (2 * half))
