"""The mirror environment: one environment for every agent.

The agent's body lives in one physics world; a second, passive copy of the same
body, the mirror, lives in another and holds the target pose. Both are
photographed by the same camera, so the target looks exactly like the agent
would in that pose. Targets are the agent's own poses (see ``poses.py``).

Observation (a ``gymnasium.spaces.Dict``, any subset of these keys):

- ``state``:        float32 (feature_dim + n_joints,) pose features, then joint speeds
- ``target_state``: float32 (feature_dim,) the target pose's features
- ``image``:        uint8 (3, H, W) RGB picture of the agent
- ``target_image``: uint8 (3, H, W) RGB picture of the target

Two privileged keys, never produced unless asked for: what a teacher trained in
joint space reads while a key-point student learns (the ``teacher`` setting, :mod:`mirrorlab.training.kickstart`):

- ``joint_state``:   float32 (2 n_joints,) joint angles (rad), then joint speeds (rad/s)
- ``target_joints``: float32 (n_joints,) the target pose's joint angles (rad)

Two tracking keys, also only when asked for (:mod:`mirrorlab.envs.moving`'s :class:`TargetMotion`;
zero velocity for a still target):

- ``target_velocity``: float32 (feature_dim,) the target's last two distinct states
  differenced, per frame (m/frame for key points, rad/frame for joint angles)
- ``target_history``:  float32 (HISTORY_FRAMES * feature_dim,) the target states of the last frames

Moving targets (``moving=n``): the target is a sequence of connected poses of the agent's
own movement (:mod:`mirrorlab.envs.sequences`), advancing to the sequence's next pose every n
frames, without a reset, for any agent.

Images are rendered only when their key is asked for, and the target image
only once per target (inside :func:`shared_target_pictures`, once per target pose in the process).
"""
from __future__ import annotations

import contextlib
import math
from dataclasses import replace
from pathlib import Path

import cv2
import gymnasium as gym
import numpy as np

from mirrorlab.envs.body import AgentSpec
from mirrorlab.envs.world import PybulletWorld
from mirrorlab.core.errors import MirrorlabError, unknown_name
from mirrorlab.envs.moving import HISTORY_FRAMES, TRACKING_KEYS, TargetMotion, check_moving
from mirrorlab.envs.poses import balanced_weights, pose_pool
from mirrorlab.envs.rewards import REWARDS, get_reward
from mirrorlab.envs.sequences import sequence_pool

OBS_KEYS = ("state", "target_state", "image", "target_image")
PRIVILEGED_KEYS = ("joint_state", "target_joints", "target_joint_velocity")
"""what only a teacher reads: the body's joints, the target's joint angles and their velocity (rad per frame,
:class:`~mirrorlab.envs.moving.TargetMotion` over the joint angles: what a controller that leads needs)"""
FEATURES = ("key_points", "joint_angles")
TARGET_SAMPLING = ("visited", "balanced", "uniform")

_PICTURES: dict | None = None
"""(agent, picture side, target pose bytes) -> its target picture, while :func:`shared_target_pictures` is on"""
PICTURE_MEMO_LIMIT = 50_000
"""pictures the memo keeps at most (50,000 of 40x40 RGB: 240 MB); past it, pictures are rendered as usual"""


@contextlib.contextmanager
def shared_target_pictures():
    """Within the block, every env of the process renders a target pose's picture once: the next env shown
    the same pose (another policy following the same test sequences) gets a copy. A picture is the
    mirror's body at the pose, photographed by a fixed camera, so the copy is the picture a render
    would make. Table 10's understood rows use it: four policies follow the same 34,000 target poses."""
    global _PICTURES
    outer, _PICTURES = _PICTURES, ({} if _PICTURES is None else _PICTURES)
    try:
        yield
    finally:
        _PICTURES = outer


