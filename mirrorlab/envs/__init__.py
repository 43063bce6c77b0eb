"""Agents in front of a mirror: every agent is a spec plugged into one ``MirrorEnv``.

``ENVS`` maps the command line's short names to registered gymnasium ids.
"""
from __future__ import annotations

import gymnasium as gym

from mirrorlab.core.errors import unknown_name
from mirrorlab.envs.body import AgentSpec
from mirrorlab.envs.humanoid_body import HUMANOID
from mirrorlab.envs.pepper_body import PEPPER
from mirrorlab.envs.reacher_body import REACHER

ENVS = {"reacher": "mirrorlab/Reacher-v0", "pepper": "mirrorlab/Pepper-v0",
        "humanoid": "mirrorlab/Humanoid-v0"}
"""short name -> gymnasium id"""

_ENTRY_POINTS = {"reacher": "mirrorlab.envs.reacher:ReacherEnv", "pepper": "mirrorlab.envs.pepper:PepperEnv",
                 "humanoid": "mirrorlab.envs.humanoid:HumanoidEnv"}


def get_agent(name: str) -> AgentSpec:
    """The :class:`AgentSpec` of the agent called ``name``."""
    if name == "reacher":
        return REACHER
    if name == "humanoid":
        return HUMANOID
    if name == "pepper":
        return PEPPER
    raise unknown_name("env", name, ENVS)


def env_id(name: str) -> str:
    """Gymnasium id for a short env name ("reacher") or an id itself."""
    if name in ENVS:
        return ENVS[name]
    if name in ENVS.values():
        return name
    raise unknown_name("env", name, ENVS)


def make(name: str, **kwargs) -> gym.Env:
    """``gymnasium.make`` by short name or id, with a one-line error for unknown names."""
    return gym.make(env_id(name), **kwargs)


def register_all() -> None:
    for short, gid in ENVS.items():
        if gid not in gym.registry:
            gym.register(gid, entry_point=_ENTRY_POINTS[short])


register_all()
