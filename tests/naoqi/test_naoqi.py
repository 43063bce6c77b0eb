"""Pepper over NAOqi: serve-pepper's services, the naoqi backend against it, and its faults.

Every server here listens on a free loopback port (port 0: the server picks
one and prints it). The in-process server runs in lockstep (time moves when
the client waits), so the comparisons with the pybullet backend do not depend
on the machine's load; the fault tests start ``serve-pepper`` as a process in
real time, to kill, suspend and restart it.
"""
import re
import signal
import subprocess
import sys
import time

import cv2
import numpy as np
import pytest
import torch

from conftest import ROOT, error_line, run_cli

import mirrorlab  # noqa: F401  (registers the envs)
from mirrorlab.envs import make
from mirrorlab.envs.pepper import HURRAY, JOINTS, STAND_INIT
from mirrorlab.core.errors import MirrorlabError
from mirrorlab.naoqi import import_qi
from mirrorlab.naoqi.backend import NaoqiError
from mirrorlab.naoqi.server import PepperServer
from mirrorlab.learning.ppo import obs_to_tensors
from mirrorlab.learning.loaders import load_policy

qi = import_qi()
POLICY = ROOT / "data" / "pepper-random" / "best.pt"
STATE_ONLY = ("state", "target_state")


@pytest.fixture
def cli():
    """drive talks to a served robot in another process: it runs as a user starts it, in a process of its own"""
    return run_cli


@pytest.fixture(scope="module")
def lockstep():
    with PepperServer("tcp://127.0.0.1:0", lockstep=True) as server:
        yield server


@pytest.fixture(scope="module")
def motion(lockstep):
    session = qi.Session()
    session.connect(lockstep.url)
    yield session.service("ALMotion"), session.service("ALRobotPosture"), session.service("ALVideoDevice")
    session.close()


