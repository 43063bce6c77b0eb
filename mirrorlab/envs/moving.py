"""Moving targets: what changes when the target follows a sequence (thesis 3.7, 5.1, Table 10).

The moving-target mode itself lives in the one mirror env:
``MirrorEnv(moving=n, sequences="test")`` shows a sequence of connected poses
(:mod:`mirrorlab.envs.sequences`), the target advancing to the sequence's next pose every
``n`` frames, without a reset. This module holds what that mode and its users share:

- the values ``moving`` takes (:func:`check_moving`), and the training set of rates
  :data:`MOVING_SCHEDULE`, from still targets (n = infinity) to a new pose every frame;
- the tracking inputs, optional observation keys (:data:`TRACKING_KEYS`) that let a
  policy anticipate where the target goes next, computed by :class:`TargetMotion` from
  the stream of target states the policy is shown: the true ones, or the understanding
  network's guesses (:class:`mirrorlab.learning.understanding.UnderstoodTargets`), never a mix.

The thesis's policy "had no information of movement of the targets" (5.1): its inputs
were one state and one target state at a time. ``target_velocity`` is that information.
"""
from __future__ import annotations

import math
from collections import deque

import numpy as np

from mirrorlab.core.errors import MirrorlabError, unknown_name
from mirrorlab.envs.sequences import BOTH, SYNTHETIC

STILL = math.inf
"""n = infinity: the target never advances (a still target, drawn from a sequence)"""
MOVING_SCHEDULE = (STILL, 30, 10, 3, 1)
"""training's rates, one drawn per episode (uniformly): still targets, then a new pose every 30, 10, 3 and
every frame"""
TRACKING_KEYS = ("target_velocity", "target_history")
"""the optional tracking observation keys (see :class:`TargetMotion`)"""
HISTORY_FRAMES = 4
"""frames of target states in ``target_history``"""


def check_moving(moving) -> tuple[float, ...]:
    """The rates ``moving`` stands for, as a tuple: ``n`` (frames per pose, a whole number of
    at least 1, or ``math.inf`` for a still target) alone, or a non-empty sequence of them to
    draw from per episode."""
    rates = tuple(moving) if isinstance(moving, (tuple, list)) else (moving,)
    for n in rates:
        ok = isinstance(n, (int, float, np.integer, np.floating)) and not isinstance(n, bool) and (
            n == math.inf or (float(n).is_integer() and n >= 1))
        if not ok:
            raise MirrorlabError(f"moving {moving!r}: give the frames per target pose, a whole number of at least 1 "
                                 f"(1: a new pose every frame), math.inf for a still target, or a tuple of them")
    if not rates:
        raise MirrorlabError("moving (): give at least one rate, e.g. moving=(math.inf, 10, 1)")
    return tuple(math.inf if n == math.inf else int(n) for n in rates)


class TargetMotion:
    """The tracking inputs, from the target states a policy is shown, one per frame.

    Feed it the target state (F,) at the reset (:meth:`reset`) and after every step
    (:meth:`step`). The target state changes only when the target advances (every n
    frames), so a change of state marks a new target pose, and the frames between the
    last two changes are the rate n:

    - ``velocity`` (F,): (s_j - s_{j-1}) / (frames s_{j-1} was shown), the target's
      last two distinct states differenced, per frame (metres per frame for key points,
      radians per frame for joint angles): the average speed the target has moved at.
      Zero before the target has moved, and again once a new pose is overdue (shown
      longer than the last one was): a target that stopped is still.
    - ``history`` (HISTORY_FRAMES * F,): the target states of the last
      :data:`HISTORY_FRAMES` frames, the current one first (before the first frames,
      the first state repeated).

    It reads nothing but the states, so it gives the same inputs on the true target
    states and on an understanding network's guesses of them.
    """

    def __init__(self, dim: int, history: int = HISTORY_FRAMES):
        self.dim, self.history_frames = int(dim), int(history)
        self.reset(np.zeros(self.dim))

    def reset(self, state: np.ndarray) -> None:
        """A new episode: ``state`` (F,) is the first target, shown now."""
        state = np.array(state, dtype=np.float64)
        self.current, self.previous = state, None
        self.shown = 0  # frames the current state has been shown
        self.interval = 0  # frames the previous state was shown
        self._history = deque([state] * self.history_frames, maxlen=self.history_frames)

    def step(self, state: np.ndarray) -> None:
        """One frame later: ``state`` (F,) is the target shown now."""
        state = np.array(state, dtype=np.float64)
        self.shown += 1
        if not np.array_equal(state, self.current):
            self.previous, self.current = self.current, state
            self.interval, self.shown = self.shown, 0
        self._history.appendleft(state)

    @property
    def velocity(self) -> np.ndarray:
        if self.previous is None or self.shown > self.interval:
            return np.zeros(self.dim)
        return (self.current - self.previous) / self.interval

    @property
    def history(self) -> np.ndarray:
        return np.concatenate(list(self._history))

    def observation(self, keys) -> dict[str, np.ndarray]:
        """The tracking keys among ``keys``, as float32 arrays."""
        values = {"target_velocity": lambda: self.velocity, "target_history": lambda: self.history}
        return {k: values[k]().astype(np.float32) for k in keys if k in values}


