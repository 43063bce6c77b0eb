import csv
import shutil
import signal
import subprocess
import sys
import time

import numpy as np
import pytest
import torch

from conftest import ROOT, SMALL, error_line

from mirrorlab.core.checkpoint import load_checkpoint
from mirrorlab.core.errors import MirrorlabError
from mirrorlab.core.paths import DATA
from mirrorlab.learning.loaders import load_policy
from mirrorlab.training.runfolder import read_log
from mirrorlab.training.loop import LOG_COLUMNS, train
from mirrorlab.learning.zero_at_target import ZeroAtTargetPolicy

# test_poses 0: a periodic pose evaluation (40 poses x 300 frames) costs more than the 1024 frames of
# training between tests, and made the kill-and-resume run take ~270 s alone, past its timeout on a busy CI
# machine; the tests that are about pose evaluation turn it on themselves
SMALL_SET = [x for k, v in SMALL.items() for x in ("--set", f"{k}={v}")]


def test_train_writes_log_checkpoints_and_provenance(tmp_path):
    out = train(frames=2048, out=tmp_path / "run", overrides=SMALL, progress=False, command="pytest")
    rows = read_log(out / "log.csv")
    assert [r["frames"] for r in rows] == [512, 1024, 1536, 2048]
    assert list(rows[0]) == LOG_COLUMNS
    assert not np.isnan(rows[1]["test_score"]) and not np.isnan(rows[-1]["test_score"])
    for name in ("last.pt", "best.pt"):
        ckpt = torch.load(out / name, weights_only=True)  # the safe loader reads it
        assert ckpt["command"] == "pytest" and ckpt["git_commit"]
        assert ckpt["env"] == "reacher" and ckpt["approach"] == "modular"
    policy, ckpt = load_policy(out / "best.pt")
    assert policy.obs_keys == ("state", "target_state")


def test_a_short_training_run_raises_the_mean_reward(tmp_path):
    # the tuned preset, 40k frames: the mean episode reward (D_0 - D_300) climbs (measured with
    # one torch thread, seeds 1 and 2: from 0.025 to 0.115 and from 0.034 to 0.129). One thread
    # makes the run bit-for-bit the measured one: other thread counts sum in another order.
    torch.set_num_threads(1)
    # test_poses 0, test_episodes 1: the end-of-run test (40 poses of up to 300 frames) reads nothing this
    # test asserts, and comes after the last update: the weights are the same without it
    out = train(frames=40_960, out=tmp_path / "run", overrides={"vector": "sync", "test_every": 10**9,
                                                                 "test_poses": 0, "test_episodes": 1},
                progress=False, seed=1)
    rows = [r for r in read_log(out / "log.csv") if not np.isnan(r["episode_reward_mean"])]
    first = np.mean([r["episode_reward_mean"] for r in rows[:3]])
    last = np.mean([r["episode_reward_mean"] for r in rows[-3:]])
    assert last > first + 0.05, (first, last)


