"""Chapter 14's checks: the upper arm's direction from a quaternion, and a clip's time scaling."""
import math

import numpy as np
import pytest

from conftest import own_copy, rejects
from mirrorlab.course.exercises import ch14


def _transposed(q):
    w, x, y, z = q[:, 0], q[:, 1], q[:, 2], q[:, 3]
    return -np.stack([2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)], axis=1)


_DIRECTION = own_copy(ch14._written_upper_arm_direction)  # the checks reject a call of the reference itself


def _up(q):
    return -_DIRECTION(q)


def _scalar_last(q):
    return _DIRECTION(np.concatenate([q[:, 1:], q[:, :1]], 1))


def _normalised_in_place(q):
    q /= np.linalg.norm(q, axis=1, keepdims=True)
    return _DIRECTION(q)


WRONG = [
    ("upper_arm_direction", _transposed, "the inverse rotation"),
    ("upper_arm_direction", _up, "hangs along the skeleton's -y"),
    ("upper_arm_direction", _scalar_last, "(w, x, y, z), the scalar first"),
    ("upper_arm_direction", lambda q: _DIRECTION(q)[:, :2], "shape"),
    ("upper_arm_direction", lambda q: _DIRECTION(q).astype(np.float32),
     "returns float32 for float64 inputs: keep the input's dtype"),
    ("upper_arm_direction", lambda q: ch14.REFERENCE["upper_arm_direction"](q), "calls the reference answer"),
    ("upper_arm_direction", lambda q: ch14.reference_upper_arm_direction(q), "calls the reference answer"),
    ("agent_times", lambda d, s, dt: np.arange(int(d / (s * dt) + 1e-9) + 1, dtype=np.float32) * np.float32(dt),
     "returns float32 for float64 inputs: keep the input's dtype"),
    ("agent_times", lambda d, s, dt: ch14.reference_agent_times(d, s, dt),
     "calls the reference answer `ch14.reference_agent_times`"),
    ("upper_arm_direction", _normalised_in_place, "changed its argument `q` in place"),
    ("agent_times", lambda d, s, dt: np.arange(int(math.floor(d * s / dt + 1e-9)) + 1) * dt, "divide the duration"),
    ("agent_times", lambda d, s, dt: np.arange(int(math.floor(d / (s * dt) + 1e-9))) * dt, "count the first frame"),
    ("agent_times", lambda d, s, dt: np.arange(int(math.floor(d / (s * dt) + 1e-9)) + 1) * dt * s, "the agent's"),
]


@pytest.mark.parametrize("name, wrong, words", WRONG, ids=[f"{n}-{w[:28]}" for n, _, w in WRONG])
def test_wrong_answer_gets_its_sentence(name, wrong, words):
    rejects(ch14.CHECKS[name], wrong, words, name)


def test_the_reference_times_are_what_resample_makes():
    from mirrorlab.human import clips

    clip = clips.load_clip("dance_a")
    for speed, dt in ((1.0, 1 / 60), (0.5, 0.05), (2.0, 0.0165)):
        assert np.allclose(ch14.reference_agent_times(clip.duration, speed, dt),
                           clips.resample(clip, speed=speed, dt=dt).times)


@pytest.mark.parametrize("name", list(ch14.CHECKS))
def test_the_reference_solution_passes(name, capsys):
    ch14.CHECKS[name](own_copy(ch14.REFERENCE[name]))  # the reference itself is rejected
    assert capsys.readouterr().out.startswith(f"correct: {name}")
