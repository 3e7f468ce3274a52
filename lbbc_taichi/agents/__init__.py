"""Agents: LBBC and plain descent, every robot stepped together in Taichi; path metrics."""

from .metrics import octile_length, turns
from ..scene.regions import clearance, label_regions
from .behaviours import Params
from .solo import CONTROLLERS, PlanResult, plan
from .team import TEAM_CONTROLLERS, plan_together
from .team_result import TeamResult
from .conflicts import illegal_moves, team_conflicts
from .valid import descent_ends, mean_valid, percent_valid

__all__ = ["plan", "Params", "PlanResult", "CONTROLLERS", "label_regions", "clearance",
           "octile_length", "turns", "percent_valid", "mean_valid", "descent_ends", "plan_together",
           "TeamResult", "TEAM_CONTROLLERS", "team_conflicts", "illegal_moves"]
