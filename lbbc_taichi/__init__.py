"""lbbc_taichi: harmonic-field path planning (LBBC and 4EGSOR) on Taichi.

The whole job from one import::

    import lbbc_taichi as lt
    scene = lt.load_scene("map.map").with_goal((20, 30))
    field = lt.solve(scene)                      # the log field (guides from every cell)
    paths = lt.plan(scene, field, starts=lt.random_free_cells(scene, 100, seed=1))

Nothing here starts Taichi: call :func:`init` (or let the first solve start the CPU).
Taichi's import banner is off unless ``ENABLE_TAICHI_HEADER_PRINT`` says otherwise,
so that ``--json`` output stays pure.
"""

import os

os.environ.setdefault("ENABLE_TAICHI_HEADER_PRINT", "0")

from .agents import (CONTROLLERS, Params, PlanResult, TeamResult, percent_valid, plan,
                     plan_together)
from .backend import available_archs, init, probe
from .errors import LbbcError
from .fieldio import load_field, save_field
from .lifelong import LifelongResult, plan_lifelong
from .planner import Planner
from .representation import REPRESENTATIONS
from .scenarios import run_scenarios
from .suite import run_suite
from .scene import (FREE, GOAL, WALL, Scenario, Scene, SceneBuilder, label_regions, load_scenarios,
                    load_scene, random_free_cells)
from .solvers import (SolveResult, available_methods, factor_cache, omega_scan, solve,
                      solve_many)
from .version import __version__

__all__ = ["init", "available_archs", "probe", "LbbcError", "Scene", "SceneBuilder",
           "Scenario", "load_scene", "load_scenarios", "FREE", "WALL", "GOAL", "solve",
           "solve_many", "factor_cache", "omega_scan", "available_methods", "SolveResult",
           "REPRESENTATIONS",
           "plan", "PlanResult", "Params", "plan_together", "TeamResult", "CONTROLLERS",
           "percent_valid", "run_scenarios", "save_field", "load_field", "label_regions",
           "random_free_cells", "run_suite", "Planner", "plan_lifelong", "LifelongResult",
           "__version__"]
