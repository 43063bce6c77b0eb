"""Chapter 14's checks: the upper arm's direction from a quaternion, and a clip's time scaling."""
import math

import numpy as np
import pytest

from conftest import own_copy, rejects
from mirrorlab.course.exercises import ch14


_DIRECTION = own_copy(ch14._written_upper_arm_direction)  # the checks reject a call of the reference itself
_TIMES = own_copy(ch14._written_agent_times)


def _unit(q):
    return q / np.linalg.norm(q, axis=-1, keepdims=True)


def _transposed(q):
    w, x, y, z = np.moveaxis(_unit(q), -1, 0)
    return -np.stack([2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)], axis=-1)


def _not_normalised(q):
    w, x, y, z = np.moveaxis(q, -1, 0)
    return -np.stack([2 * (x * y - w * z), 1 - 2 * (x * x + z * z), 2 * (y * z + w * x)], axis=-1)


def _two_dimensional_only(q):
    q = _unit(q)
    w, x, y, z = q[:, 0], q[:, 1], q[:, 2], q[:, 3]
    return -np.stack([2 * (x * y - w * z), 1 - 2 * (x * x + z * z), 2 * (y * z + w * x)], axis=1)


def _up(q):
    return -_DIRECTION(q)


def _scalar_last(q):
    return _DIRECTION(np.concatenate([q[..., 1:], q[..., :1]], -1))


def _normalised_in_place(q):
    q /= np.linalg.norm(q, axis=-1, keepdims=True)
    return _DIRECTION(q)


def _direction_not_written(q):
    raise NotImplementedError()


def _times_not_written(key_times, speed, dt, cycles=1):
    raise NotImplementedError()


def _times_with(count=lambda d, s, dt, c: int(c * d / (s * dt) + 1e-9) + 1, wrap="play"):
    def agent_times(key_times, speed, dt, cycles=1):
        d = key_times[-1]
        t = dt * np.arange(count(d, speed, dt, cycles))
        s = speed * t
        clip = {"play": s - d * np.minimum(np.floor(s / d), cycles - 1), "mod": np.mod(s, d), "none": s,
                "agent": t}[wrap]
        return t, clip
    return agent_times


def _times_in_place(key_times, speed, dt, cycles=1):
    key_times /= speed  # the key frames in the agent's time: the caller's clip is changed
    d = key_times[-1]
    t = dt * np.arange(int(cycles * d / dt + 1e-9) + 1)
    s = speed * t
    return t, s - d * speed * np.minimum(np.floor(s / (d * speed)), cycles - 1)


WRONG = [
    ("upper_arm_direction", _direction_not_written, "upper_arm_direction is not written yet"),
    ("upper_arm_direction", _transposed, "the inverse rotation"),
    ("upper_arm_direction", _up, "hangs along the skeleton's -y"),
    ("upper_arm_direction", _scalar_last, "(w, x, y, z), the scalar first"),
    ("upper_arm_direction", _not_normalised, "divide q by its norm first"),
    ("upper_arm_direction", _two_dimensional_only, "index the last axis (q[..., 0])"),
    ("upper_arm_direction", lambda q: _DIRECTION(q)[..., :2], "shape"),
    ("upper_arm_direction", lambda q: _DIRECTION(q).astype(np.float64),
     "returns float64 for float32 inputs: keep the input's dtype"),
    ("upper_arm_direction", lambda q: ch14.REFERENCE["upper_arm_direction"](q),
     "calls the reference answer `ch14._written_upper_arm_direction`"),
    ("upper_arm_direction", lambda q: ch14.reference_upper_arm_direction(q),
     "calls the reference answer `ch14.reference_upper_arm_direction`"),
    ("upper_arm_direction", lambda q: skeleton_hang(q), "calls mirrorlab.human.quaternions.quat_to_matrix"),
    ("upper_arm_direction", _normalised_in_place, "changed its argument `q` in place"),
    ("agent_times", _times_not_written, "agent_times is not written yet"),
    ("agent_times", lambda *a: tuple(x.astype(np.float32) for x in _TIMES(*a)),
     "returns float32 for float64 inputs: keep the input's dtype"),
    ("agent_times", lambda *a: ch14.reference_agent_times(*a), "calls the reference answer `ch14.reference_agent_times`"),
    ("agent_times", lambda *a: ch14.REFERENCE["agent_times"](*a), "calls the reference answer `ch14._written_agent_times`"),
    ("agent_times", lambda k, s, dt, c=1: clips_resample(k, s, dt, c), "calls mirrorlab.human.clips.resample"),
    ("agent_times", _times_in_place, "changed its argument `key_times` in place"),
    ("agent_times", _times_with(count=lambda d, s, dt, c: int(c * d * s / dt + 1e-9) + 1), "divide the duration"),
    ("agent_times", _times_with(count=lambda d, s, dt, c: int(c * d / (s * dt) + 1e-9)), "count the first frame"),
    ("agent_times", _times_with(count=lambda d, s, dt, c: int(d / (s * dt) + 1e-9) + 1), "plays the clip `cycles` times"),
    ("agent_times", _times_with(wrap="agent"), "not the agent's time k dt"),
    ("agent_times", _times_with(wrap="none"), "the clip loops"),
    ("agent_times", _times_with(wrap="mod"), "wrap only between plays"),
    ("agent_times", lambda *a: _TIMES(*a)[0], "two arrays"),
]


def skeleton_hang(q):
    from mirrorlab.human.quaternions import quat_to_matrix
    from mirrorlab.human.skeleton import HANG

    return quat_to_matrix(q) @ HANG


def clips_resample(key_times, speed, dt, cycles):
    from mirrorlab.human import clips

    return clips.resample(clips.load_clip("dance_a"), speed=speed, dt=dt, cycles=cycles).times, None


@pytest.mark.parametrize("name, wrong, words", WRONG, ids=[f"{n}-{w[:28]}" for n, _, w in WRONG])
def test_wrong_answer_gets_its_sentence(name, wrong, words):
    rejects(ch14.CHECKS[name], wrong, words, name)


def test_the_reference_times_are_what_resample_makes():
    from mirrorlab.human import clips

    clip = clips.load_clip("dance_a")
    for speed, dt, cycles in ((1.0, 1 / 60, 1), (0.5, 0.05, 1), (2.0, 0.0165, 1), (1.0, 1 / 60, 3)):
        times, clip_times = ch14.reference_agent_times(clip.times, speed, dt, cycles)
        pose = clips.resample(clip, speed=speed, dt=dt, cycles=cycles)
        assert np.allclose(times, pose.times)
        assert clip_times.min() >= 0 and clip_times.max() <= clip.duration + 1e-12
        # the clip time each frame shows is where resample interpolates: the elbow there is the clip's
        elbow = np.interp(clip_times, clip.times, clip.arms().elbow("right"))
        assert np.allclose(elbow, pose.elbow("right"))


@pytest.mark.parametrize("name", list(ch14.CHECKS))
def test_the_reference_solution_passes(name, capsys):
    ch14.CHECKS[name](own_copy(ch14.REFERENCE[name]))  # the reference itself is rejected
    assert capsys.readouterr().out.startswith(f"correct: {name}")
