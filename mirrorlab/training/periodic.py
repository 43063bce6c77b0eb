"""The periodic tracking test of a training run on moving targets (the log's ``test_tracking_*`` columns).

A quick size of the moving-target protocol (:func:`mirrorlab.evaluation.tracking.evaluate_moving`), run
beside the periodic pose test; logged only, never chosen on.
"""
from __future__ import annotations

from mirrorlab.evaluation.tracking import evaluate_moving

TEST_MOVING = 1
"""the rate of the periodic tracking test: a new pose every frame, the hardest"""
TEST_SEQUENCES = 4
"""sequences of the periodic tracking test (the first of the test pool: 1,200 frames, about 2 s)"""


def tracking_test(policy, env: str, env_kwargs: dict) -> dict:
    """The periodic tracking test of a run trained on moving targets: the first
    :data:`TEST_SEQUENCES` sequences of the test pool at n = :data:`TEST_MOVING`, exact;
    the log's ``test_tracking_under`` (fraction of frames under 0.1) and
    ``test_tracking_lag`` (frames). Logged only: best.pt is picked on still poses."""
    s = evaluate_moving(policy, env, env_kwargs, moving=TEST_MOVING, sequences=TEST_SEQUENCES, seed=0).summary()
    return {"test_tracking_under": s["fraction_under_threshold"], "test_tracking_lag": s["lag_frames"]}
