"""Gymnasium environments of the experiment, registered on import: ``icub_aff_sim/Affordance-v0``
(one trial per episode), ``icub_aff_sim/ToolChoice-v0`` (choose the manipulator for a goal)
and ``icub_aff_sim/ToolUse-v0`` (the working point's velocity at 25 Hz); docs/envs.md.

``import icub_aff_sim`` does not import gymnasium; ``import icub_aff_sim.envs`` does, and
registers the three ids, so ``gymnasium.make("icub_aff_sim/Affordance-v0")`` works after it.
"""

from __future__ import annotations

import gymnasium

#: id -> entry point of every environment of the package.
ENVIRONMENTS: dict[str, str] = {
    "icub_aff_sim/Affordance-v0": "icub_aff_sim.envs.affordance:AffordanceEnv",
    "icub_aff_sim/ToolChoice-v0": "icub_aff_sim.envs.tool_choice:ToolChoiceEnv",
    "icub_aff_sim/ToolUse-v0": "icub_aff_sim.envs.tool_use:ToolUseEnv",
}
#: Steps of a ToolUse-v0 episode at most (gymnasium's TimeLimit truncates there): 12 s
#: of the controller's 25 Hz, past the longest trial's 9 s.
TOOL_USE_STEPS = 300


def register() -> None:
    """Register the environments with gymnasium (once: a second import changes nothing)."""
    for env_id, entry_point in ENVIRONMENTS.items():
        if env_id in gymnasium.registry:
            continue
        steps = TOOL_USE_STEPS if env_id.endswith("ToolUse-v0") else None
        gymnasium.register(env_id, entry_point=entry_point, max_episode_steps=steps)


register()

__all__ = ["ENVIRONMENTS", "TOOL_USE_STEPS", "register"]
