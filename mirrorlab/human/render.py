"""The human in the mirror: the clips' own skeleton, photographed by an agent's camera.

The mirror shows an agent its own body in the target pose. For a dance the
target is a human instead: DeepMimic's humanoid (``pybullet_data/humanoid/
humanoid.urdf``, the skeleton the clips were recorded on), standing where the
agent stands, its arms in the clip's pose, in a world of its own and
photographed by the agent's camera (:class:`mirrorlab.envs.body.Camera`), so a
picture of the human is the same size, framing and background as the agent's
``target_image``. :class:`HumanWorld` is that world and :func:`human_picture`
the one call that turns an arm pose into such a picture.

Placement: the skeleton is y-up, so its base is turned a quarter turn about
x (:data:`mirrorlab.human.skeleton.SKELETON_TO_AGENT`) to face the camera (+x) with z
up; it is scaled so that its upper arm plus forearm is as long as the agent's
(0.248 for the humanoid torso, close to the clips' own 0.25; 0.155 for
Pepper); and moved so that the midpoint of its shoulders is the agent's. The
root, chest, neck and legs stay at rest (the agents have fixed torsos, and the
arms are taken in the chest's frame); only the shoulders (spherical) and
elbows (hinges) move.

Colours: the skeleton's arms wear the humanoid torso's colour code (right upper
arm blue, forearm orange, hand red; left green, purple, yellow), the rest a
skin tone, so either arm can be told apart in a 40-pixel picture; behind
Pepper the human gets Pepper's backdrop (a slate grey wall 0.8 m back), so the
two pictures share their background.
"""
from __future__ import annotations

import functools
import math
import os
import sys
from contextlib import contextmanager

import gymnasium as gym
import numpy as np
import pybullet_data

from mirrorlab.human import arms, quaternions, skeleton
from mirrorlab.envs.body import AgentSpec
from mirrorlab.envs.world import PybulletWorld, _Client, pybullet
from mirrorlab.core.errors import MirrorlabError
from mirrorlab.envs import get_agent

ARM_LINKS = ("right_shoulder", "right_elbow", "right_wrist", "left_shoulder", "left_elbow", "left_wrist")
"""the skeleton's links (their frames sit on the joints): each arm's shoulder, elbow and wrist"""
SKIN = (0.87, 0.72, 0.6, 1.0)
COLORS = {"right_shoulder": (0.15, 0.35, 0.85, 1), "right_elbow": (0.95, 0.55, 0.1, 1),
          "right_wrist": (0.85, 0.1, 0.1, 1), "left_shoulder": (0.1, 0.65, 0.25, 1),
          "left_elbow": (0.6, 0.2, 0.75, 1), "left_wrist": (0.95, 0.8, 0.1, 1)}
"""link -> RGBA: the skeleton's upper arm is its shoulder link, its forearm the elbow link, its hand the
wrist link; the humanoid torso's colours (``assets/humanoid.urdf``)"""
BACKDROPS = {"pepper": ((-0.8, 0.0, 0.0), (0.01, 1.5, 1.5), (0.62, 0.68, 0.78, 1.0))}
"""agent -> (centre, half extents, RGBA) of the scenery behind it: Pepper's backdrop (``assets/pepper.urdf``)"""
# the skeleton's shoulders' midpoint at its own scale, in its base frame with every joint at rest:
# the chest joint's origin (0, 0.944604, 0) plus the shoulder joints' (-0.0962, 0.974, +-0.73244)
SKELETON_SHOULDERS = np.array([-0.0962, 0.944604 + 0.974, 0.0])
BASE_ORIENTATION = (math.sin(math.pi / 4), 0.0, 0.0, math.cos(math.pi / 4))
"""pybullet (x, y, z, w): a quarter turn about x, the skeleton's y onto the world's z"""


@contextmanager
def _quiet():
    """Silence file descriptors 1 and 2: loading humanoid.urdf prints urdfdom warnings from C (its
    joints without an axis), which in a notebook land in whichever cell flushes next."""
    sys.stdout.flush()
    sys.stderr.flush()
    saved = [os.dup(1), os.dup(2)]
    try:
        with open(os.devnull, "w") as null:
            os.dup2(null.fileno(), 1)
            os.dup2(null.fileno(), 2)
            yield
    finally:
        for fd, copy in zip((1, 2), saved):
            os.dup2(copy, fd)
            os.close(copy)


def human_scale(agent: AgentSpec) -> float:
    """The skeleton's scale that gives it the agent's arm length (upper arm plus forearm)."""
    g = arms.GEOMETRY[agent.name]["right"]
    return (g.upper + g.forearm) / (skeleton.HUMAN_UPPER_ARM + skeleton.HUMAN_FOREARM)


