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

# The public API beyond names and errors pulls in MuJoCo, dm_control, mink or pgmpy;
# it is imported on first use, so `import icub_aff_sim` stays cheap.
_LAZY = {
    "describe": "features",
    "build_scene": "scene",
    "Scene": "scene",
    "Imaginer": "imagination",
    "imagine": "imagination",
    "write_imagination": "imagination",
    "view_plan": "imagination",
    "left_eye_pose": "eye",
    "view_fidelity": "fidelity",
    "CartesianController": "control",
    "plan_action": "actions",
    "TrialRunner": "trial",
    "TrialSpec": "trial",
    "TrialResult": "trial",
    "load_config": "config",
    "ExperimentConfig": "config",
    "NoiseConfig": "config",
    "run_campaign": "campaign",
    "trial_specs": "campaign",
    "AffordanceNetwork": "network",
    "evaluate_run": "learning",
    "transfer_runs": "learning",
    "LearningConfig": "config",
    "import_published": "published",
    "export_published": "published",
    "expand_affordances": "dataset",
    "read_trials": "dataset",
    "read_trajectories": "dataset",
    "TrajectoryRecorder": "trajectory",
    "replay_trial": "replay",
}


def __getattr__(name: str):
    module = _LAZY.get(name)
    if module is None:
        raise AttributeError(f"module 'icub_aff_sim' has no attribute {name!r}")
    import importlib

    value = getattr(importlib.import_module(f".{module}", __name__), name)
    globals()[name] = value
    return value


__all__ = [
    *_LAZY,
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
