"""icub-aff-sim: the iCub hand-to-tool affordance experiment, regenerated in MuJoCo.

MUJOCO_GL defaults to ``egl`` (headless rendering) and must be set before MuJoCo is
imported, so it is set here, first.
"""

import os

os.environ.setdefault("MUJOCO_GL", "egl")

__version__ = "0.1.0"

from .errors import (  # noqa: E402
    AssetError,
    ConfigError,
    DatasetError,
    FeatureError,
    IcubAffSimError,
    ModelError,
    RenderError,
    SimulationError,
    UnknownNameError,
    UnsafeActionError,
)
from .vocabulary import (  # noqa: E402
    ACTION_NAMES,
    DESCRIPTORS,
    MANIPULATORS,
    NETWORK_DESCRIPTORS,
    OBJECTS,
    SHAPES,
    Action,
)

__all__ = [
    "ACTION_NAMES",
    "DESCRIPTORS",
    "MANIPULATORS",
    "NETWORK_DESCRIPTORS",
    "OBJECTS",
    "SHAPES",
    "Action",
    "AssetError",
    "ConfigError",
    "DatasetError",
    "FeatureError",
    "IcubAffSimError",
    "ModelError",
    "RenderError",
    "SimulationError",
    "UnknownNameError",
    "UnsafeActionError",
]
