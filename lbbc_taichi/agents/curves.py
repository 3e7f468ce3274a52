"""Metrics of continuous paths (polylines in cell units, cell ``(r, c)`` the square
``[r - 0.5, r + 0.5] x [c - 0.5, c + 0.5]``): lengths, turning and clearance in numpy and
scipy on the host; which segments the walls block by the one rule of :mod:`.sight`."""

import numpy as np

from ..scene import WALL
from .sight import blocked


def wall_squares(scene):
    """Centres ``(k, 2)`` of the wall squares, with a ring of squares around the grid (the
    outside counts as wall): the walls a body's scene was made from (``meta["walls"]``,
    :meth:`.Scene.with_radius`), else the scene's own."""
    walls = scene.meta.get("walls", scene.kind == WALL)
    return np.argwhere(np.pad(walls, 1, constant_values=True)).astype(np.float64) - 1.0


def _point_square(p, centres):
    """Distances from points ``p`` (m, 2) to squares of side 1 at ``centres`` (m, 2)."""
    d = np.maximum(np.abs(p - centres) - 0.5, 0.0)
    return np.hypot(d[:, 0], d[:, 1])


def _point_segment(p, a, b):
    ab = b - a
    t = np.clip(np.einsum("ij,ij->i", p - a, ab) / np.maximum(np.einsum("ij,ij->i", ab, ab), 1e-300),
                0.0, 1.0)
    q = a + t[:, None] * ab
    return np.hypot(*(p - q).T)


def _meets(a, b, centres):
    """Whether each segment ``a -> b`` meets its (closed) square at ``centres``
    (Liang-Barsky)."""
    t0, t1 = np.zeros(len(a)), np.ones(len(a))
    outside = np.zeros(len(a), dtype=bool)
    for axis in (0, 1):
        d = b[:, axis] - a[:, axis]
        for sign in (-1.0, 1.0):
            q = 0.5 - sign * (a[:, axis] - centres[:, axis])
            pd = sign * d
            with np.errstate(divide="ignore", invalid="ignore"):
                t = q / pd
            outside |= (pd == 0) & (q < 0)
            t1 = np.where(pd > 0, np.minimum(t1, t), t1)
            t0 = np.where(pd < 0, np.maximum(t0, t), t0)
    return ~outside & (t0 <= t1)


def _segment_square(a, b, centres):
    """Exact distances from segments ``a -> b`` to the squares at ``centres`` (row-wise): 0
    where they meet, else the least of the ends' distances to the square and the square's
    corners' distances to the segment."""
    d = np.minimum(_point_square(a, centres), _point_square(b, centres))
    for dy in (-0.5, 0.5):
        for dx in (-0.5, 0.5):
            d = np.minimum(d, _point_segment(centres + [dy, dx], a, b))
    return np.where(_meets(a, b, centres), 0.0, d)


def _pairs(curve, tree, reach):
    """Segment indices and wall centres within ``reach`` of each segment's midpoint plus half
    its length."""
    a, b = curve[:-1], curve[1:]
    mid = 0.5 * (a + b)
    half = 0.5 * np.hypot(*(b - a).T)
    seg, cen = [], []
    for k, near in enumerate(tree.query_ball_point(mid, half + reach)):
        seg.extend([k] * len(near))
        cen.extend(near)
    return np.asarray(seg, dtype=np.int64), np.asarray(cen, dtype=np.int64)


def wall_contacts(scene, curve):
    """Indices of the segments of ``curve`` that the walls block for a point robot: that
    enter a wall square, run along a seam or pass a pinch (:func:`.sight.blocked`)."""
    curve = np.asarray(curve, dtype=np.float64)
    if len(curve) < 2:
        return []
    return np.flatnonzero(blocked(scene, curve[:-1], curve[1:], radius=0.0)).tolist()


def clearance(scene, curve, tree=None, centres=None):
    """The exact smallest distance from ``curve`` to a wall square (0 where it touches one):
    for each segment and each square near it, 0 if they meet, else the least of its ends'
    distances to the square and the square's corners' distances to it."""
    from scipy.spatial import cKDTree

    curve = np.asarray(curve, dtype=np.float64)
    if tree is None:
        centres = wall_squares(scene)
        tree = cKDTree(centres)
    d0, nearest = tree.query(curve)                  # centre distance bounds the square's
    if len(curve) < 2:
        return float(_point_square(curve, centres[nearest]).min())
    seg, cen = _pairs(curve, tree, float(d0.min()) + 1.0)
    return float(_segment_square(curve[:-1][seg], curve[1:][seg], centres[cen]).min())


def length(curve):
    curve = np.asarray(curve, dtype=np.float64)
    return float(np.hypot(*np.diff(curve, axis=0).T).sum()) if len(curve) > 1 else 0.0


def turning(curve):
    """``(total, largest curvature)``: the sum of |change of heading| between segments
    (radians), and the largest |change| over the mean length of the two segments."""
    curve = np.asarray(curve, dtype=np.float64)
    seg = np.diff(curve, axis=0)
    lens = np.hypot(*seg.T)
    keep = lens > 1e-12
    seg, lens = seg[keep], lens[keep]
    if len(seg) < 2:
        return 0.0, 0.0
    heading = np.arctan2(seg[:, 0], seg[:, 1])
    turn = np.abs((np.diff(heading) + np.pi) % (2 * np.pi) - np.pi)
    return float(turn.sum()), float((turn / (0.5 * (lens[1:] + lens[:-1]))).max())


def metrics(scene, curves):
    """Per curve: ``{"length", "clearance", "turning", "curvature"}`` (cells, radians)."""
    from scipy.spatial import cKDTree

    centres = wall_squares(scene)
    tree = cKDTree(centres)
    out = []
    for c in curves:
        total, kappa = turning(c)
        out.append({"length": length(c), "clearance": clearance(scene, c, tree, centres),
                    "turning": total, "curvature": kappa})
    return out


def segment_clear(scene, a, b, radius=0.0):
    """Whether the segment ``a -> b`` keeps at least ``radius`` from the walls (``radius``
    0: the walls do not block it), by the rule of :func:`.sight.blocked`."""
    return not blocked(scene, a, b, radius=radius)[0]
