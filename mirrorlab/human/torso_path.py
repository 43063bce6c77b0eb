"""The humanoid torso's target path over a whole clip: continuous, within the body's speed, out of its own way.

Chosen frame by frame (:func:`mirrorlab.human.torso_retarget.retarget_humanoid`), the torso's targets jump
where the clip passes a pitch or roll limit: the arm's two solutions, (p, r) and (p + pi, pi - r), swap, and a
jump moves the target wrist by up to a third of a metre in one frame while the human's moves by millimetres.
Some frames put an arm into the torso or the other arm. :func:`torso_path` chooses the path for the whole
clip at once, as Pepper's is (:mod:`mirrorlab.human.path_smoothing`):

1. each frame offers the 4 pairings of the two arms' two solutions, clamped to the limits; one pairing per
   frame is chosen for the clip (Viterbi), weighing the elbow and wrist distances to the human's and any
   contact against the change from frame to frame;
2. the chosen path is moved as one (Gauss-Newton): the distances, plus :data:`TORSO_PATH_CONTINUITY` times
   every squared step, plus :data:`TORSO_OVERSPEED` times every squared radian a step goes beyond what the body
   moves in a frame, plus :data:`CONTACT_WEIGHT` times every squared metre a pair of the body's parts comes
   nearer than :data:`CONTACT_MARGIN`;
3. last, no step is left beyond the body's reach in a frame (:func:`limit_steps`).

The path measures the body's parts by :func:`part_distances`: the model file's collision shapes (boxes,
cylinders, spheres) as capsules and spheres, in numpy, for every frame at once. :class:`TorsoContacts` measures
the same pairs on the model itself by pybullet: the judge that the tests and the reports use.
Units: radians, metres; the joints in the torso's order (right pitch, roll, elbow, then left).
"""
from __future__ import annotations

import numpy as np

from mirrorlab.envs.world import PybulletWorld
from mirrorlab.human.arms import GEOMETRY, humanoid_fk
from mirrorlab.human.path_smoothing import choose_branches, forward_jacobian, smooth_path
from mirrorlab.human.torso_retarget import TORSO_CONTINUITY, _torso_pointing

TORSO_PATH_CONTINUITY = TORSO_CONTINUITY
"""m^2 per rad^2: what a change of the torso's angles from one frame to the next costs, against the squared
elbow and wrist distances (m^2): the frame-by-frame choice's weight, so both choose alike where nothing binds"""
TORSO_OVERSPEED = 10.0
"""m^2 per rad^2: what each squared radian of a step beyond the body's reach in a frame costs (0.01 rad over
costs as much as 32 mm of distance): a turn forced by a limit is spread over the frames it takes"""
CONTACT_MARGIN = 0.02
"""m: how near two of the body's parts may come before it costs, by :func:`part_distances` (pybullet's
distances between the same shapes come out up to 1.5 cm shorter than the capsules' near the torso's box)"""
CONTACT_WEIGHT = 100.0
"""what each squared metre nearer than :data:`CONTACT_MARGIN` costs, against the squared distances: 1 cm into
the margin costs as much as 10 cm of distance"""
PATH_STEPS = 30
"""Gauss-Newton steps of :func:`torso_path`'s second step"""

SIDES = ("right", "left")  # the torso's joint order: right arm (columns 0-2), then left (3-5)
ARM_LINKS = {"right": ("right_upper_arm", "right_forearm", "right_hand"),
             "left": ("left_upper_arm", "left_forearm", "left_hand")}


# the collision shapes of mirrorlab/envs/assets/humanoid.urdf (m): the torso's box and the head's sphere; each
# upper arm's cylinder from 0.07 to 0.26 m below the shoulder (radius 0.04), each forearm's from 0.02 to 0.23 m
# below the elbow (0.035), each hand's sphere at the wrist (0.045)
TORSO_BOX = (np.array([0.0, 0.0, -0.26]), np.array([0.09, 0.11, 0.2]))
HEAD = (np.array([0.0, 0.0, 0.18]), 0.09)
UPPER_ARM = (0.07 / 0.28, 0.26 / 0.28, 0.04)  # from, to (fractions of the shoulder-to-elbow segment), radius
FOREARM = (0.02 / 0.25, 0.23 / 0.25, 0.035)
HAND = 0.045
SAMPLES = 17
"""points along each arm segment where :func:`part_distances` measures it (1.2 cm apart on an upper arm)"""


