"""Planning: the SoLo local planner, its PID controller and safety check (global planner and goal ordering too)."""

from solonav.planning.controller import PID, Controller, ControllerConfig, PIDGains
from solonav.planning.local_planner import LocalPlannerConfig, PlanStep, SoloPlanner
from solonav.planning.safety import SafetyConfig, SafetyReport, safe_command

__all__ = ["PID", "Controller", "ControllerConfig", "LocalPlannerConfig", "PIDGains", "PlanStep", "SafetyConfig",
           "SafetyReport", "SoloPlanner", "safe_command"]