def _serve(url="tcp://127.0.0.1:0"):
    """``serve-pepper`` as a process in real time; (process, its URL) once it listens."""
    p = subprocess.Popen([sys.executable, "-m", "mirrorlab", "serve-pepper", "--listen", url], cwd=ROOT,
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    line = p.stdout.readline()  # the announcement, once it listens
    found = re.search(r"tcp://127\.0\.0\.1:\d+", line)
    if not found:
        p.kill()
        raise AssertionError(f"serve-pepper did not start: {line!r} {p.stderr.read()}")
    return p, found.group(0)


def _stop(p):
    if p.poll() is None:
        p.send_signal(signal.SIGCONT)
        p.kill()
    p.wait(timeout=10)


def _trajectory(policy, frames, seed=7, **backend):
    """Joint angles (frames + 1, 12) of the policy's deterministic episode, from the env's state."""
    env = make("pepper", obs_keys=policy.obs_keys, episode_frames=frames, **backend)
    try:
        obs, _ = env.reset(seed=seed)
        qs = [obs["state"][:12].astype(np.float64)]
        for _ in range(frames):
            with torch.no_grad():
                a = policy.act(obs_to_tensors({k: v[None] for k, v in obs.items()}, policy.obs_keys, "cpu"), True)
            obs, _, _, _, info = env.step(a.numpy()[0])
            qs.append(obs["state"][:12].astype(np.float64))
        return np.array(qs), info["potential"]
    finally:
        env.close()


# ---------------------------------------------------------------- the backend against serve-pepper

def test_reset_and_steps_move_the_served_robot(lockstep):
    env = make("pepper", obs_keys=STATE_ONLY, targets="hurray", backend="naoqi", url=lockstep.url)
    try:
        obs, info = env.reset(seed=0)
        assert obs["state"].shape == (24,) and obs["state"].dtype == np.float32
        np.testing.assert_allclose(obs["state"][:12], STAND_INIT, atol=1e-6)  # goToPosture("StandInit")
        np.testing.assert_allclose(obs["state"][12:], 0.0, atol=1e-4)
        np.testing.assert_allclose(obs["target_state"], HURRAY, atol=1e-6)
        action = np.zeros(12, np.float32)
        action[0] = -1.0  # LShoulderPitch up, at most 10 % of 7.34 rad/s for 0.05 s a frame
        for _ in range(3):
            obs, reward, terminated, truncated, info = env.step(action)
        q = obs["state"][:12]
        assert q[0] == pytest.approx(STAND_INIT[0] - 3 * 0.1 * 7.33998 * 0.05, abs=1e-4)
        assert obs["state"][12] == pytest.approx(-0.733998, abs=1e-3)  # rad/s, the speed limit
        np.testing.assert_allclose(q[1:], STAND_INIT[1:], atol=1e-5)
        assert reward > 0  # the arm goes up, towards hurray
    finally:
        env.close()


def test_the_naoqi_trajectory_is_the_pybullet_one(lockstep):
    policy, _ = load_policy(POLICY)
    direct, d_direct = _trajectory(policy, 300)
    served, d_served = _trajectory(policy, 300, backend="naoqi", url=lockstep.url)
    assert np.abs(direct - served).max() <= 1e-3, np.abs(direct - served).max(0)
    assert np.abs(direct[-1] - direct[0]).max() > 0.5  # the policy did move the arms
    assert d_served == pytest.approx(d_direct, abs=1e-3)


def test_joint_targets_are_clamped_before_they_leave(lockstep):
    env = make("pepper", obs_keys=STATE_ONLY, backend="naoqi", url=lockstep.url)
    try:
        env.reset(seed=0)
        world = env.unwrapped.world
        sent = {}
        original = world._call

        def spy(service, name, *args, **kw):
            if name == "ALMotion.setAngles":
                sent["angles"] = args[1]
            return original(service, name, *args, **kw)

        world._call = spy
        world.set_position_targets(np.full(12, 5.0), 0.1)
        lo, hi = env.unwrapped.agent.ranges.T
        np.testing.assert_allclose(sent["angles"], hi)
        world.set_position_targets(np.full(12, -5.0), 0.1)
        np.testing.assert_allclose(sent["angles"], lo)
    finally:
        env.close()


@pytest.mark.parametrize("method, args, words", [
    ("setAngles", ("LFoo", 0.1, 0.1), "unknown joint or chain name 'LFoo'"),
    ("setAngles", ("LArm", [0.1] * 5, 0.1), "5 angles for 6 joints"),
    ("setAngles", (["LShoulderPitch", "LElbowYaw"], 0.1, 0.1), "one angle for 2 joints"),
    ("setAngles", ("LShoulderPitch", float("nan"), 0.1), "nan"),
    ("changeAngles", ("RArm", [0.0] * 5 + [float("inf")], 0.1), "inf"),
    ("setAngles", ("LShoulderPitch", 0.1, 1.5), "fractionMaxSpeed 1.5 is outside (0, 1]"),
    ("setAngles", ("LShoulderPitch", 0.1, 0.0), "fractionMaxSpeed 0.0 is outside (0, 1]"),
    ("changeAngles", ("LShoulderPitch", 0.1, -0.2), "outside (0, 1]"),
    ("getAngles", ("Foo", True), "unknown joint or chain name 'Foo'"),
    ("angleInterpolation", ("LShoulderPitch", [1.0, 0.5], [1.0, 0.5], True), "strictly increasing"),
    ("angleInterpolation", ("LArm", [[1.0]] * 6, [[1.0]] * 5, True), "timeLists has 5 entries for 6 joints"),
    ("angleInterpolation", ("LShoulderPitch", [1.0, 0.5], [1.0], True), "give one time per angle"),
    ("setStiffnesses", ("Body", 1.0), "use wakeUp() and rest()"),
    ("setStiffnesses", ("LArm", 1.5), "must lie in [0, 1]"),
])
def test_bad_arguments_get_an_error_and_the_server_goes_on(motion, method, args, words):
    m, _, _ = motion
    with pytest.raises(RuntimeError) as e:
        getattr(m, method)(*args)
    assert words in str(e.value).splitlines()[0]
    assert len(m.getAngles("Body", True)) == 17  # still serving


def test_bad_posture_and_camera_arguments(motion):
    _, posture, video = motion
    with pytest.raises(RuntimeError, match="unknown posture 'Sit'"):
        posture.goToPosture("Sit", 0.5)
    with pytest.raises(RuntimeError, match=r"outside \(0, 1\]"):
        posture.goToPosture("StandInit", 2.0)
    with pytest.raises(RuntimeError, match="one camera, index 0"):
        video.subscribeCamera("x", 1, 1, 11, 10)
    with pytest.raises(RuntimeError, match="unknown subscriber"):
        video.getImageRemote("nobody")


def test_names_chains_scalars_and_stiffness(motion):
    m, posture, video = motion
    assert m.getJointNames("LArm") == list(JOINTS[:6])
    assert m.getJointNames("Body")[:2] == ["HeadYaw", "HeadPitch"] and len(m.getJointNames("Body")) == 17
    m.wakeUp()
    assert m.robotIsWakeUp() and m.getStiffnesses("RArm") == [1.0] * 6
    assert posture.goToPosture("StandInit", 0.8)
    m.angleInterpolation("LShoulderPitch", 0.5, 0.5, True)  # a scalar key for one joint, blocking
    assert m.getAngles("LShoulderPitch", True)[0] == pytest.approx(0.5, abs=1e-4)
    m.angleInterpolation(["LShoulderPitch", "RElbowRoll"], [[0.3, 0.6], [1.0]], [[0.4, 0.8], [0.6]], True)
    assert m.getAngles(["LShoulderPitch", "RElbowRoll"], True) == pytest.approx([0.6, 1.0], abs=1e-4)
    m.setAngles("LShoulderPitch", 9.0, 0.5)  # clipped to the limit, as NAOqi does
    assert m.getAngles("LShoulderPitch", False) == pytest.approx([2.08567])
    handle = video.subscribeCamera("test", 0, 7, 11, 20)
    image = video.getImageRemote(handle)
    assert (image[0], image[1], image[2]) == (80, 60, 3) and len(image[6]) == 80 * 60 * 3
    m.rest()
    assert not m.robotIsWakeUp() and m.getStiffnesses("LArm") == [0.0] * 6
    with pytest.raises(RuntimeError, match="not awake"):
        posture.goToPosture("StandInit", 0.5)


def test_served_picture_is_the_pybullet_picture(lockstep):
    kwargs = dict(obs_keys=("state", "target_state", "image"), targets="hurray")
    direct = make("pepper", **kwargs)
    served = make("pepper", backend="naoqi", url=lockstep.url, **kwargs)
    try:
        a, _ = direct.reset(seed=0)
        b, _ = served.reset(seed=0)
        diff = np.abs(a["image"].astype(int) - b["image"].astype(int))
        assert b["image"].shape == (3, 40, 40)
        # rendered at 80x60, centre-cropped and shrunk, against a direct 40x40 render
        assert diff.mean() < 6, diff.mean()  # measured 2.3 of 255
        assert (b["image"] < 200).mean() > 0.05  # the robot is in the picture (the backdrop is light)
    finally:
        direct.close()
        served.close()


def test_a_video_file_as_the_camera(lockstep, tmp_path):
    path = tmp_path / "mirror.avi"
    writer = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*"MJPG"), 10, (64, 48))
    for k in range(3):  # three frames: a red, a green, a blue square in the centre of a black picture
        frame = np.zeros((48, 64, 3), np.uint8)
        frame[8:40, 16:48] = [(0, 0, 255), (0, 255, 0), (255, 0, 0)][k]  # BGR
        writer.write(frame)
    writer.release()
    env = make("pepper", obs_keys=("state", "target_state", "image"), backend="naoqi", url=lockstep.url,
               camera=str(path))
    try:
        obs, _ = env.reset(seed=0)
        seen = [obs["image"]]
        for _ in range(3):
            obs, *_ = env.step(np.zeros(12, np.float32))
            seen.append(obs["image"])
        for k, image in enumerate(seen):  # the centre square is the coloured one; RGB; the file loops
            assert image.shape == (3, 40, 40)
            centre = image[:, 8:32, 8:32].reshape(3, -1).mean(1)
            assert np.argmax(centre) == k % 3 and centre.max() > 150, (k, centre)
    finally:
        env.close()
    with pytest.raises(MirrorlabError, match="no such video file"):
        make("pepper", backend="naoqi", url=lockstep.url, camera=str(tmp_path / "none.avi"))


