"""Path metrics from the recorded cells (NumPy), the same definitions the stepping kernel uses."""

import numpy as np


def octile_length(path):
    """Length of a path of 8-neighbour steps: 1 per straight step, sqrt(2) per diagonal."""
    d = np.abs(np.diff(np.asarray(path), axis=0))
    diagonal = (d[:, 0] == 1) & (d[:, 1] == 1)
    return float(np.count_nonzero(~diagonal) + np.sqrt(2.0) * np.count_nonzero(diagonal))


def turns(path):
    """Turns of a path: steps whose direction differs from the step before."""
    steps = np.diff(np.asarray(path), axis=0)
    return int(np.count_nonzero(np.any(steps[1:] != steps[:-1], axis=1))) if len(steps) > 1 else 0
