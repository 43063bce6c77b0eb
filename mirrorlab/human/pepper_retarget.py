"""Pepper's arm retargeting: the joint angles that point Pepper's arms along a human's, continuous in time.

:func:`retarget_pepper` is the formula :func:`mirrorlab.human.motion.retarget` uses for Pepper. Each frame has a few
analytic solutions (two shoulder roots, an ElbowYaw clamped to either limit); where no limit is hit one of them
is exact. Where a limit bites, a frame's own best pose can lie on another branch than its neighbour's, and
choosing frame by frame makes the targets jump by up to 4.17 rad (ElbowYaw from one limit to the other). So the
branches are chosen for the whole clip at once (:func:`~mirrorlab.human.path_smoothing.choose_branches`, Viterbi), weighing the elbow and wrist
distances against the change between frames, and each clamped stretch is then moved as one (:func:`~mirrorlab.human.path_smoothing.smooth_path`,
Gauss-Newton on a block-tridiagonal system), a step beyond a joint's max speed costing extra.
Units: radians, metres; the arm's frame is the torso's (x forward, y left, z up).
"""
from __future__ import annotations

import math

import numpy as np

from mirrorlab.human.arms import GEOMETRY, PEPPER_ELBOW_OFFSET, PEPPER_ELBOW_TILT, _wrap, pepper_fk, rot_y, rot_z
from mirrorlab.human.path_smoothing import choose_branches, forward_jacobian, smooth_path

PEPPER_CONTINUITY = 0.002
"""m^2 per rad^2: what a change of Pepper's arm angles from one frame to the next costs in :func:`retarget_pepper`,
against the squared elbow and wrist distances (m^2), the torso's
:data:`mirrorlab.human.torso_retarget.TORSO_CONTINUITY`. It picks, among the analytic solutions, the branch a
frame takes (a switch of 1 rad is taken where it brings the body about 45 mm nearer), and settles the flat
directions of a clamped pose (near a straight elbow the yaw hardly moves the wrist)"""
PEPPER_OVERSPEED = 0.1
"""m^2 per rad^2: what each radian of a frame's step beyond the joint's max speed costs, squared, in
:func:`retarget_pepper`'s clamped stretches (0.1 rad over costs as much as 32 mm of distance): where a limit
forces the arm round (ElbowYaw from one limit to the other, ShoulderPitch from one root to the other), the
turn is spread over the frames it takes at full speed instead of one 4 rad step"""
PEPPER_REFINE_STEPS = 20
"""Gauss-Newton iterations of :func:`retarget_pepper`'s clamped stretches (each a block-tridiagonal solve)"""


def _pepper_residuals(q: np.ndarray, side: str, want_elbow: np.ndarray, want_wrist: np.ndarray) -> np.ndarray:
    """(N, 6): Pepper's elbow and wrist at ``q`` (N, 4) minus the wanted ones (N, 3 each), metres."""
    elbow, wrist = pepper_fk(q, side)
    return np.concatenate([elbow - want_elbow, wrist - want_wrist], 1)


def _pepper_jacobian(q: np.ndarray, side: str, want_elbow, want_wrist, r: np.ndarray) -> np.ndarray:
    """(N, 6, 4): d residual / d angle by forward differences (``r`` the residuals at ``q``)."""
    return forward_jacobian(lambda x: _pepper_residuals(x, side, want_elbow, want_wrist), q, r)