def _segment_points(a: np.ndarray, b: np.ndarray, start: float, end: float, samples: int = SAMPLES) -> np.ndarray:
    """(T, samples, 3): points from ``a + start (b - a)`` to ``a + end (b - a)``, ``a``, ``b`` (T, 3)."""
    u = np.linspace(start, end, samples)
    return a[:, None, :] + u[None, :, None] * (b - a)[:, None, :]


def _to_box(points: np.ndarray) -> np.ndarray:
    """(...,) the signed distance (m) from ``points`` (..., 3) to the torso's box (negative inside)."""
    centre, half = TORSO_BOX
    d = np.abs(points - centre) - half
    return np.sqrt(np.sum(np.maximum(d, 0.0) ** 2, -1)) + np.minimum(d.max(-1), 0.0)


def part_distances(q: np.ndarray) -> np.ndarray:
    """(T, 17) the least distance (m) between each pair of the torso's parts that may touch, at poses ``q``
    (T, 6), negative where they overlap; the pairs in :class:`TorsoContacts`'s order: for each arm (right,
    left) its upper arm, forearm and hand against the torso and head, and its hand against its upper arm; then
    each right part against each left part (upper arm, forearm, hand, the left's in the inner order)."""
    parts = {}
    for s, side in enumerate(SIDES):
        shoulder = np.broadcast_to(np.asarray(GEOMETRY["humanoid"][side].shoulder, dtype=np.float64), (len(q), 3))
        elbow, wrist = humanoid_fk(q[:, 3 * s:3 * s + 3], side)
        parts[side] = [(_segment_points(shoulder, elbow, *UPPER_ARM[:2]), UPPER_ARM[2]),
                       (_segment_points(elbow, wrist, *FOREARM[:2]), FOREARM[2]), (wrist[:, None, :], HAND)]
    out = []
    for side in SIDES:
        for points, radius in parts[side]:
            head = np.sqrt(np.sum((points - HEAD[0]) ** 2, -1)) - HEAD[1]
            out.append(np.minimum(_to_box(points), head).min(1) - radius)
        (upper, r_upper), (hand, r_hand) = parts[side][0], parts[side][2]
        out.append(np.sqrt(np.sum((hand - upper) ** 2, -1)).min(1) - r_upper - r_hand)
    for right, r_right in parts["right"]:
        for left, r_left in parts["left"]:
            # every other point: the arms' segments are 2.4 cm apart at most, and meet less often than the torso
            gap = np.sqrt(np.sum((right[:, ::2, None, :] - left[:, None, ::2, :]) ** 2, -1))
            out.append(gap.min((1, 2)) - r_right - r_left)
    return np.stack(out, 1)


class TorsoContacts:
    """The torso's model (``agent``: its :class:`~mirrorlab.envs.body.AgentSpec`) in a pybullet world of its own,
    for the distances between the parts that may touch: each arm's upper arm, forearm and hand against the
    torso (with the head), its hand against its own upper arm, and every part of one arm against every part of
    the other. Parts joined by a joint (upper arm and forearm, forearm and hand) are not a contact.
    Use as a context (``with TorsoContacts(spec) as contacts:``), or call :meth:`close`."""

    def __init__(self, agent):
        self.world = PybulletWorld(agent)
        c, body = self.world.c, self.world.body
        index = {c.getJointInfo(body, i)[12].decode(): i for i in range(c.getNumJoints(body))}
        pairs = []
        for side in SIDES:
            upper, forearm, hand = (index[n] for n in ARM_LINKS[side])
            pairs += [(-1, upper), (-1, forearm), (-1, hand), (upper, hand)]
        pairs += [(a, b) for a in (index[n] for n in ARM_LINKS["right"]) for b in (index[n] for n in ARM_LINKS["left"])]
        self.pairs = tuple(pairs)
        self._slot = {frozenset(p): k for k, p in enumerate(self.pairs)}

    def distances(self, q: np.ndarray, reach: float = 0.05) -> np.ndarray:
        """(N, P) the least distance (m) between each pair of :attr:`pairs` at each pose of ``q`` (N, 6),
        negative where they overlap, and ``reach`` where it is at least that."""
        c, body = self.world.c, self.world.body
        out = np.full((len(q), len(self.pairs)), float(reach))
        for n, pose in enumerate(np.asarray(q, dtype=np.float64)):
            self.world.set_pose(pose)
            for p in c.getClosestPoints(body, body, reach):
                k = self._slot.get(frozenset((p[3], p[4])))
                if k is not None and p[8] < out[n, k]:
                    out[n, k] = p[8]
        return out

    def depth(self, q: np.ndarray) -> np.ndarray:
        """(N,) how deep (m) the body's parts overlap at each pose of ``q`` (N, 6): 0 where none touch."""
        return np.maximum(-self.distances(q).min(1), 0.0)

    def close(self) -> None:
        self.world.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