class MirrorEnv(gym.Env):
    """An agent in front of the mirror, learning to take the pose it sees.

    Args:
        agent: the body (an :class:`AgentSpec`).
        reward: "absolute", "velocity" (default, the thesis's choice) or "velocity-costs".
        targets: "visited" (default: poses the agent visited under random
            movement, as the thesis code did), "balanced" (the same poses, the
            rarely visited ones drawn more often: see
            :func:`mirrorlab.envs.poses.balanced_weights`), "uniform" (joint angles uniform
            within the ranges) or the name of one of the agent's
            ``named_poses`` (a static target, e.g. Pepper's "hurray").
        poses: for "visited": "train" (default), "test", or a ``.npz`` pose file.
        episode_frames: frames per episode before truncation (300, as the thesis).
        image_size: side of the square observation images in pixels (40).
        obs_keys: which observation keys to produce (the four of :data:`OBS_KEYS`
            by default; :data:`PRIVILEGED_KEYS` only when asked for).
        render_mode: None or "rgb_array" (agent and target side by side).
        render_size: side in pixels of each half of the ``render()`` picture.
        features: what the state, the target state and the potential are made
            of: None (default) for the agent's own (key points for the reacher
            and the humanoid, joint angles for Pepper), or "key_points" /
            "joint_angles" to override it. The humanoid in joint angles is a
            privileged task: a teacher for the key-point policy.
        moving: None (default: still targets, drawn by ``targets``), or moving targets:
            the frames n each pose of a sequence is shown (1: a new pose every frame;
            ``math.inf``: a still target, one pose of a sequence), or a tuple of rates
            from which each episode draws its own (training:
            :data:`mirrorlab.envs.moving.MOVING_SCHEDULE`). The episode starts with pose
            ``sequence_start`` of a sequence and the target advances exactly every n
            frames, never resetting the agent; after the sequence's last pose the target
            stays. ``reset`` options ``sequence`` (index), ``moving`` (n) and
            ``sequence_start`` fix what is otherwise drawn: the sequence uniformly, n from
            the rates, the first pose uniformly among those that leave the episode a
            moving target to its end (pose 0 at n = 1 with 300-frame sequences and
            episodes). ``info["target_index"]`` is the pose that was the target during the
            step. ``targets`` is for still targets only.
        sequences: for ``moving``: "train" (default), "test" (the tracking evaluation's,
            never trained on), or a ``.npz`` sequence file.
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 60}

    def __init__(
        self,
        agent: AgentSpec,
        reward: str = "velocity",
        targets: str = "visited",
        poses: str | Path = "train",
        episode_frames: int = 300,
        image_size: int = 40,
        obs_keys: tuple[str, ...] = OBS_KEYS,
        render_mode: str | None = None,
        render_size: int = 320,
        features: str | None = None,
        moving=None,
        sequences: str | Path = "train",
    ):
        if targets not in TARGET_SAMPLING and targets not in agent.named_poses:
            raise unknown_name("target sampling", targets, (*TARGET_SAMPLING, *agent.named_poses))
        known = OBS_KEYS + PRIVILEGED_KEYS + TRACKING_KEYS
        bad = [k for k in obs_keys if k not in known]
        if bad or not obs_keys:
            raise MirrorlabError(f"unknown observation keys {bad or '(none)'}: choose from {', '.join(known)}")
        if features is not None and features not in FEATURES:
            raise unknown_name("features", str(features), FEATURES)
        if features == "key_points" and not agent.key_points:
            raise MirrorlabError(f"{agent.name} has no key points: use features=joint_angles (or leave it unset)")
        # angles are unbounded in the observation space: a joint without limits winds past its
        # range (the reacher's visited poses hold angles of -3 pi)
        angle_bound = np.inf
        if features is not None and features != agent.features:  # the same body, other numbers
            bound = angle_bound if features == "joint_angles" else agent.feature_bound
            agent = replace(agent, features=features, feature_bound=bound)
        if render_mode not in (None, "rgb_array"):
            raise unknown_name("render mode", str(render_mode), ["rgb_array"])
        if int(image_size) < 8:
            raise MirrorlabError(f"image_size {image_size} is too small: use 8 pixels or more (default 40)")
        if int(episode_frames) < 1:
            raise MirrorlabError(f"episode_frames {episode_frames} must be a positive number of frames")
        self.moving = None if moving is None else check_moving(moving)
        self.agent = agent
        self.reward_name = reward
        self.reward_fn = get_reward(reward)
        self.target_sampling = targets
        self.poses = pose_pool(agent, poses) if targets in ("visited", "balanced") else None
        self._pose_weights = balanced_weights(self.poses.q, agent.ranges) if targets == "balanced" else None
        self.episode_frames = int(episode_frames)
        self.image_size = int(image_size)
        self.obs_keys = tuple(k for k in known if k in obs_keys)  # canonical order
        self.render_mode = render_mode
        self.render_size = int(render_size)

        n, f = agent.n_joints, agent.feature_dim
        self.action_space = gym.spaces.Box(-1.0, 1.0, shape=(n,), dtype=np.float32)
        image = gym.spaces.Box(0, 255, shape=(3, self.image_size, self.image_size), dtype=np.uint8)
        high = np.concatenate([np.full(f, agent.feature_bound), np.full(n, agent.max_joint_speed)]).astype(np.float32)
        joint_high = np.concatenate([np.full(n, angle_bound), np.full(n, agent.max_joint_speed)]).astype(np.float32)
        spaces = {
            "state": gym.spaces.Box(-high, high, dtype=np.float32),
            "target_state": gym.spaces.Box(-high[:f], high[:f], dtype=np.float32),
            "image": image,
            "target_image": image,
            "joint_state": gym.spaces.Box(-joint_high, joint_high, dtype=np.float32),
            "target_joints": gym.spaces.Box(-joint_high[:n], joint_high[:n], dtype=np.float32),
            "target_velocity": gym.spaces.Box(-np.inf, np.inf, shape=(f,), dtype=np.float32),
            "target_history": gym.spaces.Box(-np.inf, np.inf, shape=(HISTORY_FRAMES * f,), dtype=np.float32),
            "target_joint_velocity": gym.spaces.Box(-np.inf, np.inf, shape=(n,), dtype=np.float32),
        }
        self.observation_space = gym.spaces.Dict({k: spaces[k] for k in self.obs_keys})

        self.world = self._make_world(agent)
        self.mirror = PybulletWorld(agent)  # the passive copy that holds the target pose
        self.target_q = np.zeros(n)
        self.start_q = np.zeros(n)  # this episode's start pose (radians)
        self.target_features = np.zeros(f)
        self._target_image: np.ndarray | None = None
        self._frame = 0
        self._potential = 0.0
        self.features = np.zeros(f)  # the agent's pose features at this frame
        # moving targets: the sequences, this episode's sequence, its rate n and the pose shown
        self.sequences = None
        if self.moving is not None:
            self.sequences = sequence_pool(agent, sequences)
        self.sequence, self.rate, self.target_index = 0, math.inf, 0
        self.motion = TargetMotion(f)  # the tracking inputs, from the target states shown
        self._tracks = bool(set(self.obs_keys) & set(TRACKING_KEYS))  # else the motion is not kept up to date
        # the target's joint-angle velocity, for a teacher that leads (a privileged key: no policy reads it)
        self.joint_motion = TargetMotion(n) if "target_joint_velocity" in self.obs_keys else None

    def _make_world(self, agent: AgentSpec):
        """The world the agent's body lives in (the backend seam): pybullet; Pepper's env can put NAOqi there."""
        return PybulletWorld(agent)

    # --- targets ------------------------------------------------------------
    def sample_target(self) -> np.ndarray:
        """A new target pose (joint angles, radians) by this env's target sampling."""
        if self.target_sampling == "uniform":
            return self.agent.sample_uniform(self.np_random)
        if self.target_sampling in self.agent.named_poses:
            return np.array(self.agent.named_poses[self.target_sampling], dtype=np.float64)
        if self._pose_weights is not None:
            return self.poses.q[self.np_random.choice(len(self.poses), p=self._pose_weights)].copy()
        return self.poses.q[self.np_random.integers(len(self.poses))].copy()

    def set_target(self, q: np.ndarray) -> None:
        """Put the mirror in pose ``q`` (radians) and make it the target.

        The previous-frame potential is re-measured against the new target, so
        the next velocity reward holds no jump from the change of target (the
        original code computed the first reward of an episode against the old
        target).
        """
        q = np.asarray(q, dtype=np.float64)
        if q.shape != (self.agent.n_joints,):
            raise MirrorlabError(f"target pose of shape {q.shape} for {self.agent.name}: expected ({self.agent.n_joints},) joint angles")
        self.mirror.set_pose(q)
        self.target_q = q
        self.target_features = self.mirror.features()
        self._target_image = None
        self._potential = self.potential()

    def potential(self) -> float:
        """D: Euclidean distance between the agent's and the target's pose features."""
        self.features = self.world.features()
        d = self.features - self.target_features
        return math.sqrt(d.dot(d))  # np.linalg.norm's own sum, without its checks (a frame's hot path)

    # --- gymnasium API ------------------------------------------------------
    def reset(self, *, seed: int | None = None, options: dict | None = None):
        """Start pose for the agent, then a new target (options: ``target_pose``, ``start_pose``;
        with moving targets ``sequence``, ``moving`` and ``sequence_start``)."""
        super().reset(seed=seed)
        options = options or {}
        start = options.get("start_pose")
        self.start_q = self.agent.sample_start(self.np_random) if start is None else np.asarray(start, np.float64)
        self.world.set_pose(self.start_q)  # kept: pose evaluation replays it in another env (its lanes)
        target = self._start_sequence(options) if self.moving is not None else options.get("target_pose")
        # the target is set after the agent's start pose, so D_0 is measured
        # against this episode's target
        return self.retarget(self.sample_target() if target is None else target)

    def retarget(self, q: np.ndarray):
        """Make pose ``q`` (radians) the target of the episode just reset, before its first step
        (:class:`mirrorlab.training.curricula.RetryMissed` uses it); returns (observation, info) as ``reset`` does."""
        self.set_target(q)
        self.motion.reset(self.target_features)
        if self.joint_motion is not None:
            self.joint_motion.reset(self.target_q)
        self._frame = 0
        info = {"potential": self._potential}
        if self.moving is not None:
            info["target_index"] = self.target_index
        return self._observation(), info

    def _start_sequence(self, options: dict) -> np.ndarray:
        """This episode's sequence, rate and first pose (drawn unless ``options`` fix them); its first target."""
        S, T = self.sequences.q.shape[:2]
        n = options.get("moving")
        if n is None:
            n = self.moving[self.np_random.integers(len(self.moving))] if len(self.moving) > 1 else self.moving[0]
        self.rate = check_moving(n)[0]
        i = options.get("sequence")
        self.sequence = int(self.np_random.integers(S)) if i is None else int(i)
        start = options.get("sequence_start")
        if start is None:
            # the poses this episode can show from its first one at rate n; a first pose drawn among
            # those that keep the target moving to the episode's end (any pose for a still target)
            shown = 1 if self.rate == math.inf else math.ceil(self.episode_frames / self.rate)
            start = int(self.np_random.integers(max(1, T - shown + 1)))
        if not (0 <= self.sequence < S and 0 <= int(start) < T):
            raise MirrorlabError(f"sequence {self.sequence}, pose {start}: the sequence set has {S} sequences of "
                                 f"{T} poses; give indices within them")
        self.target_index = int(start)
        return self.sequences.q[self.sequence, self.target_index]

    def step(self, action):
        a = self._check_action(action)
        self.agent.actuator.frame(self.world, a, self.agent.physics.frame_skip)
        self._frame += 1
        previous, self._potential = self._potential, self.potential()
        reward = float(self.reward_fn(previous, self._potential, a))
        truncated = self._frame >= self.episode_frames
        info = {"potential": self._potential}
        if self.moving is not None:
            info["target_index"] = self.target_index  # the pose the potential was measured against
            if self._frame % self.rate == 0 and self.target_index + 1 < self.sequences.frames:
                # the next pose, n frames after the last change (the agent is not touched); set_target
                # re-measures the potential against it, so the next reward holds no jump
                self.target_index += 1
                self.set_target(self.sequences.q[self.sequence, self.target_index])
        if self._tracks:
            self.motion.step(self.target_features)
        if self.joint_motion is not None:
            self.joint_motion.step(self.target_q)
        return self._observation(), reward, False, truncated, info

    def render(self):
        """Agent (left) and target (right) as one uint8 RGB picture (H, 2W + 4, 3)."""
        if self.render_mode != "rgb_array":
            return None
        s = self.render_size
        halves = [w.render(s).transpose(1, 2, 0).copy() for w in (self.world, self.mirror)]
        for img, label in zip(halves, ("agent", "target")):
            cv2.putText(img, label, (8, 24), cv2.FONT_HERSHEY_SIMPLEX, 0.7, (20, 20, 20), 2, cv2.LINE_AA)
        gap = np.full((s, 4, 3), 255, dtype=np.uint8)
        return np.concatenate([halves[0], gap, halves[1]], axis=1)

    def close(self):
        self.world.close()
        self.mirror.close()

    # --- helpers ------------------------------------------------------------
    def _target_picture(self, q: np.ndarray | None = None) -> np.ndarray:
        """The mirror's picture at pose ``q`` (default: the target's, where the mirror stands), (3, H, W) uint8:
        rendered, or the process's copy (:func:`shared_target_pictures`; only for the plain pybullet mirror, whose
        picture is its pose's)."""
        q = self.target_q if q is None else q
        memo = _PICTURES
        if memo is None or type(self.mirror) is not PybulletWorld:
            return self.mirror.render(self.image_size)
        key = (self.agent.name, self.image_size, q.tobytes())
        picture = memo.get(key)
        if picture is None:
            picture = self.mirror.render(self.image_size)
            if len(memo) < PICTURE_MEMO_LIMIT:
                memo[key] = picture
        return picture

    def picture_at(self, q: np.ndarray) -> np.ndarray:
        """The target picture (3, H, W) uint8 that a target at pose ``q`` (radians) will show, as
        :meth:`set_target` and the observation make it. It moves the mirror to ``q``: call it between
        episodes (the next reset puts the mirror at its target again)."""
        q = np.asarray(q, dtype=np.float64)
        self.mirror.set_pose(q)
        return self._target_picture(q)

    def _check_action(self, action) -> np.ndarray:
        a = np.asarray(action, dtype=np.float64)
        if a.shape != self.action_space.shape:
            n = self.agent.n_joints
            raise MirrorlabError(f"action of shape {a.shape} for {self.agent.name}: expected shape ({n},) with values in [-1, 1]")
        if not np.isfinite(a).all():
            raise MirrorlabError(f"action {a.tolist()} holds NaN or inf: the policy diverged; check its inputs and learning rate")
        return np.minimum(np.maximum(a, -1.0), 1.0)  # a.clip's numbers, without its dispatch

    def _observation(self) -> dict:
        obs = {}
        if "state" in self.obs_keys:
            _, qd = self.world.joint_state()
            # self.features was read by potential() this frame
            obs["state"] = np.concatenate([self.features, qd]).astype(np.float32)
        if "target_state" in self.obs_keys:
            obs["target_state"] = self.target_features.astype(np.float32)
        if "image" in self.obs_keys:
            obs["image"] = self.world.render(self.image_size)
        if "target_image" in self.obs_keys:
            if self._target_image is None:
                self._target_image = self._target_picture()
            obs["target_image"] = self._target_image.copy()
        if "joint_state" in self.obs_keys:
            q, qd = self.world.joint_state()
            obs["joint_state"] = np.concatenate([q, qd]).astype(np.float32)
        if "target_joints" in self.obs_keys:
            obs["target_joints"] = self.target_q.astype(np.float32)
        if self.joint_motion is not None:
            obs["target_joint_velocity"] = self.joint_motion.velocity.astype(np.float32)
        if self._tracks:
            obs.update(self.motion.observation(self.obs_keys))
        return obs


__all__ = ["FEATURES", "MirrorEnv", "OBS_KEYS", "PRIVILEGED_KEYS", "REWARDS"]
