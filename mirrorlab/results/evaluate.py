"""One checkpoint evaluated, as the ``evaluate`` command reports it: :func:`evaluate_checkpoint`.

The pose protocol (:func:`mirrorlab.evaluation.still.evaluate_poses`) or, with ``moving``, the tracking
metrics on sequences of connected poses (:func:`mirrorlab.evaluation.tracking.evaluate_moving`); either one
can also write the potential of every frame (``trace``, CSV) and its plot (``plot``).
"""
from __future__ import annotations

from mirrorlab.evaluation.lead import Lead
from mirrorlab.evaluation.still import evaluate_poses
from mirrorlab.evaluation.tracking import evaluate_moving
from mirrorlab.learning.loaders import load_policy
from mirrorlab.results.plots import potential_plot, tracking_plot
from mirrorlab.training.kickstart import env_features


def evaluate_checkpoint(checkpoint: str, poses: int = 100, seed: int = 1, threshold: float = 0.1, hold: int = 50,
                        max_frames: int = 300, potential: str = "euclidean", pose_set: str = "test",
                        targets: str = "ground-truth", understanding=None, stochastic: bool = False,
                        moving: int | None = None, sequences: int | None = None, sequence_set: str | None = None,
                        lead: float | None = None, trace=None, plot=None, progress: bool = True) -> dict:
    """The summary of ``checkpoint`` (the policy's path, its env, approach and trained frames, then the
    evaluation's own summary): ``poses`` target poses of ``pose_set``, or with ``moving`` (frames per target
    pose) the first ``sequences`` sequences of ``sequence_set``, a tracking policy's target led ``lead``
    frames along its velocity (:class:`mirrorlab.evaluation.lead.Lead`). ``trace`` (CSV) and ``plot`` (an
    image) are written when given. The flags are checked before, by the command line."""
    policy, ckpt = load_policy(checkpoint)
    head = {"checkpoint": checkpoint, "env": ckpt["env"], "approach": ckpt["approach"],
            "trained_frames": ckpt["frames"]}
    if moving is not None:
        return {**head, **_evaluate_moving(policy, ckpt, moving, sequences, sequence_set, seed, threshold,
                                           potential, targets, stochastic, understanding, lead, trace, plot,
                                           progress)}
    result = evaluate_poses(policy, ckpt["env"], ckpt["env_kwargs"], poses=poses, seed=seed, threshold=threshold,
                            hold=hold, max_frames=max_frames, potential=potential, pose_set=pose_set,
                            targets=targets, deterministic=not stochastic, progress=progress,
                            understanding=understanding)
    summary = {**head, **result.summary()}
    if trace:
        result.save_trace(trace)
    if plot:
        potential_plot(result, plot, title=f"{ckpt['env']} {ckpt['approach']}: potential per pose")
    return summary


def _evaluate_moving(policy, ckpt: dict, moving: int, sequences, sequence_set, seed, threshold, potential,
                     targets, stochastic, understanding, lead, trace, plot, progress) -> dict:
    """``evaluate --moving N``: the tracking metrics (and the trace, the plot) of ``policy``."""
    if lead is not None:
        policy = Lead(policy, lead)
    result = evaluate_moving(policy, ckpt["env"], ckpt["env_kwargs"], moving=moving, sequences=sequences,
                             sequence_set=sequence_set, seed=seed, threshold=threshold, potential=potential,
                             targets=targets, deterministic=not stochastic, understanding=understanding,
                             progress=progress)
    if trace:
        result.save_trace(trace)
    if plot:
        unit = "rad" if env_features(ckpt["env"], ckpt["env_kwargs"]) == "joint_angles" else "m"
        tracking_plot(result, plot, title=f"{ckpt['env']} {ckpt['approach']}: a new target every {moving} frames",
                      unit=unit)
    return {**result.summary(), **({"lead_frames": lead} if lead is not None else {})}
