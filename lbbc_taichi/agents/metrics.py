"""Path metrics from the recorded cells (NumPy, vectorised per path)."""

import numpy as np


def octile_length(path):
    """Length of a path of 8-neighbour steps: 1 per straight step, sqrt(2) per diagonal."""
    d = np.abs(np.diff(np.asarray(path), axis=0))
    diagonal = (d[:, 0] == 1) & (d[:, 1] == 1)
    return float(np.count_nonzero(~diagonal) + np.sqrt(2.0) * np.count_nonzero(diagonal))


def path_metrics(path, clearance_map=None, optimal_length=None):
    """``{length, ratio, clearance, turns}`` of one path."""
    path = np.asarray(path)
    steps = np.diff(path, axis=0)
    turns = int(np.count_nonzero(np.any(steps[1:] != steps[:-1], axis=1))) if len(steps) > 1 else 0
    length = octile_length(path)
    out = {"length": length, "turns": turns,
           "ratio": (length / optimal_length) if optimal_length else None, "clearance": None}
    if clearance_map is not None:
        out["clearance"] = float(clearance_map[path[:, 0], path[:, 1]].min())
    return out
