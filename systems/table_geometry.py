"""TableGeometry: the rims, goal mouths and puck size that the impact law and the referee share."""

import dataclasses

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
