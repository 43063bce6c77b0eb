"""Training curricula: what the training envs show besides the task, as gymnasium wrappers.

A curriculum changes which episodes a policy practises on, never the task it is scored on: the
periodic tests and the evaluation build their envs without these wrappers. ``train`` applies them
(:func:`training_wrappers`) from the run's :class:`mirrorlab.learning.settings.Curriculum`:

- ``train_episode_frames``: shorter training episodes (gymnasium's ``TimeLimit``). The env's own
  300 frames spend most of an episode holding a reached pose; the pose evaluation times how fast a
  pose is reached, and 200-frame episodes practise that more often.
- ``retry_missed``: a target missed at the end of an episode comes back (:class:`RetryMissed`).
"""
from __future__ import annotations

from functools import partial

import gymnasium as gym
from gymnasium.wrappers import TimeLimit

from mirrorlab.core.errors import MirrorlabError

MISSED_AT = 0.1
"""final potential at or above which an episode's target counts as missed (the pose evaluation's threshold)"""


class RetryMissed(gym.Wrapper):
    """With probability ``p``, an episode that ended with its target missed (final potential at or
    above :data:`MISSED_AT`) hands the same target to the next episode, from a new start pose.

    The poses a policy misses come back until it reaches them, instead of once in the pool's 2000.
    For still targets only. The draw is made from the env's own random generator, after the start
    pose and before any new target, so a run is the same numbers whatever wraps the env.
    """

    def __init__(self, env: gym.Env, p: float):
        super().__init__(env)
        if not 0.0 <= float(p) < 1.0:
            raise MirrorlabError(f"retry_missed {p} must be a probability in [0, 1): 1 would keep a missed target "
                                 f"forever")
        if getattr(env.unwrapped, "moving", None) is not None:
            raise MirrorlabError("retry_missed is for still targets: leave it at 0 with moving targets")
        self.p = float(p)
        self._missed = False  # did the last episode end with its target missed?

    def step(self, action):
        obs, reward, terminated, truncated, info = self.env.step(action)
        self._missed = bool(truncated) and info["potential"] >= MISSED_AT
        return obs, reward, terminated, truncated, info

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        missed, self._missed = self._missed, False
        if not (missed and self.p) or (options or {}).get("target_pose") is not None:
            return self.env.reset(seed=seed, options=options)
        env = self.env.unwrapped
        # start the episode on the missed target; then keep it with probability p, or draw a new one
        obs, info = self.env.reset(seed=seed, options={**(options or {}), "target_pose": env.target_q})
        if env.np_random.random() < self.p:
            return obs, info
        return env.retarget(env.sample_target())


def training_wrappers(retry_missed: float = 0.0, train_episode_frames: int = 0) -> list:
    """The wrappers of a run's curriculum, innermost first, for ``gymnasium.make_vec(wrappers=...)``
    (picklable, so that async envs can build them in their own processes)."""
    if train_episode_frames < 0:
        raise MirrorlabError(f"train_episode_frames {train_episode_frames} must be a positive number of frames, or "
                             f"0 for the env's own episode length")
    if not 0.0 <= retry_missed < 1.0:
        raise MirrorlabError(f"retry_missed {retry_missed} must be a probability in [0, 1)")
    wrappers = []
    if train_episode_frames:  # within the retry wrapper, which must see the shorter episodes end
        wrappers.append(partial(TimeLimit, max_episode_steps=int(train_episode_frames)))
    if retry_missed:
        wrappers.append(partial(RetryMissed, p=float(retry_missed)))
    return wrappers
