"""Scenes: the grid model, shapes, TOML scene files, scene scripting and map loaders."""

from pathlib import Path

from ..errors import LbbcError
from .builder import SceneBuilder
from .maps import (Scenario, load_image, load_movingai_map, load_ros_yaml, load_scenarios,
                   read_cells, scenarios_for)
from .model import FREE, GOAL, WALL, Scene, check_fits
from .regions import (clearance, goal_connected, label_regions, largest_region,
                      random_free_cells)
from .toml_scene import read_scene_file

LOADERS = {
    ".toml": "scene file",
    ".map": "Moving AI map",
    ".yaml": "ROS map_server map",
    ".yml": "ROS map_server map",
    ".png": "occupancy image",
    ".pgm": "occupancy image",
}


def load_scene(path, size=None, *, threshold=128, unknown="blocked"):
    """Load a scene or map, chosen by suffix.

    Parameters
    ----------
    path : str or Path
        ``.toml`` scene file, Moving AI ``.map``, ROS ``.yaml`` (+ image), ``.png`` / ``.pgm``.
    size : int, optional
        Draw a scene file at this many cells along its longer side (scene files only;
        maps keep their own cells so that their queries stay valid).
    threshold : int
        For plain images: pixels darker than this are blocked.
    unknown : {"blocked", "free"}
        For ROS maps: what unknown cells become.

    Examples
    --------
    >>> import lbbc_taichi as lt
    >>> lt.load_scene("scenes/fig3b.toml", size=64).shape          # from the repository root
    (64, 64)
    >>> lt.load_scene("no-such.map")
    Traceback (most recent call last):
    lbbc_taichi.errors.LbbcError: no-such.map: no such file; expected a Moving AI map
    """
    path = Path(path)
    suffix = path.suffix.lower()
    if suffix not in LOADERS:
        raise LbbcError(f"{path}: unknown file type {suffix or '(none)'!r}; expected one of "
                        f"{', '.join(LOADERS)}")
    if not path.is_file():
        raise LbbcError(f"{path}: no such file; expected a {LOADERS[suffix]}")
    if size is not None and suffix != ".toml":
        raise LbbcError(f"{path}: size: only scene files (.toml) rescale; a map keeps its own cells")
    if suffix == ".toml":
        return read_scene_file(path).build(size)
    if suffix == ".map":
        return load_movingai_map(path)
    if suffix in (".yaml", ".yml"):
        return load_ros_yaml(path, unknown=unknown)
    return load_image(path, threshold=threshold)


__all__ = ["FREE", "WALL", "GOAL", "Scene", "SceneBuilder", "Scenario", "load_scene",
           "load_scenarios", "scenarios_for", "load_movingai_map", "load_ros_yaml", "load_image",
           "read_scene_file", "read_cells", "check_fits", "LOADERS", "label_regions", "largest_region",
           "goal_connected", "clearance", "random_free_cells"]
