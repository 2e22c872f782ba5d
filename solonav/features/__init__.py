"""The local grid and its feature layers (section III-C): goal distance, obstacles, predictions, social distance."""

from solonav.features.grid import GridPose, LocalGrid
from solonav.features.layers import (
    FeatureInput,
    FeatureLayer,
    GoalDistanceLayer,
    ObstacleLayer,
    PredictionLayer,
    PredictionLayerConfig,
    SocialDistanceLayer,
    SocialLayerConfig,
    bresenham_cells,
)
from solonav.features.stack import FEATURE_VERSION, FeatureSpec, FeatureStack, default_layers, inputs_from_observation

__all__ = [
    "FEATURE_VERSION",
    "FeatureInput",
    "FeatureLayer",
    "FeatureSpec",
    "FeatureStack",
    "GoalDistanceLayer",
    "GridPose",
    "LocalGrid",
    "ObstacleLayer",
    "PredictionLayer",
    "PredictionLayerConfig",
    "SocialDistanceLayer",
    "SocialLayerConfig",
    "bresenham_cells",
    "default_layers",
    "inputs_from_observation",
]
