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



def _limits(env) -> list[int]:
    """The step limits of every TimeLimit wrapper around ``env``, outermost first."""
    limits = []
    while hasattr(env, "env"):
        if type(env).__name__ == "TimeLimit":
            limits.append(env._max_episode_steps)
        env = env.env
    return limits


def test_a_presets_curriculum_races_as_train_wires_it(monkeypatch):
    """A curriculum setting (here 64-frame training episodes) reaches the race's training envs as ``train``'s
    wrappers: without them the race would train every candidate on the env's own 300-frame episodes."""
    import mirrorlab.training.loop as loop

    torch.set_num_threads(1)
    made = []
    real = loop.make_envs
    monkeypatch.setattr(loop, "make_envs", lambda *a, **k: made.append(real(*a, **k)) or made[-1])
    race.run_mirrorlab("fast", 3, 2048, 2048, 1, train_episode_frames=64)
    race.run_mirrorlab("fast", 3, 2048, 2048, 1)
    curriculum, plain = made
    assert all(64 in _limits(env) for env in curriculum.envs)
    assert not any(64 in _limits(env) for env in plain.envs)