def test_backend_arguments_are_checked(lockstep):
    with pytest.raises(MirrorlabError, match="belong to the naoqi backend"):
        make("pepper", url=lockstep.url)
    with pytest.raises(MirrorlabError, match="unknown Pepper backend"):
        make("pepper", backend="ros")
    with pytest.raises(MirrorlabError, match="give the robot's NAOqi URL"):
        make("pepper", backend="naoqi", url="192.168.1.10")
    with pytest.raises(NaoqiError, match="cannot reach a robot at tcp://127.0.0.1:1"):
        make("pepper", backend="naoqi", url="tcp://127.0.0.1:1")


# ---------------------------------------------------------------- faults, against serve-pepper as a process

def test_killed_server_is_a_clear_error_and_a_restart_reconnects():
    server, url = _serve()
    env = make("pepper", obs_keys=STATE_ONLY, targets="hurray", backend="naoqi", url=url, timeout=3.0)
    try:
        env.reset(seed=0)
        for _ in range(3):
            env.step(np.full(12, 0.5, np.float32))
        server.kill()
        server.wait()
        start = time.monotonic()
        with pytest.raises(NaoqiError) as e:
            env.step(np.zeros(12, np.float32))
        assert time.monotonic() - start < 3.5  # within the call timeout, no hang
        message = str(e.value)
        assert url in message and "reset() reconnects" in message and "\n" not in message
        with pytest.raises(NaoqiError):  # still down: the reset says so
            env.reset()
        server, url2 = _serve(url)  # the same address again
        assert url2 == url
        obs, _ = env.reset()
        np.testing.assert_allclose(obs["state"][:12], STAND_INIT, atol=1e-5)
        obs, *_ = env.step(np.zeros(12, np.float32))
        np.testing.assert_allclose(obs["state"][:12], STAND_INIT, atol=1e-5)
    finally:
        env.close()
        _stop(server)