def tracking_dims(key: str, feature_dim: int) -> int:
    """The size of tracking key ``key`` for an agent with ``feature_dim`` pose features."""
    return feature_dim * (HISTORY_FRAMES if key == "target_history" else 1)


# --- training on moving targets (the curriculum's ``moving`` setting) --------------------------------------------------------

TRAIN_SEQUENCES = "train"
"""the sequence pool training draws from by default (the test pool is the tracking evaluation's)"""
TRAINING_SEQUENCES = (TRAIN_SEQUENCES, SYNTHETIC, BOTH)
"""the pools a training run's moving targets may come from (the setting ``train_sequences``): the agent's own
random movement, synthetic motion at a dance's speed (:mod:`mirrorlab.envs.synthetic_motion`), or both"""


def parse_moving(text: str):
    """``--set moving=TEXT`` -> the setting: "none" (still targets from the pose pool), "schedule"
    (:data:`MOVING_SCHEDULE`), one rate ("1", "10", "inf") or rates separated by commas
    ("inf,10,1"). A bad value is a one-line :class:`MirrorlabError`."""
    text = text.strip().lower()
    if text in ("", "none"):
        return None
    if text == "schedule":
        return MOVING_SCHEDULE
    try:
        rates = check_moving(tuple(math.inf if part.strip() == "inf" else float(part) for part in text.split(",")))
    except (ValueError, MirrorlabError):
        raise MirrorlabError(f"moving {text!r}: give a rate n (frames per pose, a whole number of at least 1: 1 "
                             f"for a new pose every frame), inf (a still target), rates separated by commas, "
                             f"schedule ({','.join(map(str, MOVING_SCHEDULE))}), or none") from None
    return rates if len(rates) > 1 else rates[0]


def training_env_kwargs(moving, retry_missed: float = 0.0, sequences: str = TRAIN_SEQUENCES) -> dict:
    """The training envs' moving-target kwargs for the setting ``moving`` (None: none):
    ``{"moving": rates, "sequences": sequences}``, ``sequences`` one of :data:`TRAINING_SEQUENCES` (the
    setting ``train_sequences``). Like ``retry_missed`` they are a training curriculum, not the task, so they
    stay out of a run's ``env_kwargs``. A bad value, ``retry_missed`` beside it (a still-target curriculum), or
    ``sequences`` other than the train pool without ``moving``, is a one-line error."""
    if sequences not in TRAINING_SEQUENCES:
        raise unknown_name("train_sequences", sequences, TRAINING_SEQUENCES)
    if moving is None:
        if sequences != TRAIN_SEQUENCES:
            raise MirrorlabError(f"train_sequences={sequences} chooses the moving targets' sequences: set moving too, "
                                 f"e.g. --set moving=inf,30,10,3,1")
        return {}
    rates = check_moving(moving)
    if retry_missed:
        raise MirrorlabError(f"moving {moving!r} and retry_missed {retry_missed}: retry_missed is for still targets; "
                             f"set retry_missed=0 with moving targets")
    return {"moving": rates if len(rates) > 1 else rates[0], "sequences": sequences}