def test_resume_after_a_kill_continues_the_log(tmp_path):
    out = tmp_path / "run"
    cmd = [sys.executable, "-m", "mirrorlab", "train", "--frames", "16384", "--out", str(out), "--no-progress",
           *SMALL_SET]
    p = subprocess.Popen(cmd, cwd=ROOT, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    deadline = time.time() + 120
    while time.time() < deadline:
        if (out / "log.csv").exists() and len((out / "log.csv").read_text().splitlines()) >= 4:
            break
        time.sleep(0.2)
    p.send_signal(signal.SIGKILL)
    p.wait()
    killed_at = load_checkpoint(out / "last.pt")["frames"]
    assert 0 < killed_at < 16384
    again = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True)
    assert "already holds a run" in error_line(again.stderr) and again.returncode == 2
    done = subprocess.run(cmd + ["--resume"], cwd=ROOT, capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    frames = [r["frames"] for r in read_log(out / "log.csv")]
    assert frames == list(range(512, 16384 + 1, 512))  # every update once, none lost, none twice
    assert load_checkpoint(out / "last.pt")["frames"] == 16384


def test_resume_refuses_a_different_run(tmp_path):
    out = train(frames=512, out=tmp_path / "run", overrides=SMALL, progress=False)
    from mirrorlab.core.errors import MirrorlabError

    with pytest.raises(MirrorlabError, match="is for seed 0, not 5"):
        train(frames=1024, out=out, overrides=SMALL, progress=False, resume=True, seed=5)


def test_init_policy_starts_a_new_run_from_another_runs_weights(tmp_path):
    first = train(frames=1024, out=tmp_path / "a", overrides=SMALL, progress=False)
    start = torch.load(first / "last.pt", weights_only=True)["policy"]
    # lr 0: the new run cannot move the weights, so what it saves is what it started from
    second = train(frames=512, out=tmp_path / "b", reward="absolute", progress=False,
                   overrides={**SMALL, "lr": 0.0, "init_policy": str(first / "last.pt")})
    after = torch.load(second / "last.pt", weights_only=True)
    assert after["ppo"]["init_policy"] == str(first / "last.pt")  # recorded in the checkpoint
    for k, v in start.items():
        if k.startswith("net."):
            assert torch.equal(after["policy"][k], v), k
    fresh = train(frames=512, out=tmp_path / "c", progress=False, overrides={**SMALL, "lr": 0.0})
    assert not torch.equal(torch.load(fresh / "last.pt", weights_only=True)["policy"]["net.mean.weight"],
                           start["net.mean.weight"])


def test_init_policy_of_another_env_is_a_one_line_error(tmp_path):
    from mirrorlab.core.errors import MirrorlabError
    from mirrorlab.core.paths import DATA

    with pytest.raises(MirrorlabError, match="is for env 'humanoid', not 'reacher'"):
        train(frames=512, out=tmp_path / "x", progress=False,
              overrides={**SMALL, "init_policy": str(DATA / "humanoid-velocity" / "best.pt")})


def test_best_by_poses_keeps_the_checkpoint_that_reached_most_test_poses(tmp_path):
    out = train(frames=4096, out=tmp_path / "run", progress=False,
                overrides={**SMALL, "test_every": 512, "test_poses": 3, "best_by": "poses"})
    tests = [r for r in read_log(out / "log.csv") if not np.isnan(r["test_score"])]
    want = max(tests, key=lambda r: (r["test_poses_reached"], r["test_score"]))
    best = torch.load(out / "best.pt", weights_only=True)
    assert best["frames"] == want["frames"]
    assert best["test_poses_reached"] == want["test_poses_reached"]
    assert torch.load(out / "last.pt", weights_only=True)["best_key"] == [want["test_poses_reached"],
                                                                        want["test_score"]]


def test_best_by_is_checked_before_any_work(tmp_path):
    from mirrorlab.core.errors import MirrorlabError

    with pytest.raises(MirrorlabError, match="unknown best_by 'reward'"):
        train(frames=512, out=tmp_path / "x", progress=False, overrides={**SMALL, "best_by": "reward"})
    with pytest.raises(MirrorlabError, match="best_by=poses needs periodic test poses"):
        train(frames=512, out=tmp_path / "y", progress=False, overrides={**SMALL, "best_by": "poses", "test_poses": 0})
    assert not (tmp_path / "x").exists() and not (tmp_path / "y").exists()


def test_the_curricula_are_checked_before_any_work(tmp_path):
    from mirrorlab.core.errors import MirrorlabError

    with pytest.raises(MirrorlabError, match="train_episode_frames -5 must be a positive number"):
        train(frames=512, out=tmp_path / "x", progress=False, overrides={**SMALL, "train_episode_frames": -5})
    with pytest.raises(MirrorlabError, match=r"retry_missed 1.0 must be a probability in \[0, 1\)"):
        train(frames=512, out=tmp_path / "y", progress=False, overrides={**SMALL, "retry_missed": 1.0})
    assert not (tmp_path / "x").exists() and not (tmp_path / "y").exists()


def test_the_curricula_reach_the_training_envs_only(tmp_path, monkeypatch):
    import mirrorlab.training.loop as training

    made, tested = [], []
    real, real_make = training.make_envs, training.mirror_envs.make
    monkeypatch.setattr(training, "make_envs", lambda *a, **kw: made.append(kw) or real(*a, **kw))
    monkeypatch.setattr(training.mirror_envs, "make", lambda *a, **kw: tested.append(kw) or real_make(*a, **kw))
    out = train(frames=1024, out=tmp_path / "run", progress=False,
                overrides={**SMALL, "retry_missed": 0.5, "train_episode_frames": 120})
    wrappers = made[0]["wrappers"]  # the curriculum, innermost first
    assert [(w.func.__name__, w.keywords) for w in wrappers] == [("TimeLimit", {"max_episode_steps": 120}),
                                                                  ("RetryMissed", {"p": 0.5})]
    # the periodic tests (and their pose evaluation) keep the env's 300 frames and no retries
    assert tested and all(kw.get("episode_frames", 300) == 300 and "wrappers" not in kw for kw in tested)
    ckpt = torch.load(out / "best.pt", weights_only=True)
    # the tests and the evaluation rebuild envs from env_kwargs: neither curriculum is in them
    assert "retry_missed" not in ckpt["env_kwargs"] and "episode_frames" not in ckpt["env_kwargs"]
    assert ckpt["ppo"]["retry_missed"] == 0.5 and ckpt["ppo"]["train_episode_frames"] == 120


def test_teacher_settings_are_checked_before_any_work(tmp_path):
    from mirrorlab.core.errors import MirrorlabError

    with pytest.raises(MirrorlabError, match="teacher_coef needs a teacher"):
        train(frames=512, out=tmp_path / "x", progress=False, overrides={**SMALL, "teacher_coef": 1.0})
    with pytest.raises(MirrorlabError, match="a teacher needs a weight"):
        train(frames=512, out=tmp_path / "y", progress=False,
              overrides={**SMALL, "teacher": str(DATA / "reacher-modular" / "last.pt")})
    with pytest.raises(MirrorlabError, match="must read states, not images"):
        train(frames=512, out=tmp_path / "z", progress=False, approach="combined",
              overrides={**SMALL, "teacher": str(DATA / "reacher-combined" / "best.pt"), "teacher_coef": 1.0})
    with pytest.raises(MirrorlabError, match="is for env .humanoid., not .reacher."):  # a teacher of another env
        train(frames=512, out=tmp_path / "w", progress=False, approach="combined",
              overrides={**SMALL, "teacher": str(DATA / "humanoid-velocity" / "best.pt"), "teacher_coef": 1.0})


def test_a_teacher_pulls_the_combined_policy_towards_its_actions(tmp_path, monkeypatch):
    """Kickstarting: the combined network (images only) learns to act like the modular
    teacher (which reads the true target state) on the states the student visits."""
    import mirrorlab.training.loop as training

    made = []
    real = training.make_envs
    monkeypatch.setattr(training, "make_envs", lambda *a, **kw: made.append(kw) or real(*a, **kw))
    # the reward-alone modular policy (Table 7's velocity run): with Table 8's, taught by the reacher's controller,
    # as the teacher, 8 updates of this size did not lower the teacher loss by the 30 % asked below
    teacher = str(DATA / "reacher-velocity" / "best.pt")
    small = {**SMALL, "rollout_steps": 128, "epochs": 8, "test_every": 10**9, "lr": 1e-3,
             "anneal_lr": False}
    out = train(frames=2048, out=tmp_path / "run", approach="combined", progress=False,
                overrides={**small, "teacher": teacher, "teacher_coef": 1.0})
    assert "target_state" in made[0]["obs_keys"]  # the teacher's input, observed in training only
    losses = [r["teacher_loss"] for r in read_log(out / "log.csv")]
    assert len(losses) == 8 and not np.isnan(losses).any()
    assert np.mean(losses[-2:]) < 0.7 * np.mean(losses[:2])
    # the checkpoint is an ordinary combined policy: it acts on images and its state alone
    policy, ckpt = load_policy(out / "last.pt")
    assert policy.obs_keys == ("state", "image", "target_image") and ckpt["ppo"]["teacher"] == teacher


def _humanoid_random_movement(keys: tuple[str, ...], frames: int) -> dict[str, torch.Tensor]:
    """The humanoid's observations ``keys`` over ``frames`` frames of uniform random actions (seed 0), as a batch."""
    from mirrorlab.envs import make
    from mirrorlab.learning.ppo import obs_to_tensors

    env, rng, batch = make("humanoid", obs_keys=keys), np.random.default_rng(0), []
    obs, _ = env.reset(seed=0)
    for _ in range(frames):
        batch.append(obs)
        obs, *_ = env.step(rng.uniform(-1, 1, 6))
    env.close()
    return obs_to_tensors({k: np.stack([o[k] for o in batch]) for k in keys}, keys, "cpu")


def test_the_reacher_s_computed_torque_teacher_inverts_one_frame_of_its_physics():
    """teacher=computed-torque on the reacher (ArmatureTeacher): given the joint angles a frame of random
    actions led to as the target, it returns the action that was taken (the armature's exact solution)."""
    from mirrorlab.envs import make
    from mirrorlab.training.kickstart import COMPUTED_TORQUE, ArmatureTeacher, load_teacher

    teacher = load_teacher(COMPUTED_TORQUE, "reacher")
    assert isinstance(teacher, ArmatureTeacher)
    env, rng = make("reacher", obs_keys=("state", "joint_state")), np.random.default_rng(4)
    obs, _ = env.reset(seed=4)
    before, after, taken = [], [], []
    for _ in range(60):
        action = rng.uniform(-0.9, 0.9, 2)
        new, *_ = env.step(action)
        before.append(obs["joint_state"]), after.append(new["joint_state"][:2]), taken.append(action)
        obs = new
    env.close()
    x = {"joint_state": torch.as_tensor(np.stack(before)), "target_joints": torch.as_tensor(np.stack(after))}
    mean, value = teacher(x)
    np.testing.assert_allclose(mean.numpy(), np.stack(taken), atol=2e-3)
    assert torch.equal(value, torch.zeros(60, dtype=value.dtype))


def test_pepper_s_computed_torque_teacher_closes_the_whole_gap_in_one_frame():
    """teacher=computed-torque on Pepper (ProportionalTeacher): the gain-1 action (g - q) / (5 % of each joint's
    range), clipped; from a pose to a target within a frame's step the env puts the joints on the target."""
    from mirrorlab.envs import get_agent, make
    from mirrorlab.training.kickstart import COMPUTED_TORQUE, ProportionalTeacher, load_teacher

    teacher = load_teacher(COMPUTED_TORQUE, "pepper")
    assert isinstance(teacher, ProportionalTeacher)
    spec = get_agent("pepper")
    step = 0.05 * (spec.ranges[:, 1] - spec.ranges[:, 0])
    env = make("pepper", obs_keys=("state", "joint_state"))
    obs, _ = env.reset(seed=2)
    q = obs["joint_state"][:12].astype(np.float64)
    g = np.clip(q + np.random.default_rng(2).uniform(-0.02, 0.02, 12), spec.ranges[:, 0], spec.ranges[:, 1])
    x = {"joint_state": torch.as_tensor(obs["joint_state"])[None], "target_joints": torch.as_tensor(g)[None]}
    mean, value = teacher(x)
    np.testing.assert_allclose(mean[0].numpy(), np.clip((g - q) / step, -1, 1), rtol=0, atol=1e-6)
    assert value.shape == (1,)
    far = {**x, "target_joints": torch.as_tensor(spec.ranges[:, 1])[None]}
    assert teacher(far)[0].abs().max() <= 1.0  # clipped as the actuator clips an action


def test_a_joint_space_teacher_teaches_a_key_point_student(tmp_path, monkeypatch):
    """Learning by cheating: a humanoid teacher trained on joint angles (train --features
    joint_angles) kickstarts the key-point policy through the privileged keys. After 4096 frames
    the taught student acts more like the teacher, on states neither has trained on, than the same
    run without the teacher (the teacher trained 2048 frames here, one torch thread: MSE 0.008 against
    0.22); the student's checkpoint is the thesis's plain modular network."""
    import mirrorlab.training.loop as training
    from mirrorlab.core.errors import MirrorlabError

    torch.set_num_threads(1)
    # a joint-space teacher of its own: any fixed policy on joint angles teaches, and a trained one acts unlike a
    # fresh student's initialisation
    teacher_path = str(train(env="humanoid", frames=2048, out=tmp_path / "teacher", progress=False,
                             features="joint_angles", overrides={**SMALL, "test_every": 10**9, "lr": 1e-3,
                                                                 "anneal_lr": False}) / "last.pt")
    made = []
    real = training.make_envs
    monkeypatch.setattr(training, "make_envs", lambda *a, **kw: made.append(kw) or real(*a, **kw))
    assert load_checkpoint(teacher_path)["env_kwargs"]["features"] == "joint_angles"
    # states from random movement, with the privileged keys the teacher reads
    x = _humanoid_random_movement(("state", "target_state", "joint_state", "target_joints"), 300)
    teacher = training.load_teacher(teacher_path, "humanoid")
    with torch.no_grad():
        wanted = teacher(x)[0]
    assert wanted.abs().max() <= 1.0  # the teacher's actions as the env executes them
    small = {**SMALL, "rollout_steps": 128, "epochs": 8, "test_every": 10**9, "lr": 1e-3,
             "anneal_lr": False}
    distance = {}
    for name, extra in (("taught", {"teacher": teacher_path, "teacher_coef": 10.0}), ("alone", {})):
        out = train(env="humanoid", frames=4096, out=tmp_path / name, progress=False, overrides={**small, **extra})
        policy, ckpt = load_policy(out / "last.pt")
        with torch.no_grad():
            distance[name] = ((policy(x)[0] - wanted) ** 2).mean().item()
    assert {"joint_state", "target_joints"} <= set(made[0]["obs_keys"])  # the teacher's input, in training only
    assert not {"joint_state", "target_joints"} & set(made[1]["obs_keys"])
    assert distance["taught"] < 0.8 * distance["alone"], distance
    losses = [r["teacher_loss"] for r in read_log(tmp_path / "taught" / "log.csv")]
    assert len(losses) == 16 and np.isfinite(losses).all()
    policy, ckpt = load_policy(tmp_path / "taught" / "last.pt")
    assert policy.obs_keys == ("state", "target_state") and "features" not in ckpt["env_kwargs"]
    # a key-point teacher cannot teach a joint-angle student
    with pytest.raises(MirrorlabError, match="acts on key_points and this run on joint_angles"):
        train(env="humanoid", frames=512, out=tmp_path / "x", progress=False, features="joint_angles",
              overrides={**SMALL, "teacher": str(DATA / "humanoid-velocity" / "best.pt"), "teacher_coef": 1.0})


def test_zero_at_target_lets_a_short_pepper_run_reach_poses_the_plain_one_does_not(tmp_path):
    # 16k frames of run 2 (velocity reward, random targets), seed 1, one thread, then 20
    # validation poses. Measured: with zero_at_target 9 of 20 reached (median final potential
    # 0.07 rad); without, 0 of 20 (2.48 rad): the plain network has not yet learned where zero is
    from mirrorlab.evaluation.still import evaluate_poses

    torch.set_num_threads(1)
    outcome = {}
    for zero in (False, True):
        out = train(env="pepper", frames=16_384, out=tmp_path / str(zero), seed=1, reward="velocity",
                    targets="visited", overrides={"vector": "sync", "test_every": 10**9, "zero_at_target": zero,
                                                     "test_poses": 0, "test_episodes": 1},
                    progress=False)
        policy, ckpt = load_policy(out / "last.pt")
        assert isinstance(policy, ZeroAtTargetPolicy) is zero  # the setting travels in the checkpoint
        outcome[zero] = evaluate_poses(policy, "pepper", ckpt["env_kwargs"], poses=20, seed=10001)
    assert outcome[True].reached >= 5 and outcome[False].reached <= 1, {z: r.reached for z, r in outcome.items()}
    assert outcome[True].summary()["median_final_potential"] < 0.2 < outcome[False].summary()["median_final_potential"]


def test_the_computed_torque_teacher_is_the_ceilings_controller_on_the_privileged_keys(tmp_path, capsys):
    """teacher=computed-torque: the torso's controller (mirrorlab.control.ceiling.torque_action, no target speed) on
    each frame's joint_state and target_joints, in the env's action units; from the joint angles of a frame to
    a target a little away it pushes towards the target; an agent without a controller is refused in one line."""
    from mirrorlab.control.ceiling import torque_action
    from mirrorlab.core.errors import MirrorlabError
    from mirrorlab.training.kickstart import COMPUTED_TORQUE, load_teacher

    x = _humanoid_random_movement(("joint_state", "target_joints"), 40)
    teacher = load_teacher(COMPUTED_TORQUE, "humanoid")
    mean, value = teacher(x)
    assert mean.shape == (40, 6) and torch.equal(value, torch.zeros(40)) and mean.abs().max() <= 1.0
    s, g = x["joint_state"][7].double().numpy(), x["target_joints"][7].double().numpy()
    np.testing.assert_allclose(mean[7].numpy(), torque_action(teacher.world, s[:6], s[6:], g), rtol=0, atol=1e-6)
    # at rest, a target 0.05 rad up on every joint: the teacher's torque beyond what holds the pose points there
    hold = torque_action(teacher.world, s[:6], np.zeros(6), s[:6])
    push = torque_action(teacher.world, s[:6], np.zeros(6), s[:6] + 0.05)
    assert (push > hold).all()
    with pytest.raises(MirrorlabError, match="or Pepper's controller, not walker's"):
        load_teacher(COMPUTED_TORQUE, "walker")
    from mirrorlab.__main__ import main

    # on the command line, a teacher file that is not there names the choice
    assert main(["train", "--env", "humanoid", "--frames", "512", "--set", "teacher=no/such.pt", "--out",
                 str(tmp_path / "x")]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "computed-torque" in err and not (tmp_path / "x").exists()


def test_the_dance_bodys_teacher_is_its_own_bodys_controller():
    """teacher=computed-torque on the dance's torso (body=dance, 64 N m) asks the torques of the same
    acceleration in that body's action units: a quarter of the thesis's action wherever neither is clipped
    (the same model and damping, four times the torque per unit action)."""
    from mirrorlab.training.kickstart import COMPUTED_TORQUE, load_teacher

    x = _humanoid_random_movement(("joint_state", "target_joints"), 40)
    x["joint_state"][:, 6:] = 0.0  # at rest,
    x["target_joints"] = x["joint_state"][:, :6] + 0.002  # 2 mrad from the target: most actions unclipped
    thesis, dance = load_teacher(COMPUTED_TORQUE, "humanoid")(x)[0], load_teacher(COMPUTED_TORQUE, "humanoid",
                                                                                    body="dance")(x)[0]
    free = thesis.abs() < 0.99
    assert free.float().mean() > 0.5 and thesis[free].abs().max() > 0.01
    torch.testing.assert_close(dance[free], thesis[free] / 4, rtol=1e-4, atol=1e-6)
    x["target_joints"] = x["joint_state"][:, :6] + 0.05  # further: the thesis's motors clip, the dance's less
    clipped = [(t(x)[0].abs() > 0.999).float().mean() for t in (load_teacher(COMPUTED_TORQUE, "humanoid"),
                                                                 load_teacher(COMPUTED_TORQUE, "humanoid", body="dance"))]
    assert clipped[0] > clipped[1]


def test_a_led_controller_teacher_anticipates_the_dance_on_the_privileged_joint_velocity(tmp_path):
    """teacher_lead=1: the controller aims along the target's joint velocity (the env's privileged
    target_joint_velocity, rad per frame), the anticipating ceiling of mirrorlab.control.ceiling.computed_torque.
    Run as a policy on dance_b at 1x (the dance's torso, whole-clip path) it is under half of one frame behind,
    where the same controller aiming at the target shown is no better than one frame behind. A lead for a
    checkpoint teacher is refused before any work."""
    from mirrorlab.dance.perform import follow
    from mirrorlab.training.kickstart import COMPUTED_TORQUE, load_teacher

    class Acting:  # the teacher's action means as a deterministic policy
        def __init__(self, teacher):
            self.teacher, self.obs_keys = teacher, teacher.obs_keys

        def act(self, obs, deterministic=True):
            return self.teacher(obs)[0]

    ckpt = {"env": "humanoid", "env_kwargs": {"reward": "velocity-distance", "targets": "visited", "body": "dance"}}
    wrist = {}
    for lead in (0.0, 1.0):
        teacher = load_teacher(COMPUTED_TORQUE, "humanoid", body="dance", lead=lead)
        assert ("target_joint_velocity" in teacher.obs_keys) == bool(lead)
        r = follow(Acting(teacher), ckpt, "dance_b", 1.0, cycles=1, path="whole-clip")
        wrist[lead] = r["wrist_error_mm"] / r["one_frame_behind"]["wrist_error_mm"]
    assert wrist[1.0] < 0.5 and wrist[0.0] > 0.9, wrist
    with pytest.raises(MirrorlabError, match="teacher_lead leads a controller teacher"):
        train(frames=512, out=tmp_path / "x", progress=False,
              overrides={**SMALL, "teacher": str(DATA / "reacher-modular" / "last.pt"), "teacher_coef": 1.0,
                         "teacher_lead": 1.0})


def test_a_shipped_checkpoint_cannot_resume_and_says_so(tmp_path):
    """A slim checkpoint (data/'s, without the optimiser's state) in a run folder: --resume is a one-line error,
    not a KeyError deep in the optimiser."""
    out = tmp_path / "run"
    out.mkdir()
    shutil.copyfile(ROOT / "data/reacher-modular/last.pt", out / "last.pt")
    with pytest.raises(MirrorlabError, match="is a shipped checkpoint, without the optimiser's"):
        train(frames=2048, out=out, resume=True, overrides=SMALL, progress=False, command="pytest")
