"""The thesis's three reward functions (section 3.4), chosen by name.

All three are functions of the potential ``D``: the Euclidean distance between
the agent's pose features and the target's (metres between key points for the
reacher and the humanoid, radians between joint angles for Pepper).

- ``absolute``:        r_t = -D_t
- ``velocity``:        r_t = D_{t-1} - D_t   (the thesis's choice)
- ``velocity-costs``:  r_t = D_{t-1} - D_t - 0.1 * |a_t|

``|a_t|`` is the Euclidean norm of the clipped action. The thesis text
subtracts the cost; its code added it (a sign bug, with a default weight of
+0.1): mirrorlab follows the text. Over an episode the velocity rewards
telescope: sum_t r_t = D_0 - D_T.

Two rewards beyond the thesis, in :data:`BEYOND_THESIS` (``get_reward`` knows them,
``REWARDS`` stays the thesis's three):

- ``velocity-hold``:   r_t = D_{t-1} - D_t + 0.01 * [D_t < 0.1]

the velocity reward plus a small bonus for every frame spent within the pose
evaluation's threshold: what the evaluation counts (the pose held for 50 frames),
paid for directly, where the velocity reward pays nothing for staying put.

- ``velocity-distance``: r_t = D_{t-1} - D_t - 0.1 * D_t

the velocity reward plus a small absolute term, for moving targets. With a target
that moves (``MirrorEnv(moving=n)``), D_{t-1} is measured against the target shown
during frame t, so the velocity reward no longer telescopes: an agent k frames behind
a target moving v per frame earns v a frame whatever k is (the gap the target opens,
closed again). The velocity reward cannot tell a tracker from a follower; the
distance term makes every frame of lag cost 0.1 k v. On a still target it adds
"reach it sooner" to D_0 - D_T.
"""
from __future__ import annotations

from typing import Callable

import numpy as np

from mirrorlab.core.errors import unknown_name

COST_WEIGHT = 0.1
"""weight of the movement cost in ``velocity-costs`` (thesis text)"""

HOLD_BONUS = 0.01
"""bonus per frame within :data:`HOLD_WITHIN` in ``velocity-hold``: 200 frames held earn
about what a 2-unit approach does"""
HOLD_WITHIN = 0.1
"""the pose evaluation's threshold (m or rad)"""

DISTANCE_WEIGHT = 0.1
"""weight of the absolute term -D_t in ``velocity-distance``"""

RewardFn = Callable[[float, float, np.ndarray], float]


def absolute(d_prev: float, d: float, action: np.ndarray) -> float:
    """-D_t: the closer, the better, at every frame."""
    return -d


def velocity(d_prev: float, d: float, action: np.ndarray) -> float:
    """D_{t-1} - D_t: the reward for the distance covered towards the target this frame."""
    return d_prev - d


def velocity_costs(d_prev: float, d: float, action: np.ndarray) -> float:
    """The velocity reward minus a movement cost 0.1 * |a_t|."""
    return d_prev - d - COST_WEIGHT * float(np.linalg.norm(action))


def velocity_hold(d_prev: float, d: float, action: np.ndarray) -> float:
    """The velocity reward plus 0.01 for a frame within the evaluation's threshold."""
    return d_prev - d + (HOLD_BONUS if d < HOLD_WITHIN else 0.0)


def velocity_distance(d_prev: float, d: float, action: np.ndarray) -> float:
    """The velocity reward minus 0.1 * D_t: a frame behind a moving target costs."""
    return d_prev - d - DISTANCE_WEIGHT * d


REWARDS: dict[str, RewardFn] = {
    "absolute": absolute,
    "velocity": velocity,
    "velocity-costs": velocity_costs,
}
"""the thesis's three rewards"""
BEYOND_THESIS: dict[str, RewardFn] = {"velocity-hold": velocity_hold, "velocity-distance": velocity_distance}
"""mirrorlab's own rewards, measured against the thesis's"""
_EVERY_REWARD = {**REWARDS, **BEYOND_THESIS}


def episode_rewards(potentials, actions, name: str) -> np.ndarray:
    """The rewards r_1..r_T of one episode, as the mirror environment pays them.

    ``potentials``: D_0..D_T, shape (T+1,) (D_0 is measured at reset, before any
    action); ``actions``: a_1..a_T, shape (T, n_actions). Returns shape (T,).
    For analysis and plots: the environment itself calls the reward once per frame.
    """
    fn = get_reward(name)
    d = np.asarray(potentials, dtype=np.float64)
    a = np.asarray(actions, dtype=np.float64)
    if d.ndim != 1 or a.ndim != 2 or len(a) != len(d) - 1:
        raise ValueError(f"episode_rewards needs T+1 potentials and T actions, got shapes {d.shape} and {a.shape}")
    return np.array([fn(d[t - 1], d[t], a[t - 1]) for t in range(1, len(d))])


def get_reward(name: str) -> RewardFn:
    """The reward function called ``name``; a one-line error lists the choices."""
    try:
        return _EVERY_REWARD[name]
    except KeyError:
        raise unknown_name("reward", name, _EVERY_REWARD) from None
