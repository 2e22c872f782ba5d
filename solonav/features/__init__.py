"""The local grid and its feature layers (section III-C): goal distance, obstacles, predictions, social distance.

Layers are plug-ins registered by name in ``LAYERS``; a model's ``FeatureSpec`` rebuilds its own stack with
``FeatureStack.from_spec`` (docs/features.md). Importing this package loads no crowd simulator (world, ORCA).
"""

from solonav.features.grid import GridPose, LocalGrid
from solonav.features.layers import (
    LAYERS,
    ArrivalConflictLayer,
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
from solonav.features.stack import (
    DEFAULT_LAYERS,
    FEATURE_VERSION,
    FeatureSpec,
    FeatureStack,
    LayerSpec,
    default_layers,
    inputs_from_observation,
)

__all__ = [
    "DEFAULT_LAYERS",
    "FEATURE_VERSION",
    "LAYERS",
    "ArrivalConflictLayer",
    "FeatureInput",
    "FeatureLayer",
    "FeatureSpec",
    "FeatureStack",
    "GoalDistanceLayer",
    "GridPose",
    "LayerSpec",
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