def _pepper_candidates(upper: np.ndarray, forearm: np.ndarray, side: str, ranges: np.ndarray,
                       rest_yaw: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Every frame's analytic solutions: raw (T, 4, 4) and clamped (T, 4, 4) angles of 4 candidates, and
    which are offered (T, 4) bool. Candidates 2k and 2k + 1 are shoulder root k (k = 0: ``asin``, 1:
    ``pi - asin``) with its elbow solved on the clamped shoulder: the ElbowYaw clamped to the nearer limit,
    and, offered only where the yaw is outside its limits, the farther one (past +-pi the wanted yaw wraps,
    and the nearer limit flips from one end of the range to the other). The formulas: :func:`retarget_pepper`."""
    sign = 1.0 if side == "left" else -1.0
    o = np.array([PEPPER_ELBOW_OFFSET[0], sign * PEPPER_ELBOW_OFFSET[1], PEPPER_ELBOW_OFFSET[2]])
    o = o / np.linalg.norm(o)
    alpha, cos_beta, sin_beta = math.atan2(o[1], o[0]), math.hypot(o[0], o[1]), o[2]
    a = np.arcsin((upper[:, 1] / cos_beta).clip(-1.0, 1.0))
    low, high = ranges[:, 0], ranges[:, 1]
    raws, clamped, offered = [], [], []
    for r_plus_alpha in (a, np.pi - a):
        roll = _wrap(r_plus_alpha - alpha)
        pitch = _wrap(np.arctan2(-upper[:, 2], upper[:, 0]) - np.arctan2(-sin_beta, cos_beta * np.cos(r_plus_alpha)))
        shoulder = np.stack([pitch, roll], 1).clip(low[:2], high[:2])
        b = rot_y(shoulder[:, 0]) @ rot_z(shoulder[:, 1])
        g = np.einsum("ij,tkj,tk->ti", rot_y(PEPPER_ELBOW_TILT), b, forearm)  # Ry(tilt) B^T f
        elbow_roll = sign * -np.arccos(g[:, 0].clip(-1.0, 1.0))  # left negative, right positive
        yaw = np.arctan2(-sign * g[:, 2], -sign * g[:, 1])
        undefined = np.hypot(g[:, 1], g[:, 2]) < 1e-6
        previous = rest_yaw
        for t in np.flatnonzero(undefined):  # hold the yaw through frames where it is undefined
            yaw[t] = previous if t == 0 else yaw[t - 1]
        raw = np.stack([pitch, roll, yaw, elbow_roll], 1)
        near = raw.clip(low, high)
        far = near.copy()
        far[:, 2] = np.where(yaw > high[2], low[2], high[2])
        raws += [raw, raw]
        clamped += [near, far]
        offered += [np.ones(len(raw), dtype=bool), (yaw < low[2]) | (yaw > high[2])]
    return np.stack(raws, 1), np.stack(clamped, 1), np.stack(offered, 1)


def _refine_poses(q: np.ndarray, side: str, want_elbow: np.ndarray, want_wrist: np.ndarray, low: np.ndarray,
                  high: np.ndarray, steps: int = 8) -> tuple[np.ndarray, np.ndarray]:
    """Each pose of ``q`` (N, 4) moved within the limits to bring its elbow and wrist nearer the wanted ones
    (projected Gauss-Newton, each row on its own): the refined poses and their squared distances (N,), m^2.
    A row already on its targets (under 1e-18 m^2) is left as it is."""
    q = q.copy()
    r = _pepper_residuals(q, side, want_elbow, want_wrist)
    cost = np.sum(r * r, 1)
    for _ in range(steps):
        moving = cost > 1e-18
        if not moving.any():
            break
        jac = _pepper_jacobian(q, side, want_elbow, want_wrist, r)
        g = np.einsum("nij,ni->nj", jac, r)
        held = ((q <= low + 1e-12) & (g > 0)) | ((q >= high - 1e-12) & (g < 0))  # pushed against a limit
        jac = np.where(held[:, None, :], 0.0, jac)
        g = np.where(held, 0.0, g)
        step = -np.linalg.solve(np.einsum("nij,nik->njk", jac, jac) + 1e-9 * np.eye(4), g[..., None])[..., 0]
        step *= np.minimum(1.0, 0.5 / np.maximum(np.abs(step).max(1, keepdims=True), 1e-300))
        best_q, best_r, best_cost = q, r, cost
        for scale in (1.0, 0.5, 0.25):  # the first of these that lowers a row's distance is taken
            new = (q + scale * step).clip(low, high)
            rn = _pepper_residuals(new, side, want_elbow, want_wrist)
            cn = np.sum(rn * rn, 1)
            take = moving & (cn < best_cost) & (best_cost == cost)
            best_q = np.where(take[:, None], new, best_q)
            best_r = np.where(take[:, None], rn, best_r)
            best_cost = np.where(take, cn, best_cost)
        q, r, cost = best_q, best_r, best_cost
    return q, cost


def retarget_pepper(upper: np.ndarray, forearm: np.ndarray, side: str, ranges: np.ndarray, rest_yaw: float,
                    max_step: np.ndarray | None = None, continuity: float | None = None,
                    overspeed: float | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Pepper's (ShoulderPitch, ShoulderRoll, ElbowYaw, ElbowRoll) for one arm: raw and clamped (T, 4), radians.

    ``upper``, ``forearm``: the human's unit directions (T, 3) in the agents'
    frame; ``ranges``: (4, 2) limits; ``rest_yaw``: the ElbowYaw held before
    the first frame whose yaw is defined; ``max_step``: (4,) the most each
    joint moves in one frame at its max speed (rad; None: no bound);
    ``continuity``, ``overspeed``: the weights (m^2/rad^2; None:
    :data:`PEPPER_CONTINUITY`, :data:`PEPPER_OVERSPEED`; both 0 gives each
    frame's own best pose).

    Shoulder: the bicep's frame is ``B = Ry(p) Rz(r)``, and the elbow sits at
    ``o`` = (0.1812, +-0.015, 0.00013) in it, ``alpha = atan2(o_y, o_x)``
    (+-4.7 deg) to the side of its x axis and ``beta = asin(o_z / |o|)`` above
    it. ``B o`` is along ``d`` when ``r = asin(d_y / cos beta) - alpha`` and
    ``p = atan2(-d_z, d_x) - atan2(-sin beta, cos beta cos(r + alpha))``
    (a hanging arm, d = (0, 0, -1), gives p = pi/2). ``pi - asin(...)`` is the
    other root for r (with p a half turn on).

    Elbow: the forearm's frame is ``B Ry(-tilt) Rx(yaw) Rz(roll)``
    (tilt 0.157079 rad, the elbow frame's pitch in the model file), and the
    wrist lies along its x, so ``g = Ry(tilt) B^T f = (cos roll, sin roll cos
    yaw, sin roll sin yaw)``. The left ElbowRoll is negative:
    ``roll = -acos(g_x)``, ``yaw = atan2(-g_z, -g_y)``; the right positive:
    ``roll = acos(g_x)``, ``yaw = atan2(g_z, g_y)``, solved on the clamped
    shoulder's frame. Where the forearm lies along the elbow frame's x
    (|sin roll| < 1e-6) the yaw is undefined and the previous frame's is held.

    Continuity in time: solved frame by frame, the pose jumps where the limits
    bite. The shoulder's two roots swap (2.2-2.5 rad of ShoulderPitch), and a
    wanted yaw past +-pi, clamped to +-2.086, flips from one limit to the
    other (4.17 rad) each time it crosses back and forth. So each frame offers
    4 candidates (:func:`_pepper_candidates`: both roots, the yaw at the
    nearer and, where it is out of range, the farther limit), each scored by
    its squared elbow and wrist distances to the human's (m^2, the human's
    directions at Pepper's lengths, after :func:`_refine_poses` moves it as
    near as the limits allow), and one branch per frame is chosen for the
    whole clip at once: the least sum of those distances plus ``continuity``
    times the squared change of the angles from frame to frame
    (:func:`~mirrorlab.human.path_smoothing.choose_branches`). Where that branch is inside the limits, the
    pose is its exact solution. The frames where it is clamped are then moved
    together (:func:`~mirrorlab.human.path_smoothing.smooth_path`), the exact frames holding them at
    their ends, to lower their squared distances plus ``continuity`` times
    every squared step and ``overspeed`` times every squared radian a step
    goes beyond ``max_step``: a clamped pose points the arm as well as the
    limits allow, and a turn forced by a limit goes at no more than full
    speed where the frames around it allow. Raw: the chosen branch's angles
    before clamping (the clip's demand); the returned angles equal it on
    exactly the frames where no limit is hit.
    """
    continuity = PEPPER_CONTINUITY if continuity is None else continuity
    overspeed = PEPPER_OVERSPEED if overspeed is None else overspeed
    max_step = np.full(4, np.inf) if max_step is None else np.asarray(max_step, dtype=np.float64)
    low, high = ranges[:, 0], ranges[:, 1]
    g = GEOMETRY["pepper"][side]
    want_elbow = np.asarray(g.shoulder) + g.upper * upper
    want_wrist = want_elbow + g.forearm * forearm
    raws, poses, offered = _pepper_candidates(upper, forearm, side, ranges, rest_yaw)
    n, k = offered.shape
    _, cost = _refine_poses(poses.reshape(-1, 4), side, np.repeat(want_elbow, k, 0), np.repeat(want_wrist, k, 0),
                            low, high)
    chosen = choose_branches(np.where(offered, cost.reshape(n, k), np.inf), poses, continuity)
    raw, q = raws[np.arange(n), chosen], poses[np.arange(n), chosen]
    clamped = np.any(raw != q, 1)
    q = smooth_path(q, clamped, lambda x: _pepper_residuals(x, side, want_elbow, want_wrist), low, high, continuity,
                    overspeed, max_step, PEPPER_REFINE_STEPS)
    return raw, q
