"""The humanoid torso's arms retargeted from the human's: the formulas, and the path chosen frame by frame.

An arm has 4 degrees of freedom that show (the two directions); the upper
arm's twist is invisible once the elbow is straight. The humanoid torso has 3
(no upper-arm twist), so it matches the elbow and bends its own elbow by the
human's angle, and its wrist can land off the human's: compare bodies by
elbow and wrist positions (:mod:`mirrorlab.dance.measures`), not angles.

Where a limit is hit, a frame's own best pose can lie on another branch of the
solution than its neighbour's (a shoulder root), and the targets would jump
between frames: :func:`retarget_humanoid` weighs a change from frame to frame
(:data:`TORSO_CONTINUITY`) against the elbow and wrist distances. Pepper's
counterpart is :mod:`mirrorlab.human.pepper_retarget`; both are used through
:func:`mirrorlab.human.motion.retarget`.
"""
from __future__ import annotations

import math

import numpy as np

from mirrorlab.human.arms import GEOMETRY, _wrap, humanoid_fk, rot_y

TORSO_CONTINUITY = 0.002
"""m^2 per rad^2: what a change of the torso's shoulder angles from the previous frame costs in
:func:`retarget_humanoid`, against the squared elbow and wrist distances (m^2): a 1 rad jump is
taken only where it brings them about 45 mm nearer"""


def _torso_pointing(gamma: np.ndarray, target: np.ndarray, sign: float) -> list[np.ndarray]:
    """The two (pitch, roll) (T, 2) that turn the torso arm's vector ``(sin gamma, 0, -cos gamma)`` (its own
    frame: gamma forward of hanging) onto the unit ``target`` (T, 3); ``sign`` +1 left, -1 right.

    The arm's frame is ``Ry(-p) Rx(sign r)``: with ``th = sign r``, ``Rx(th)`` gives
    ``(sin g, sin th cos g, -cos th cos g)``, so ``th = asin(t_y / cos g)`` or ``pi - asin(...)``, and ``Ry(-p)``
    turns its (x, z) part by ``p``: ``p = atan2(t_z, t_x) - atan2(-cos th cos g, sin g)``.
    """
    cg, sg = np.cos(gamma), np.sin(gamma)
    a = np.arcsin((target[:, 1] / np.maximum(cg, 1e-12)).clip(-1.0, 1.0))
    out = []
    for th in (a, np.pi - a):
        pitch = _wrap(np.arctan2(target[:, 2], target[:, 0]) - np.arctan2(-np.cos(th) * cg, sg))
        out.append(np.stack([pitch, sign * _wrap(th)], 1))
    return out


def retarget_humanoid(upper: np.ndarray, forearm: np.ndarray, elbow: np.ndarray, side: str,
                      ranges: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The humanoid torso's (pitch, roll, elbow) for one arm: raw (T, 3) and clamped (T, 3), radians.

    ``upper``, ``forearm``: the human's unit directions (T, 3) in the agents'
    frame; ``elbow``: the human's elbow angles (T,); ``ranges``: (3, 2) limits.

    The torso's elbow takes the human's angle, and its shoulder points the
    upper arm along ``d``. Its upper arm points along
    ``(sin p cos r, s sin r, -cos p cos r)`` (``s`` = +1 left, -1 right), so
    ``r = asin(s d_y)`` and ``p = atan2(d_x, -d_z)``; ``(p + pi, pi - r)``
    points it the same way with the elbow's hinge flipped. A third candidate
    keeps the previous frame's pitch and takes the roll nearest ``d``: near
    ``|r| = pi/2`` (the arm along the pitch axis) the pitch is undefined and
    the roots' pitches swing by up to pi between frames, while hardly moving
    the arm. Frame by frame, of the candidates clamped to the limits, the one
    with the least cost is taken: the squared elbow and wrist distances to the
    human's (at the agent's lengths, m^2) plus :data:`TORSO_CONTINUITY` times
    the squared change of (pitch, roll) from the previous frame; a tie keeps
    the earlier candidate.

    The torso's arm has no twist: where the human's elbow is bent, the
    forearm's plane is fixed by (p, r), and the wrist can land off the
    human's (docs/experiments.md gives the numbers, and those of pointing the
    shoulder-to-wrist vector instead, which :func:`_torso_pointing` also solves).
    """
    sign = 1.0 if side == "left" else -1.0
    g = GEOMETRY["humanoid"][side]
    want_elbow = np.asarray(g.shoulder) + g.upper * upper
    want_wrist = want_elbow + g.forearm * forearm
    roots = [np.concatenate([pr, elbow[:, None]], 1) for pr in _torso_pointing(np.zeros(len(elbow)), upper, sign)]
    raw_out, out = np.empty((len(elbow), 3)), np.empty((len(elbow), 3))
    previous = None
    for t in range(len(elbow)):
        candidates = [root[t] for root in roots]
        if previous is not None:
            # keep the pitch, roll as near d as it allows: near |r| = pi/2 the pitch hardly moves the
            # arm, and the two roots' pitches swing by up to pi from one frame to the next
            p = previous[0]
            v = rot_y(np.array([-p]))[0].T @ upper[t]  # d in the pitched frame = Rx(sign r) (0, 0, -1)
            candidates.append(np.array([p, sign * math.atan2(v[1], -v[2]), elbow[t]]))
        best = None
        for raw in candidates:
            q = raw.clip(ranges[:, 0], ranges[:, 1])
            e, w = humanoid_fk(q[None], side)
            cost = float(np.sum((e[0] - want_elbow[t]) ** 2) + np.sum((w[0] - want_wrist[t]) ** 2))
            if previous is not None:
                cost += TORSO_CONTINUITY * float(np.sum(_wrap(q[:2] - previous[:2]) ** 2))
            if best is None or cost < best[0] - 1e-15:  # a tie keeps the earlier candidate
                best = (cost, raw, q)
        _, raw_out[t], out[t] = best
        previous = out[t]
    return raw_out, out

