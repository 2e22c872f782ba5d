"""Planning: the SoLo local planner (with its PID controller and safety check), the Voronoi global planner on
ROS-style occupancy maps, and goal ordering: the paper's three layers."""

from solonav.planning.controller import PID, Controller, ControllerConfig, PIDGains
from solonav.planning.free_space import PlanningError
from solonav.planning.global_planner import Path as GlobalPath
from solonav.planning.global_planner import VoronoiPlanner
from solonav.planning.goal_order import order_goals
from solonav.planning.local_planner import LocalPlannerConfig, PlanStep, SoloPlanner, TrackPredictor
from solonav.planning.map_files import load_map, save_map
from solonav.planning.maps import MapError, OccupancyMap, rasterize_obstacles
from solonav.planning.safety import SafetyConfig, SafetyReport, safe_command

__all__ = ["PID", "Controller", "ControllerConfig", "GlobalPath", "LocalPlannerConfig", "MapError", "OccupancyMap",
           "PIDGains", "PlanStep", "PlanningError", "SafetyConfig", "SafetyReport", "SoloPlanner", "TrackPredictor",
           "VoronoiPlanner", "load_map", "order_goals", "rasterize_obstacles", "safe_command", "save_map"]