def test_a_hanging_robot_times_out():
    server, url = _serve()
    env = make("pepper", obs_keys=STATE_ONLY, backend="naoqi", url=url, timeout=1.0)
    try:
        env.reset(seed=0)
        server.send_signal(signal.SIGSTOP)  # alive, connected, and silent
        start = time.monotonic()
        with pytest.raises(NaoqiError, match="did not answer within 1 s"):
            env.step(np.zeros(12, np.float32))
        assert time.monotonic() - start < 3.0
    finally:
        env.close()  # the session is dropped already: no rest() sent to a hung robot
        _stop(server)


def test_sigterm_stops_serve_pepper_cleanly():
    server, _ = _serve()
    server.terminate()
    assert server.wait(timeout=10) == 0


# ---------------------------------------------------------------- programs written for a robot

def test_an_unchanged_qi_application_script_runs_against_the_simulator():
    server, url = _serve()
    try:
        p = subprocess.run([sys.executable, str(ROOT / "examples" / "naoqi_wave.py"), f"--qi-url={url}"],
                           capture_output=True, text=True, timeout=60, cwd=ROOT)
        assert p.returncode == 0, p.stderr
        raised = [float(x) for x in p.stdout.splitlines()[0].split()[1:]]
        assert raised == pytest.approx([-1.0, -0.3, 1.2, 1.0, 0.0, 0.9], abs=2e-3)
        assert "wrist command: +1.000" in p.stdout and "at rest: True" in p.stdout
    finally:
        _stop(server)


