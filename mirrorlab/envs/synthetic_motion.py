"""Synthetic motion: smooth random joint paths at a dance's speed, for trackers to practise on.

The agent's own random movement (:mod:`mirrorlab.envs.sequences`) moves as fast as random torques move the
thesis's body. A human dance is faster: dance_a swings the torso's upper arm at 5.3 rad/s on average (95th
percentile 9.5), where random movement of the thesis's torso stays under its free speed of 4 rad/s. A tracker
meant to follow a dance must practise at a dance's speeds, yet never on a clip (docs/dance.md). So each joint of
a synthetic sequence follows

    q(t) = mid + half * sin(theta(t)),     theta(t) = theta_0 + sum of omega(s) dt over the frames s <= t,

inside its range by construction (``mid`` and ``half`` its range's middle and half-width, shrunk by
:data:`MARGIN` so a limit is approached, not pressed). The phase speed ``omega`` is held ``hold`` frames at a value
drawn uniformly in +-[0.25, 1.75] times ``omega_0`` and eased into the next with a first-order filter of time
constant :data:`EASE` frames, so speeds change smoothly and reverse now and then, as an arm's do. ``omega_0`` is set
so that the mean joint speed, ``(2 / pi) * half * mean |omega|``, is ``speed`` (rad/s; within a few per cent,
a test checks it).

Units: radians, rad/s; one frame is the agent's (0.0165 s for the torso). Deterministic by seed: sequence i of a
set seeded ``seed`` draws from ``numpy.random.default_rng((seed, i))``.
"""
from __future__ import annotations

import math

import numpy as np

from mirrorlab.core.errors import MirrorlabError
from mirrorlab.envs.body import AgentSpec

DANCE_SPEED = 5.3
"""rad/s: the mean joint speed of a synthetic sequence by default, dance_a's mean upper-arm speed at 1x"""
HOLD = 20
"""frames each drawn phase speed is held (0.33 s on the torso: a dance's beat is 0.4-0.6 s)"""
EASE = 5.0
"""frames: the time constant with which the phase speed eases from one drawn value to the next"""
MARGIN = 0.05
"""the fraction of a joint's range kept clear at either end"""
EASED_SPEED = 0.84
"""the mean |omega| over ``omega_0`` once eased (measured over the humanoid's, Pepper's and the reacher's
synthetic pools: 0.84 on each), which sets ``omega_0`` for the mean speed asked"""


def synthetic_sequence(agent: AgentSpec, frames: int, seed, speed: float = DANCE_SPEED, hold: int = HOLD) -> np.ndarray:
    """One synthetic sequence: (frames, n_joints) joint angles in radians (float64), moving at a mean joint speed
    of about ``speed`` rad/s (see the module docstring). Deterministic by ``seed``."""
    if not speed > 0 or frames < 1 or hold < 1:
        raise MirrorlabError(f"synthetic motion: speed {speed} rad/s, {frames} frames, hold {hold}: give a speed "
                             f"above 0 and at least 1 frame and 1 frame of hold")
    rng = np.random.default_rng(seed)
    ranges = np.asarray(agent.ranges, dtype=np.float64)
    mid, half = ranges.mean(1), (1.0 - MARGIN) * (ranges[:, 1] - ranges[:, 0]) / 2
    dt = agent.physics.timestep * agent.physics.frame_skip
    # E|cos theta| is 2 / pi; the draws' |u| has mean 1, and the easing through each reversal leaves
    # EASED_SPEED of it
    omega_0 = speed / ((2.0 / math.pi) * half * EASED_SPEED)  # (n,) rad/s of phase
    n = agent.n_joints
    theta = rng.uniform(-math.pi, math.pi, n)
    omega = np.zeros(n)
    ease = 1.0 - math.exp(-1.0 / EASE)
    out = np.empty((frames, n))
    for t in range(frames):
        if t % hold == 0:
            wanted = rng.choice([-1.0, 1.0], n) * rng.uniform(0.25, 1.75, n) * omega_0
        omega += ease * (wanted - omega)
        theta = theta + omega * dt
        out[t] = mid + half * np.sin(theta)
    return out

