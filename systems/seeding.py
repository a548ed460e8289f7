"""The one rule for episode seeds: every seeded system checks it the same way."""

import numpy as np


def check_seed(seed) -> int:
    """Returns ``seed`` as an int; raises ValueError unless it is an integer in [0, 2**53).

    Seeds are kept in Contexts as doubles, which hold integers exactly up to 2**53.
    """
    if not (isinstance(seed, (int, np.integer)) and 0 <= seed < 2**53):
        raise ValueError(f"seed must be an integer in [0, 2**53), got {seed!r}")
    return int(seed)