def test_cli_drive_reaches_hurray_and_follows_a_clip(cli, lockstep):
    import json

    p = cli("drive", POLICY, "--url", lockstep.url, "--frames", "100", "--json", timeout=120)
    assert p.returncode == 0, p.stderr
    summary = json.loads(p.stdout)
    assert summary["final_potential"] < 0.1 and summary["frames"] == 100 and summary["pose"] == "hurray"
    p = cli("drive", POLICY, "--url", lockstep.url, "--clip", "dance_a", "--speed", "0.5", "--json", timeout=120)
    assert p.returncode == 0, p.stderr
    summary = json.loads(p.stdout)
    # dance_a is 1.6 s: 3.2 s at half speed, a target every 0.05 s frame from the first key frame to the last
    from mirrorlab.human.motion import clip_targets

    assert summary["clip"] == "dance_a" and summary["frames"] == len(clip_targets("dance_a", "pepper", 0.5).q) == 65
    assert summary["mean_potential"] > 0 and 0 <= summary["under_threshold"] <= 1
    p = cli("drive", POLICY, "--url", lockstep.url, "--clip", "nope")
    assert p.returncode == 2 and "unknown clip 'nope'" in error_line(p.stderr)


@pytest.mark.parametrize("args, words", [
    (["serve-pepper", "--listen", "9559"], "give a URL like tcp://127.0.0.1:9559"),
    (["drive", "--url", "tcp://127.0.0.1:1"], "drive needs a checkpoint"),
    (["drive", str(POLICY), "--url", "tcp://127.0.0.1:1", "--frames", "3"], "cannot reach a robot at tcp://127.0.0.1:1"),
    (["drive", "--rest", "--url", "tcp://127.0.0.1:1"], "could not rest the robot"),
])
def test_cli_errors_are_one_line(cli, args, words):
    p = cli(*args)
    line = error_line(p.stderr)
    assert p.returncode == 2 and "\n" not in line and words in line, p.stderr


def test_control_cycles_follow_the_wall_clock_in_real_time():
    """Not a timing test: the served clock advances (a client paced on it moves) in real time, and not in lockstep."""
    with PepperServer("tcp://127.0.0.1:0") as real, PepperServer("tcp://127.0.0.1:0", lockstep=True) as still:
        t0 = (real.robot.time, still.robot.time)
        time.sleep(0.3)
        assert real.robot.time > t0[0] and still.robot.time == t0[1]


def test_pose_evaluation_over_naoqi_runs_one_pose_at_a_time(lockstep):
    # one robot behind the server: the lanes an exact evaluation would use on pybullet would all drive it
    from mirrorlab.evaluation.still import evaluate_poses

    policy, ckpt = load_policy(POLICY)
    kwargs = {**ckpt["env_kwargs"], "backend": "naoqi", "url": lockstep.url}
    direct = evaluate_poses(policy, "pepper", ckpt["env_kwargs"], poses=2, seed=2026)
    over_naoqi = evaluate_poses(policy, "pepper", kwargs, poses=2, seed=2026)
    assert over_naoqi.frames_to_reach == direct.frames_to_reach and direct.reached == 2
    with pytest.raises(MirrorlabError, match="drives one robot"):
        evaluate_poses(policy, "pepper", kwargs, poses=2, lanes=2)
    from mirrorlab.evaluation.tracking import evaluate_moving

    with pytest.raises(MirrorlabError, match="drives one robot"):
        evaluate_moving(policy, "pepper", kwargs, moving=10, sequences=2, lanes=2)