class HumanWorld:
    """DeepMimic's humanoid in a pybullet DIRECT world of its own, posed by arm poses, seen by ``agent``'s camera.

    Args:
        agent: the agent whose camera, place and arm length the human takes
            (``humanoid`` or ``pepper``).
        scale: the skeleton's scale (default :func:`human_scale`).
    """

    def __init__(self, agent: AgentSpec, scale: float | None = None):
        if agent.name not in arms.GEOMETRY:
            raise MirrorlabError(f"{agent.name} has no arms for a human to show: use humanoid or pepper")
        self.agent = agent
        self.scale = float(human_scale(agent) if scale is None else scale)
        self.cid = pybullet.connect(pybullet.DIRECT)
        c = self.c = _Client(self.cid)
        geometry = arms.GEOMETRY[agent.name]
        mid = (np.asarray(geometry["right"].shoulder) + np.asarray(geometry["left"].shoulder)) / 2
        base = mid - skeleton.SKELETON_TO_AGENT @ (self.scale * SKELETON_SHOULDERS)
        with _quiet():
            self.body = c.loadURDF(os.path.join(pybullet_data.getDataPath(), "humanoid", "humanoid.urdf"),
                                   basePosition=base.tolist(), baseOrientation=BASE_ORIENTATION,
                                   useFixedBase=True, globalScaling=self.scale)
        names = {c.getJointInfo(self.body, i)[12].decode(): i for i in range(c.getNumJoints(self.body))}
        self.link_ids = [names[k] for k in ARM_LINKS]
        self.shoulder_ids = (names["right_shoulder"], names["left_shoulder"])
        self.elbow_ids = (names["right_elbow"], names["left_elbow"])
        for i in range(-1, c.getNumJoints(self.body)):
            name = "base" if i < 0 else c.getJointInfo(self.body, i)[12].decode()
            c.changeVisualShape(self.body, i, rgbaColor=COLORS.get(name, SKIN))
        if agent.name in BACKDROPS:
            centre, half, rgba = BACKDROPS[agent.name]
            shape = c.createVisualShape(pybullet.GEOM_BOX, halfExtents=half, rgbaColor=rgba)
            c.createMultiBody(baseMass=0, baseVisualShapeIndex=shape, basePosition=centre)
        cam = agent.camera
        self._view = c.computeViewMatrix(cam.eye, cam.target, cam.up)
        self._proj = c.computeProjectionMatrixFOV(cam.fov, 1.0, cam.near, cam.far)

    render = PybulletWorld.render
    project = PybulletWorld.project

    def set_arms(self, arm: skeleton.ArmPose, t: int = 0) -> None:
        """Pose the skeleton's arms as frame ``t`` of ``arm`` (shoulder quaternions, elbow angles)."""
        for side, joint, elbow in zip(skeleton.SIDES, self.shoulder_ids, self.elbow_ids):
            w, x, y, z = quaternions.quat_normalize(arm.shoulder(side)[t])
            self.c.resetJointStateMultiDof(self.body, joint, targetValue=[x, y, z, w])  # pybullet: (x, y, z, w)
            self.c.resetJointState(self.body, elbow, float(arm.elbow(side)[t]))

    def key_points(self) -> np.ndarray:
        """World positions (6, 3) of the right shoulder, elbow and wrist, then the left's (metres)."""
        states = self.c.getLinkStates(self.body, self.link_ids, computeForwardKinematics=1)
        return np.array([s[4] for s in states])

    def picture(self, arm: skeleton.ArmPose, t: int = 0, size: int = 40) -> np.ndarray:
        """The camera's picture (3, size, size) uint8 of the human with its arms as frame ``t`` of ``arm``."""
        self.set_arms(arm, t)
        return self.render(size)

    def close(self) -> None:
        if self.cid is not None and pybullet.isConnected(self.cid):
            pybullet.disconnect(self.cid)
        self.cid = None


@functools.lru_cache(maxsize=4)
def _world(agent_name: str) -> HumanWorld:
    return HumanWorld(get_agent(agent_name))


def human_picture(agent: str, arm: skeleton.ArmPose, t: int = 0, size: int = 40) -> np.ndarray:
    """The human with its arms as frame ``t`` of ``arm``, as ``agent``'s observation picture:
    uint8 (3, size, size), what ``target_image`` holds (one world per agent, kept for the process)."""
    return _world(agent).picture(arm, t, size)


class HumanInMirror(gym.ObservationWrapper):
    """The human in the mirror of a moving-target env: ``target_image`` shows the human with its arms as
    pose ``target_index`` of ``arm`` (the env's sequence is ``arm`` retargeted), not the agent's body.

    Only the picture changes: the target state (the agent's retargeted pose) is still what the env
    measures against, and what an understanding network must read from the human's picture. Put it
    under :class:`mirrorlab.learning.understanding.UnderstoodTargets` (``make_test_env(..., wrap=...)``).
    """

    def __init__(self, env: gym.Env, arm: skeleton.ArmPose, image_size: int = 40):
        super().__init__(env)
        self.arm, self.image_size = arm, int(image_size)
        self.agent = env.unwrapped.agent.name
        self._index, self._picture = None, None

    def observation(self, obs: dict) -> dict:
        if "target_image" not in obs:
            return obs
        i = int(self.env.unwrapped.target_index)
        if i != self._index:  # a new pose: one picture per pose, as the mirror renders one
            self._index, self._picture = i, human_picture(self.agent, self.arm, i, self.image_size)
        return {**obs, "target_image": self._picture.copy()}
