"""icub-aff-sim: the iCub hand-to-tool affordance experiment, regenerated in MuJoCo.

MUJOCO_GL defaults to ``egl`` (headless rendering) and must be set before MuJoCo is
imported, so it is set here, first.
"""

import os

os.environ.setdefault("MUJOCO_GL", "egl")

__version__ = "0.1.0"

from .core.errors import (  # noqa: E402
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
from .core.names import (  # noqa: E402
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
    "describe": "vision.features",
    "build_scene": "sim.scene",
    "Scene": "sim.scene",
    "Imaginer": "vision.silhouette",
    "imagine": "pipeline.imagine",
    "write_imagination": "pipeline.imagine",
    "view_plan": "vision.view_plan",
    "left_eye_pose": "models.eye",
    "view_fidelity": "analysis.fidelity",
    "CartesianController": "sim.control",
    "plan_action": "sim.actions",
    "TrialRunner": "sim.trial",
    "TrialSpec": "sim.spec",
    "TrialResult": "sim.spec",
    "ToolCatalog": "models.catalog",
    "load_config": "config",
    "ExperimentConfig": "config",
    "NoiseConfig": "config",
    "run_campaign": "pipeline.campaign",
    "trial_specs": "pipeline.campaign",
    "AffordanceNetwork": "learning.network",
    "evaluate_run": "learning.experiments",
    "transfer_runs": "learning.transfer",
    "LearningConfig": "config",
    "import_published": "storage.published",
    "export_published": "storage.published_export",
    "expand_affordances": "learning.expansion",
    "read_trials": "storage.tables",
    "read_trajectories": "sim.trajectory_table",
    "TrajectoryRecorder": "sim.trajectory",
    "replay_trial": "pipeline.replay",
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