def limit_steps(q: np.ndarray, max_step: np.ndarray, low: np.ndarray, high: np.ndarray) -> np.ndarray:
    """``q`` (T, m) with no step beyond ``max_step`` (m,) rad: each frame moved towards the frame before it as
    far as needed, within the limits (both ends inside them keep every step inside ``max_step``)."""
    out = np.asarray(q, dtype=np.float64).clip(low, high)
    for t in range(1, len(out)):
        out[t] = np.clip(out[t], out[t - 1] - max_step, out[t - 1] + max_step).clip(low, high)
    return out


def torso_path(directions: dict, elbow: dict, ranges: np.ndarray, max_step: np.ndarray, steps: int = PATH_STEPS,
               continuity: float = TORSO_PATH_CONTINUITY, overspeed: float = TORSO_OVERSPEED) -> tuple[np.ndarray, np.ndarray]:
    """The torso's (T, 6) target angles for a whole clip: raw (the chosen solutions before clamping: the
    clip's demand) and the path (within the limits, continuous, out of the body's way), radians.

    ``directions``: side -> (upper, forearm), the human's unit directions (T, 3) each in the agents' frame;
    ``elbow``: side -> the human's elbow angles (T,); ``ranges``: (6, 2) limits; ``max_step``: (6,) the most a
    joint moves in one frame (rad: its free speed times the frame). The steps are in the module's docstring.
    ``continuity`` and ``overspeed`` (m^2/rad^2) weigh the steps against the distances; both 0 with an infinite
    ``max_step`` gives each frame's nearest pose on its own, out of the body's way (the likeness's bound).
    """
    low, high = ranges[:, 0], ranges[:, 1]
    want, raws = [], []
    for s, side in enumerate(SIDES):
        upper, forearm = directions[side]
        g = GEOMETRY["humanoid"][side]
        want_elbow = np.asarray(g.shoulder) + g.upper * upper
        want += [want_elbow, want_elbow + g.forearm * forearm]
        sign = 1.0 if side == "left" else -1.0
        raws.append([np.concatenate([pr, elbow[side][:, None]], 1)
                     for pr in _torso_pointing(np.zeros(len(upper)), upper, sign)])
    want = np.stack(want, 1)  # (T, 4, 3): right elbow, right wrist, left elbow, left wrist

    def offsets(q: np.ndarray) -> np.ndarray:
        """(N, 12): the elbows' and wrists' offsets from the human's (m)."""
        parts = [np.concatenate(humanoid_fk(q[:, 3 * s:3 * s + 3], side), 1) for s, side in enumerate(SIDES)]
        return np.concatenate(parts, 1) - want.reshape(-1, 12)

    def nearness(q: np.ndarray) -> np.ndarray:
        """(N, P): how far each pair of the body's parts is inside the margin, weighted (m)."""
        return np.sqrt(CONTACT_WEIGHT) * np.maximum(CONTACT_MARGIN - part_distances(q), 0.0)

    def residuals(q: np.ndarray) -> np.ndarray:
        return np.concatenate([offsets(q), nearness(q)], 1)

    def jacobian(q: np.ndarray, r: np.ndarray) -> np.ndarray:
        """The residuals' forward differences; the contacts' only on the frames within a centimetre of the
        margin (elsewhere a pair stays outside it under any small change: its derivative is 0)."""
        jac = np.zeros((len(q), r.shape[1], q.shape[1]))
        jac[:, :12] = forward_jacobian(offsets, q, r[:, :12])
        near = np.flatnonzero((part_distances(q) < CONTACT_MARGIN + 0.01).any(1))
        if len(near):
            jac[near, 12:] = forward_jacobian(nearness, q[near], r[near, 12:])
        return jac

    n = len(want)
    pairings = [(a, b) for a in range(2) for b in range(2)]
    raw = np.stack([np.concatenate([raws[0][a], raws[1][b]], 1) for a, b in pairings], 1)  # (T, 4, 6)
    offered = raw.clip(low, high)
    cost = np.stack([np.sum(residuals(offered[:, k]) ** 2, 1) for k in range(len(pairings))], 1)
    chosen = choose_branches(cost, offered, continuity)
    frames = np.arange(n)
    q = smooth_path(offered[frames, chosen], np.ones(n, dtype=bool), residuals, low, high, continuity,
                    overspeed, max_step, steps, jacobian)
    return raw[frames, chosen], limit_steps(q, max_step, low, high)
