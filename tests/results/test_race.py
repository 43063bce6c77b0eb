"""benchmarks/race.py's mirrorlab runner: the taught contender is kickstarted by the reacher's controller."""
import sys

import torch

from mirrorlab.core.paths import REPO

sys.path.insert(0, str(REPO / "benchmarks"))
import race  # noqa: E402


def test_the_taught_contender_is_kickstarted_by_the_reacher_controller_and_acts_on_the_state_alone(monkeypatch):
    """The taught run puts the controller's loss into every update, on the privileged joint angles the rollout
    stores for it, and the plain run none; both are scored every ``every`` frames, and the policy each returns
    reads only the state and the target state (what every contender reads)."""
    import mirrorlab.training.kickstart as kickstart

    torch.set_num_threads(1)
    seen = []
    real = kickstart.TeacherLoss.__call__

    def spy(self, obs, mean, features=None):
        seen.append((type(self.teacher).__name__, tuple(sorted(obs))))
        return real(self, obs, mean, features)

    monkeypatch.setattr(kickstart.TeacherLoss, "__call__", spy)
    for taught in (True, False):
        seen.clear()
        preset, settings = race.MIRRORLAB["mirrorlab-taught" if taught else "mirrorlab-fast"]
        scores, policy = race.run_mirrorlab(preset, 3, 4096, 2048, 2, **settings)
        assert [s[0] for s in scores] == [2048, 4096]
        assert policy.obs_keys == ("state", "target_state")
        if taught:
            assert seen and {name for name, _ in seen} == {"ArmatureTeacher"}
            assert {"joint_state", "target_joints"} <= set(seen[0][1])
        else:
            assert not seen
