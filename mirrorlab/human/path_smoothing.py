"""A target path chosen over a whole clip: the branch of each frame, then the frames moved together.

A body's pose at a frame has a few exact solutions (a shoulder's two roots, a joint at either limit); chosen
frame by frame, the path jumps where the clip crosses a limit. Both bodies' retargeting
(:mod:`mirrorlab.human.pepper_retarget`, :mod:`mirrorlab.human.torso_path`) choose in two steps:

1. :func:`choose_branches` (Viterbi): one candidate per frame for the whole clip, the least sum of the
   candidates' own costs plus ``continuity`` times the squared change from frame to frame;
2. :func:`smooth_path` (projected Gauss-Newton, one block-tridiagonal solve a step): the chosen path's frames
   moved within the limits to lower their residuals (the body's distances to the human's, and whatever else the
   body's residuals hold) plus ``continuity`` times every squared step and ``overspeed`` times every squared
   radian a step goes beyond ``max_step``.

Units: radians, and the residuals' (metres for distances, so the costs are m^2).
"""
from __future__ import annotations

from typing import Callable

import numpy as np

Residuals = Callable[[np.ndarray], np.ndarray]
"""(N, m) joint angles -> (N, R) residuals, each frame on its own"""


def forward_jacobian(residuals: Residuals, q: np.ndarray, r: np.ndarray, h: float = 1e-7) -> np.ndarray:
    """(N, R, m): d residual / d angle by forward differences of step ``h`` rad (``r`` the residuals at ``q``)."""
    jac = np.empty((len(q), r.shape[1], q.shape[1]))
    for j in range(q.shape[1]):
        dq = q.copy()
        dq[:, j] += h
        jac[:, :, j] = (residuals(dq) - r) / h
    return jac


def path_cost(q, r, loose, continuity, overspeed, max_step) -> float:
    """The cost :func:`smooth_path` lowers, ``r`` the residuals at ``q`` (counted on the ``loose`` frames)."""
    step = np.diff(q, axis=0)
    over = np.maximum(np.abs(step) - max_step, 0.0)
    return float(np.sum(r[loose] ** 2) + continuity * np.sum(step ** 2) + overspeed * np.sum(over ** 2))


def block_tridiagonal_solve(diag: np.ndarray, off: np.ndarray, rhs: np.ndarray) -> np.ndarray:
    """x (n, m) with ``diag_t x_t + off_t-1 * x_t-1 + off_t * x_t+1 = rhs_t``: ``diag`` (n, m, m) blocks,
    ``off`` (n - 1, m) the diagonal blocks coupling neighbours (symmetric), by cyclic reduction (each level
    eliminates the odd frames in one batch: about log2(n) levels of batched m x m inverses)."""
    n, m = rhs.shape
    lower = np.zeros((n, m, m))
    upper = np.zeros((n, m, m))
    idx = np.arange(m)
    lower[1:, idx, idx] = off
    upper[:-1, idx, idx] = off
    return _cyclic_reduction(lower, diag.copy(), upper, rhs.copy())


def _cyclic_reduction(a: np.ndarray, b: np.ndarray, c: np.ndarray, d: np.ndarray) -> np.ndarray:
    """x with a_t x_t-1 + b_t x_t + c_t x_t+1 = d_t (blocks (n, m, m), a_0 = c_n-1 = 0)."""
    n = len(b)
    if n == 1:
        return np.linalg.solve(b[0], d[0])[None]
    even, odd = np.arange(0, n, 2), np.arange(1, n, 2)
    inv_odd = np.linalg.inv(b[odd])
    has_left, has_right = even > 0, even + 1 < n
    left = np.clip(even - 1, 1, None) // 2  # the odd neighbours' places in ``odd``
    right = np.clip(even + 1, 1, n - 1) // 2
    alpha = np.where(has_left[:, None, None], a[even] @ inv_odd[left], 0.0)  # a_e b_e-1^-1
    gamma = np.where(has_right[:, None, None], c[even] @ inv_odd[np.minimum(right, len(odd) - 1)], 0.0)
    ol, orr = odd[left], odd[np.minimum(right, len(odd) - 1)]
    b2 = b[even] - alpha @ c[ol] - gamma @ a[orr]
    a2 = -alpha @ a[ol]
    c2 = -gamma @ c[orr]
    d2 = d[even] - np.einsum("nij,nj->ni", alpha, d[ol]) - np.einsum("nij,nj->ni", gamma, d[orr])
    x = np.empty_like(d)
    x[even] = _cyclic_reduction(a2, b2, c2, d2)
    x_left = x[odd - 1]
    x_right = np.where((odd + 1 < n)[:, None], x[np.minimum(odd + 1, n - 1)], 0.0)
    rest = d[odd] - np.einsum("nij,nj->ni", a[odd], x_left) - np.einsum("nij,nj->ni", c[odd], x_right)
    x[odd] = np.einsum("nij,nj->ni", inv_odd, rest)
    return x


