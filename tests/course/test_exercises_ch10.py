"""Chapter 10's checks: the split convolution (never the stacked one), kickstarting's loss, grafting's columns."""
import pytest
import torch
from torch.nn import functional as F

from conftest import own_copy, rejects
from mirrorlab.course.exercises import ch10


def _stacked_without_cat(image, target, weight, bias):
    both = torch.zeros(image.shape[0], 6, *image.shape[2:])
    both[:, :3], both[:, 3:] = image, target
    return F.conv2d(both, weight, bias, stride=2)


def _kickstart_through_teacher(student_mean, teacher, obs):
    return ((student_mean - teacher(obs)[0]) ** 2).mean()  # no torch.no_grad(): the teacher learns too


def _read_through_in_place(w, mu, sigma, rw, rb):
    w /= sigma  # the right columns, written over the modular layer's weights
    return w @ rw, w @ (rb - mu)


def _read_through_by_mirrorlab(w, mu, sigma, rw, rb):
    from mirrorlab.training.graft import compose_readout

    return compose_readout(w, mu, sigma, rw, rb)


WRONG = [
    ("split_first_conv", lambda a, b, w, bias: F.conv2d(a, w[:, :3], bias, stride=2) + F.conv2d(b, w[:, 3:], bias, stride=2),
     "bias is added twice"),
    ("split_first_conv", lambda a, b, w, bias: F.conv2d(a, w[:, :3], bias, stride=2) + F.conv2d(b, w[:, :3], None, stride=2),
     "own weights"),
    # the right values, computed the way the exercise is there to avoid
    ("split_first_conv", lambda a, b, w, bias: F.conv2d(torch.cat([a, b], dim=1), w, bias, stride=2),
     "uses `cat`, which this exercise rules out"),
    ("split_first_conv", _stacked_without_cat, "convolves the stacked 6-channel picture"),
    ("kickstart_loss", _kickstart_through_teacher, "gradient flows into the teacher"),
    ("kickstart_loss", lambda s, teacher, obs: ((s - teacher(obs)[0].detach()) ** 2).sum(), "sums the squared gaps"),
    ("kickstart_loss", lambda s, teacher, obs: ((s - teacher(obs)[0].detach()) ** 2).sum(-1).mean(),
     "sums over the action dimensions"),
    ("kickstart_loss", lambda s, teacher, obs: (s.detach() - teacher(obs)[0].detach()).pow(2).mean(),
     "no gradient reaches student_mean"),
    ("read_through", lambda w, mu, sigma, rw, rb: (w @ rw, w @ (rb - mu)), "divide its columns by sigma"),
    ("read_through", lambda w, mu, sigma, rw, rb: ((w / sigma) @ rw, (w / sigma) @ rb), "takes off mu"),
    ("read_through", lambda w, mu, sigma, rw, rb: (w / sigma) @ rw, "two tensors"),
    ("read_through", _read_through_in_place, "changed its argument `w` in place"),
    ("read_through", _read_through_by_mirrorlab, "calls mirrorlab.training.graft.compose_readout"),
    ("split_first_conv", lambda *a: ch10.reference_split_first_conv(*a),
     "calls the reference answer `ch10.reference_split_first_conv`"),
    ("kickstart_loss", lambda *a: ch10.REFERENCE["kickstart_loss"](*a), "calls the reference answer"),
    ("read_through", lambda *a: ch10.reference_read_through(*a), "calls the reference answer"),
    ("read_through", lambda *a: ch10.REFERENCE["read_through"](*a), "calls the reference answer"),
]


@pytest.mark.parametrize("name, wrong, words", WRONG, ids=[f"{n}-{w[:28]}" for n, _, w in WRONG])
def test_wrong_answer_gets_its_sentence(name, wrong, words):
    rejects(ch10.CHECKS[name], wrong, words, name)


def test_the_kickstart_reference_is_ppo_updates_teacher_loss():
    # PPO.update: teacher_loss = ((mean - teacher_mean) ** 2).mean(), the teacher under no_grad
    teacher, obs, student = ch10._teacher_and_batch(3)
    with torch.no_grad():
        want = ((student - teacher(obs)[0]) ** 2).mean()
    assert torch.allclose(ch10.REFERENCE["kickstart_loss"](student, teacher, obs), want)


@pytest.mark.parametrize("name", list(ch10.CHECKS))
def test_the_reference_solution_passes(name, capsys):
    ch10.CHECKS[name](own_copy(ch10.REFERENCE[name]))  # the reference itself is rejected
    assert capsys.readouterr().out.startswith(f"correct: {name}")
