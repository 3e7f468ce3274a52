"""lbbc_taichi: harmonic-field path planning (LBBC and 4EGSOR) on Taichi.

Nothing here starts Taichi: call :func:`init` (or let the first solve start the CPU).
Taichi's import banner is off unless ``ENABLE_TAICHI_HEADER_PRINT`` says otherwise,
so that ``--json`` output stays pure.
"""

import os

os.environ.setdefault("ENABLE_TAICHI_HEADER_PRINT", "0")

from .backend import available_archs, init, probe
from .errors import LbbcError
from .scene import (FREE, GOAL, WALL, Scenario, Scene, SceneBuilder, load_scenarios,
                    load_scene)
from .solvers import SolveResult, available_methods, omega_scan, solve

__version__ = "0.1.0"

__all__ = ["init", "available_archs", "probe", "LbbcError", "Scene", "SceneBuilder",
           "Scenario", "load_scene", "load_scenarios", "FREE", "WALL", "GOAL", "solve",
           "omega_scan", "available_methods", "SolveResult", "__version__"]