def smooth_path(q: np.ndarray, loose: np.ndarray, residuals: Residuals, low: np.ndarray, high: np.ndarray,
                continuity: float, overspeed: float, max_step: np.ndarray, steps: int,
                jacobian: Callable[[np.ndarray, np.ndarray], np.ndarray] | None = None) -> np.ndarray:
    """``q`` (T, m) with its ``loose`` frames (T,) bool moved within the limits ``low``, ``high`` (m,) to lower

        sum over loose t of |residuals(q)_t|^2
        + sum over t of continuity |q_t - q_t-1|^2 + overspeed |(|q_t - q_t-1| - max_step)+|^2

    (the other frames held where they are): projected Gauss-Newton, each step one block-tridiagonal solve
    (m x m blocks, frame t coupled to t - 1 and t + 1 by diagonal blocks), the step halved until the cost falls;
    at most ``steps`` steps. ``jacobian(q, r)`` (N, R, m), if given, replaces :func:`forward_jacobian` of
    ``residuals``."""
    q = q.copy()
    n, m = q.shape
    if not loose.any():
        return q
    r = residuals(q)
    cost = path_cost(q, r, loose, continuity, overspeed, max_step)
    damping = 1e-6
    eye = np.eye(m)
    for _ in range(steps):
        jac = forward_jacobian(residuals, q, r) if jacobian is None else jacobian(q, r)
        jac[~loose] = 0.0
        g = np.einsum("nij,ni->nj", jac, r)
        step = np.diff(q, axis=0)
        over = np.maximum(np.abs(step) - max_step, 0.0)
        g_step = continuity * step + overspeed * over * np.sign(step)
        w = continuity + overspeed * (over > 0)  # (T - 1, m): each step's Gauss-Newton weight
        g[1:] += g_step
        g[:-1] -= g_step
        held = ((q <= low + 1e-12) & (g > 0)) | ((q >= high - 1e-12) & (g < 0)) | ~loose[:, None]
        moves = ~held
        diag = np.zeros((n, m))
        diag[1:] += w
        diag[:-1] += w
        h = np.einsum("nij,nik->njk", jac, jac) + (diag + damping)[:, :, None] * eye
        h = np.where(moves[:, :, None] & moves[:, None, :], h, 0.0)
        h[held] += eye[np.nonzero(held)[1]]  # a held angle's row and column: its step is 0
        rhs = np.where(moves, -g, 0.0)
        off = np.where(moves[:-1] & moves[1:], -w, 0.0)  # (T - 1, m): the block coupling frames t and t + 1
        x = block_tridiagonal_solve(h, off, rhs)
        x = np.where(moves, x, 0.0)
        x *= min(1.0, 0.5 / max(float(np.abs(x).max()), 1e-300))
        for scale in (1.0, 0.5, 0.25, 0.125):
            new = (q + scale * x).clip(low, high)
            rn = residuals(new)
            cn = path_cost(new, rn, loose, continuity, overspeed, max_step)
            if cn < cost:
                break
        else:
            damping *= 10.0
            if damping > 1.0:
                break
            continue
        done = cost - cn < 1e-9 * cost
        q, r, cost = new, rn, cn
        damping = max(damping / 3.0, 1e-9)
        if done:
            break
    return q


def choose_branches(cost: np.ndarray, q: np.ndarray, continuity: float) -> np.ndarray:
    """The candidate (T,) int of each frame minimising the sum over frames of ``cost`` (T, K) (inf: not offered)
    plus ``continuity`` times the squared change of ``q`` (T, K, m) from frame to frame (Viterbi; a tie keeps
    the lower candidate)."""
    n, k = cost.shape
    total = cost[0].copy()
    back = np.zeros((n, k), dtype=int)
    for t in range(1, n):
        via = total[None, :] + continuity * np.sum((q[t][:, None, :] - q[t - 1][None, :, :]) ** 2, -1)
        back[t] = np.argmin(via, 1)
        total = cost[t] + via[np.arange(k), back[t]]
    chosen = np.empty(n, dtype=int)
    chosen[-1] = int(np.argmin(total))
    for t in range(n - 1, 0, -1):
        chosen[t - 1] = back[t, chosen[t]]
    return chosen
