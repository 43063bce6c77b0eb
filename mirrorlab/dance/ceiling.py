"""What a body allows on a clip, without learning: the body's own controllers scored by the dance's measures.

The controllers (:mod:`mirrorlab.control.ceiling`) know their body and the clip; here they are scored
as the dance scores a policy (:func:`mirrorlab.dance.perform.score` from frame
:data:`mirrorlab.dance.perform.DANCE_SKIP` on, against the same one-frame-behind baseline), so a goal that
even they miss asks more of the body, or of the targets, than of the policy (docs/dance.md).

- :func:`torso_ceiling`: the humanoid torso under computed torque on a clip.
- :func:`torso_tracking_ceiling`: the same controller on the random-movement sequences of Table 10, scored
  as Table 10 scores a policy.

Pepper's ceiling is :class:`mirrorlab.control.ceiling.CommandFollower` run by
:func:`mirrorlab.dance.perform.follow` (under :func:`mirrorlab.control.ceiling.faster_pepper` for a faster
command).
"""
from __future__ import annotations

import numpy as np

from mirrorlab.control.ceiling import computed_torque
from mirrorlab.dance import perform as dance
from mirrorlab.envs import get_agent
from mirrorlab.envs.humanoid_body import humanoid_body
from mirrorlab.envs.sequences import sequence_pool
from mirrorlab.evaluation import tracking


def torso_ceiling(clip: str, speed: float = 1.0, cycles: int = 2, time_constant: float = 1.0, body: str = "thesis",
                  path: str = "frame-by-frame") -> dict:
    """The humanoid torso (``body``: "thesis" or "dance", :func:`mirrorlab.envs.humanoid_body.humanoid_body`)
    following ``clip`` at ``speed`` under :func:`~mirrorlab.control.ceiling.computed_torque`, reading what a
    tracking policy reads (the target now and the ones before), from the clip's first pose at rest (a ceiling,
    not a policy's result); the targets retargeted by ``path`` (:data:`mirrorlab.human.motion.PATHS`) for that
    body. The dance's measures.

    Returns :func:`mirrorlab.dance.perform.score`'s measures (the one-frame-behind baseline's among them, on the
    same path) and what the path asks: the mean and 95th percentile of its joints' speed (rad/s) and the
    fraction of frames where one driven joint is asked past the body's free speed (never, on a whole-clip path).
    """
    spec = humanoid_body(body)
    frame = spec.physics.timestep * spec.physics.frame_skip
    _, r = dance.clip_sequence(clip, spec, speed, cycles, path=path)
    g = r.q.astype(np.float32).astype(np.float64)  # what the env shows: a sequence file holds float32
    q_out = computed_torque(g, time_constant, agent=spec)
    asked = np.abs(np.diff(g[:, r.driven], axis=0)) / frame
    return {"clip": clip, "speed": speed, "cycles": cycles, "body": body, "path": path,
            "time_constant_frames": time_constant, **dance.score(r, q_out, g),
            "clip_joint_speed": {"mean": round(float(asked.mean()), 2), "p95": round(float(np.percentile(asked, 95)), 2),
                                 # a path at the limit is at it to float32's rounding (what the env shows)
                                 "beyond_free_speed": round(float((asked > spec.actuator.free_speed * (1 + 1e-5)).any(1).mean()), 4),
                                 "free_speed": spec.actuator.free_speed}}


def torso_tracking_ceiling(sequences: int = 100, sequence_set="test", time_constant: float = 1.0,
                           threshold: float = 0.1) -> dict:
    """What the torso's body allows on moving targets: :func:`~mirrorlab.control.ceiling.computed_torque`
    along each of the first ``sequences`` random-movement sequences of ``sequence_set`` (a pool name or a file) at n = 1, reading
    only what a tracking policy reads (the target now and its last change, ``knows_next=False``), from
    each sequence's first pose at rest. Scored as Table 10 scores a policy (:mod:`mirrorlab.evaluation.tracking`:
    the pose features' distance, after the first frames): the fraction of frames under ``threshold``, the
    mean potential (m) and the lag (frames)."""
    spec = get_agent("humanoid")
    pool = sequence_pool(spec, sequence_set)
    agent, target = [], []
    for s in range(min(sequences, len(pool))):
        g = pool.q[s].astype(np.float64)
        q = computed_torque(g, time_constant)
        agent.append(dance.features("humanoid", q, dance.body_key_points("humanoid", q)))
        target.append(dance.features("humanoid", g, dance.body_key_points("humanoid", g)))
    agent, target = np.array(agent), np.array(target)
    potential = tracking.distance(agent, target)
    return {"sequences": len(agent), "time_constant_frames": time_constant,
            "fraction_under_threshold": round(tracking.fraction_under(potential, threshold), 4),
            "mean_potential": round(tracking.mean_potential(potential), 4),
            "lag_frames": tracking.lag(agent, target)}
