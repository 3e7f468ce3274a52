"""Rasterising shapes onto a grid, vectorised with NumPy.

Coordinates are ``(row, col)`` in the units of the scene file; ``scale`` maps
them to the grid being drawn.  A cell belongs to a shape when its centre does,
and a point given as a cell stands for that cell's centre, so a shape drawn at
scale 1 covers exactly the cells it names.
"""

import numpy as np

EPS = 1e-9


def _window(shape, lo, hi):
    """Index ranges of the cells whose centres may lie in the box [lo, hi]."""
    h, w = shape
    r0 = max(0, int(np.floor(lo[0] - 1)))
    c0 = max(0, int(np.floor(lo[1] - 1)))
    r1 = min(h, int(np.ceil(hi[0] + 1)))
    c1 = min(w, int(np.ceil(hi[1] + 1)))
    return r0, r1, c0, c1


def _centres(r0, r1, c0, c1):
    rr = np.arange(r0, r1, dtype=np.float64)[:, None] + 0.5
    cc = np.arange(c0, c1, dtype=np.float64)[None, :] + 0.5
    return rr, cc


def _paint(mask, box, inside):
    r0, r1, c0, c1 = box
    mask[r0:r1, c0:c1] |= inside


def rectangle(mask, top_left, bottom_right, scale):
    """Cells ``top_left..bottom_right`` inclusive (file units), scaled."""
    (a, b), (c, d) = top_left, bottom_right
    lo = (min(a, c) * scale, min(b, d) * scale)
    hi = ((max(a, c) + 1) * scale, (max(b, d) + 1) * scale)
    box = _window(mask.shape, lo, hi)
    rr, cc = _centres(*box)
    inside = (rr >= lo[0] - EPS) & (rr < hi[0] - EPS) & (cc >= lo[1] - EPS) & (cc < hi[1] - EPS)
    _paint(mask, box, inside)


def segment(mask, start, end, thickness, scale):
    """Cells whose centre lies within ``thickness/2`` of the segment between two cell centres."""
    p = (np.asarray(start, float) + 0.5) * scale
    q = (np.asarray(end, float) + 0.5) * scale
    half = thickness * scale / 2.0
    box = _window(mask.shape, np.minimum(p, q) - half, np.maximum(p, q) + half)
    rr, cc = _centres(*box)
    d = q - p
    length2 = float(d @ d)
    if length2 == 0.0:
        t = 0.0
    else:
        t = np.clip(((rr - p[0]) * d[0] + (cc - p[1]) * d[1]) / length2, 0.0, 1.0)
    dist2 = (rr - p[0] - t * d[0]) ** 2 + (cc - p[1] - t * d[1]) ** 2
    _paint(mask, box, dist2 <= half * half + EPS)


def circle(mask, centre, radius, scale):
    """Cells whose centre lies within ``radius`` of a cell's centre."""
    p = (np.asarray(centre, float) + 0.5) * scale
    rad = radius * scale
    box = _window(mask.shape, p - rad, p + rad)
    rr, cc = _centres(*box)
    _paint(mask, box, (rr - p[0]) ** 2 + (cc - p[1]) ** 2 <= rad * rad + EPS)


def polygon(mask, points, scale):
    """Cells inside the polygon through these cell centres (even-odd rule), its edges included."""
    pts = (np.asarray(points, float) + 0.5) * scale
    box = _window(mask.shape, pts.min(axis=0), pts.max(axis=0))
    rr, cc = _centres(*box)
    rr, cc = np.broadcast_arrays(rr, cc)
    inside = np.zeros(rr.shape, dtype=bool)
    for (y0, x0), (y1, x1) in zip(pts, np.roll(pts, -1, axis=0)):
        if y0 == y1:
            continue
        crosses = (y0 > rr) != (y1 > rr)
        x_at = x0 + (rr - y0) * (x1 - x0) / (y1 - y0)
        inside ^= crosses & (cc < x_at)
    _paint(mask, box, inside)
    for a, b in zip(points, list(points[1:]) + [points[0]]):
        segment(mask, a, b, 1.0, scale)
