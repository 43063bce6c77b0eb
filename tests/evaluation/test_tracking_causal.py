"""A tracker acts on the present and past targets only: its action at frame t does not depend on targets after t.

Two runs of the same shipped tracker from the same start, on two target sequences that agree up to frame T0 and
part there: the bodies must move identically through frame T0 - 1, and part at T0, where the targets do (so the
test would notice a tracker that ignored its target as well as one that read ahead)."""
import numpy as np
import pytest

from mirrorlab.core.paths import DATA
from mirrorlab.envs import get_agent
from mirrorlab.envs.sequences import SequenceSet, sequence_pool
from mirrorlab.evaluation.lead import Lead
from mirrorlab.evaluation.tracking import evaluate_moving
from mirrorlab.learning.loaders import load_policy

T0 = 40
"""the frame where the two target sequences part"""
FRAMES = 80


def _runs(policy, env: str, tmp_path) -> tuple[np.ndarray, np.ndarray]:
    """The joint angles (FRAMES, n) after each frame on sequence A and on A's first T0 poses then B's."""
    pool = sequence_pool(get_agent(env), "test")
    a, b = pool.q[0, :FRAMES], pool.q[1, :FRAMES]
    parted = np.concatenate([a[:T0], b[T0:]])  # A until T0, then a jump onto B
    qs = []
    for i, q in enumerate((a, parted)):
        path = tmp_path / f"{env}-{i}.npz"
        SequenceSet(env, q[None].astype(np.float32), {}).save(path)
        qs.append(evaluate_moving(policy, env, {}, moving=1, sequences=1, sequence_set=path, seed=1).q[0])
    return qs[0], qs[1]


@pytest.mark.parametrize("run, lead", [("reacher-tracking", None), ("humanoid-tracking", None), ("pepper-tracking", None),
                                       ("humanoid-tracking", 1.0)])
def test_a_trackers_action_at_frame_t_reads_no_target_after_t(run, lead, tmp_path):
    policy, ckpt = load_policy(DATA / run / "last.pt")
    if lead is not None:
        policy = Lead(policy, lead)
    first, second = _runs(policy, ckpt["env"], tmp_path)
    np.testing.assert_array_equal(first[:T0], second[:T0])
    assert np.abs(first[T0] - second[T0]).max() > 1e-6
