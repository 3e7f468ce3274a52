"""Paths out to a robot: each robot's curve (or grid walk) as waypoints in a file.

Three formats, chosen by the file's suffix:

- ``.csv``: a comment line ``# frame_id=..., units=..., columns=...``, a header, then one
  line per waypoint: ``robot, seq, x, y, yaw``;
- ``.yaml``: one ``nav_msgs/Path`` document per robot (``header.frame_id``, then ``poses``,
  each a ``geometry_msgs/PoseStamped`` with its ``position`` and ``orientation``
  quaternion), the form ROS tools load (``rostopic pub -f``, ``ros2 topic pub``);
- ``.json``: ``{"frame_id", "units", "robots": [{"start", "status", "waypoints": [[x, y,
  yaw], ...]}]}``.

On a ROS map (a scene with a ``resolution``) the waypoints are in metres in the map frame
(``x`` along the image's columns, ``y`` up from its bottom row, rotated by the map's origin
yaw: :meth:`.Scene.poses_of`); on any other map in cells, ``x`` the column and ``y`` the row
(the Moving AI convention).  ``yaw`` (radians, counter-clockwise from +x in that frame) is
each waypoint's heading toward the next; the last keeps the one before.
"""

import json
import math
from pathlib import Path

import numpy as np
import yaml

from .errors import LbbcError
from .files import atomic_path, json_text

SUFFIXES = (".csv", ".yaml", ".yml", ".json")


def waypoints(scene, points):
    """``(k, 3)`` float ``[x, y, yaw]`` of a path of ``(row, col)`` points on ``scene``: metres
    in the map frame on a ROS map, cells (x the column, y the row) otherwise."""
    p = np.asarray(points, dtype=np.float64).reshape(-1, 2)
    if scene.meta.get("resolution"):
        return np.asarray(scene.poses_of(p), dtype=np.float64).reshape(-1, 3)
    x, y = p[:, 1], p[:, 0]
    yaw = np.arctan2(np.diff(y), np.diff(x))
    yaw = np.concatenate([yaw, yaw[-1:] if len(yaw) else [0.0]])
    return np.stack([x, y, yaw], axis=1)


def write_paths(path, scene, robots, frame_id="map"):
    """Write ``robots`` (``[(start, status, points), ...]``, ``points`` ``(k, 2)`` ``(row,
    col)``) to ``path`` in the format its suffix names, whole or not at all."""
    path = Path(path)
    suffix = path.suffix.lower()
    if suffix not in SUFFIXES:
        raise LbbcError(f"{path}: expected a file name ending in {', '.join(SUFFIXES)}")
    units = "m" if scene.meta.get("resolution") else "cells"
    rows = [(list(start), status, waypoints(scene, pts)) for start, status, pts in robots]
    if suffix == ".csv":
        lines = [f"# frame_id={frame_id}, units={units}, columns=robot,seq,x,y,yaw (yaw in rad)",
                 "robot,seq,x,y,yaw"]
        for i, (_, _, w) in enumerate(rows):
            lines += [f"{i},{k},{x!r},{y!r},{t!r}" for k, (x, y, t) in enumerate(w.tolist())]
        text = "\n".join(lines) + "\n"
    elif suffix == ".json":
        text = json_text({"frame_id": frame_id, "units": units,
                          "robots": [{"start": s, "status": st, "waypoints": w.tolist()}
                                     for s, st, w in rows]})
    else:
        docs = []
        for s, st, w in rows:
            docs.append({"header": {"frame_id": frame_id},
                         "poses": [{"header": {"frame_id": frame_id, "seq": k},
                                    "pose": {"position": {"x": x, "y": y, "z": 0.0},
                                             "orientation": {"x": 0.0, "y": 0.0,
                                                             "z": math.sin(t / 2),
                                                             "w": math.cos(t / 2)}}}
                                   for k, (x, y, t) in enumerate(w.tolist())]})
        text = (f"# lbbc paths: one nav_msgs/Path per robot, units={units}\n"
                + yaml.safe_dump_all(docs, sort_keys=False))
    with atomic_path(path) as tmp:
        Path(tmp).write_text(text)
    return path


def read_paths(path):
    """``(frame_id, [waypoints (k, 3) of each robot])`` of a file :func:`write_paths` wrote
    (yaw from the quaternion in a YAML file); a one-line error for one that is not."""
    path = Path(path)
    try:
        text = path.read_text()
    except OSError as e:
        raise LbbcError(f"{path}: cannot read it ({e.strerror})") from None
    suffix = path.suffix.lower()
    try:
        if suffix == ".json":
            data = json.loads(text)
            return data["frame_id"], [np.asarray(r["waypoints"], dtype=np.float64).reshape(-1, 3)
                                      for r in data["robots"]]
        if suffix == ".csv":
            head, _, *lines = text.splitlines()
            frame = head.split("frame_id=", 1)[1].split(",", 1)[0]
            out = {}
            for line in lines:
                i, _, x, y, t = line.split(",")
                out.setdefault(int(i), []).append((float(x), float(y), float(t)))
            return frame, [np.asarray(out[i]) for i in sorted(out)]
        docs = list(yaml.safe_load_all(text))
        paths = []
        for d in docs:
            w = [(p["pose"]["position"]["x"], p["pose"]["position"]["y"],
                  2 * math.atan2(p["pose"]["orientation"]["z"], p["pose"]["orientation"]["w"]))
                 for p in d["poses"]]
            paths.append(np.asarray(w, dtype=np.float64).reshape(-1, 3))
        return docs[0]["header"]["frame_id"], paths
    except (KeyError, IndexError, ValueError, TypeError, AttributeError, yaml.YAMLError) as e:
        raise LbbcError(f"{path}: not a paths file lbbc wrote ({type(e).__name__}: "
                        f"{str(e)[:80]})") from None
