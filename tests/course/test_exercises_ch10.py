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


_READ = own_copy(ch10._written_read_through)  # the checks reject a call of the reference itself


def _read_through_in_place(w, b, mean, var, rw, rb):
    w[:, 6:] /= torch.sqrt(var + 1e-8)  # the right layer, computed in the modular layer's weights
    return torch.cat([w[:, 6:] @ rw, w[:, :6]], 1), b + w[:, 6:] @ (rb - mean)


def _read_through_by_mirrorlab(w, b, mean, var, rw, rb):
    from mirrorlab.training.graft import compose_readout

    columns, shift = compose_readout(w[:, 6:], mean, torch.sqrt(var + 1e-8), rw, rb)
    return torch.cat([columns, w[:, :6]], 1), b + shift


def _read_through_float32(*args):
    weight, bias = _READ(*args)
    return weight.float(), bias.float()


def _read_through_with(sigma_of=lambda var: torch.sqrt(var + 1e-8), centre=True, keep_bias=True, shift=True,
                       pixels_first=True):
    def read_through(w, b, mean, var, rw, rb):
        scaled = w[:, 6:] / sigma_of(var)
        columns = scaled @ rw
        new_w = torch.cat([columns, w[:, :6]] if pixels_first else [w[:, :6], columns], 1)
        new_b = (b if keep_bias else 0) + (scaled @ ((rb - mean) if centre else rb) if shift else 0)
        return new_w, new_b
    return read_through


def _read_through_not_written(*args):
    raise NotImplementedError()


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
    ("read_through", _read_through_not_written, "read_through is not written yet"),
    ("read_through", _read_through_with(sigma_of=lambda var: torch.ones_like(var)), "divide its target columns"),
    ("read_through", _read_through_with(sigma_of=lambda var: var + 1e-8), "not the variance"),
    ("read_through", _read_through_with(sigma_of=torch.sqrt), "sqrt(var + 1e-8), as RunningNorm does"),
    ("read_through", _read_through_with(centre=False), "takes off the mean"),
    ("read_through", _read_through_with(shift=False), "add it to the bias"),
    ("read_through", _read_through_with(keep_bias=False), "keep the modular bias"),
    ("read_through", _read_through_with(pixels_first=False), "put the pixel columns first"),
    ("read_through", lambda *a: _READ(*a)[0], "two tensors"),
    ("read_through", lambda w, *rest: (w, rest[0]), "returned shapes (64, 10) and (64,)"),
    ("read_through", _read_through_float32, "returns float32 for float64 inputs: keep the input's dtype"),
    ("read_through", _read_through_in_place, "changed its argument `w` in place"),
    ("read_through", _read_through_by_mirrorlab, "calls mirrorlab.training.graft.compose_readout"),
    ("split_first_conv", lambda *a: ch10.reference_split_first_conv(*a),
     "calls the reference answer `ch10.reference_split_first_conv`"),
    ("kickstart_loss", lambda *a: ch10.REFERENCE["kickstart_loss"](*a), "calls the reference answer"),
    ("read_through", lambda *a: ch10.reference_read_through(*a),
     "calls the reference answer `ch10.reference_read_through`"),
    ("read_through", lambda *a: ch10.REFERENCE["read_through"](*a),
     "calls the reference answer `ch10._written_read_through`"),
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


def test_the_read_through_reference_is_what_graft_readout_builds():
    (weight, bias, mean, var, read_w, read_b), features, state = ch10._read_case()
    new_weight, new_bias = ch10.reference_read_through(weight, bias, mean, var, read_w, read_b)
    # the modular layer on (state, normalised read-out) equals the combined one on (features, state)
    target_hat = (features @ read_w.T + read_b - mean) / torch.sqrt(var + 1e-8)
    modular = torch.cat([state, target_hat], 1) @ weight.T + bias
    assert torch.allclose(torch.cat([features, state], 1) @ new_weight.T + new_bias, modular, rtol=1e-10, atol=1e-8)


@pytest.mark.parametrize("name", list(ch10.CHECKS))
def test_the_reference_solution_passes(name, capsys):
    ch10.CHECKS[name](own_copy(ch10.REFERENCE[name]))  # the reference itself is rejected
    assert capsys.readouterr().out.startswith(f"correct: {name}")
