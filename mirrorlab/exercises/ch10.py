"""Checks for chapter 10, three network approaches (thesis 3.5, Table 5).

| exercise | the learner writes |
|---|---|
| ``mlp_inputs(image_size, state_dim, target_dim, use_target_state)`` | the number of inputs of a pixel network's MLP (138 semi-modular, 134 combined) |
| ``split_first_conv(image, target, weight, bias)`` | conv(cat(image, target)) computed as conv(image) + conv(target), with the weights split |
| ``read_through(w_target, mu, sigma, read_w, read_b)`` | a combined network's first-layer pixel columns and bias shift that put a linear read-out of the target where the modular layer reads the target state (``mirrorlab.graft``) |

The references are mirrorlab's networks (:class:`mirrorlab.networks.SemiModularNet`,
:class:`~mirrorlab.networks.CombinedNet`), torch's ``conv2d`` on the stacked picture and
:func:`mirrorlab.graft.compose_readout`.
``REFERENCE`` holds correct answers (the tests feed them to the checks).
"""
from __future__ import annotations

import torch
from torch.nn import functional as F

from mirrorlab.exercises import call, expect_answer, expect_equal, fail, passed


def reference_mlp_inputs(image_size, state_dim, target_dim, use_target_state):
    side = image_size
    for _ in range(3):
        side = (side - 5) // 2 + 1
    return 32 * side * side + state_dim + (target_dim if use_target_state else 0)


def check_mlp_inputs(fn) -> None:
    from mirrorlab.networks import PixelPolicyNet

    for size, s, t, use in [(40, 6, 4, True), (40, 6, 4, False), (64, 18, 12, True), (48, 24, 12, False)]:
        want = PixelPolicyNet(s, t, 2, image_size=size, use_target_state=use).trunk[0].in_features
        assert want == reference_mlp_inputs(size, s, t, use)
        got = call(fn, size, s, t, use, name="mlp_inputs")
        side = size
        for _ in range(3):
            side = (side - 5) // 2 + 1
        if got == 64 * side * side + s + (t if use else 0):
            fail("the pixel embedding's last convolution has 32 maps, not 64 (64, 64, 32)")
        if got == 32 * side * side + s + t and not use:
            fail("the combined network reads no target state: leave target_dim out")
        if got == 32 * side * side + (t if use else 0):
            fail("the MLP also reads the agent's own state: add state_dim")
        expect_equal(got, want, f"mlp_inputs({size}, {s}, {t}, {use})")
    passed("mlp_inputs", "138 semi-modular and 134 combined inputs for the reacher")


def reference_split_first_conv(image, target, weight, bias):
    c = image.shape[1]
    return F.conv2d(image, weight[:, :c], bias, stride=2) + F.conv2d(target, weight[:, c:], None, stride=2)


def check_split_first_conv(fn) -> None:
    gen = torch.Generator().manual_seed(10)
    image, target = torch.rand(3, 3, 40, 40, generator=gen), torch.rand(3, 3, 40, 40, generator=gen)
    weight, bias = torch.randn(64, 6, 5, 5, generator=gen), torch.randn(64, generator=gen)
    want = F.conv2d(torch.cat([image, target], dim=1), weight, bias, stride=2)
    got = call(fn, image, target, weight, bias, name="split_first_conv")
    if not isinstance(got, torch.Tensor):
        fail(f"split_first_conv should return a tensor, not a {type(got).__name__}")
    wrong = [
        (F.conv2d(image, weight[:, :3], bias, stride=2) + F.conv2d(target, weight[:, 3:], bias, stride=2),
         "the bias is added twice: give it to only one of the two convolutions"),
        (F.conv2d(image, weight[:, :3], bias, stride=2) + F.conv2d(target, weight[:, :3], None, stride=2),
         "the target needs its own weights: channels 3-5 of the kernel (weight[:, 3:])"),
        (F.conv2d(image, weight[:, :3], bias) + F.conv2d(target, weight[:, 3:]),
         "the thesis's convolutions have stride 2"),
    ]
    if got.shape != want.shape:
        if got.shape[-1] == 36:
            fail("the thesis's convolutions have stride 2 (40 -> 18), not 1")
        fail(f"split_first_conv returned shape {tuple(got.shape)}, expected {tuple(want.shape)}")
    expect_answer(got, want, "split_first_conv(...)", wrong, rtol=1e-4, atol=1e-4)
    passed("split_first_conv", "the target's half can be computed once per target")


def reference_read_through(w_target, mu, sigma, read_w, read_b):
    from mirrorlab.graft import compose_readout

    return compose_readout(w_target, mu, sigma, read_w, read_b)


def check_read_through(fn) -> None:
    gen = torch.Generator().manual_seed(11)
    w_target, read_w = torch.randn(256, 4, generator=gen), torch.randn(4, 128, generator=gen) * 0.01
    mu, sigma, read_b = torch.randn(4, generator=gen) * 0.05, torch.rand(4, generator=gen) * 0.2 + 0.1, torch.randn(4, generator=gen) * 0.1
    got = call(fn, w_target, mu, sigma, read_w, read_b, name="read_through")
    if not (isinstance(got, (tuple, list)) and len(got) == 2 and all(isinstance(g, torch.Tensor) for g in got)):
        fail("read_through should return two tensors: (pixel columns (256, 128), bias shift (256,))")
    columns, shift = got
    if tuple(columns.shape) != (256, 128) or tuple(shift.shape) != (256,):
        fail(f"read_through returned shapes {tuple(columns.shape)} and {tuple(shift.shape)}, expected (256, 128) "
             f"and (256,): the columns are (hidden, pixel_dim), one per pixel feature")
    # compare what the grafted layer computes on some pixel features: that is what must be right
    features = torch.rand(5, 128, generator=gen)
    scaled = w_target / sigma

    def out(cols, b):
        return features @ cols.T + b

    wrong = [
        (out(w_target @ read_w, w_target @ (read_b - mu)),
         "the modular layer reads the normalised target (t - mu) / sigma: divide its columns by sigma"),
        (out(scaled @ read_w, scaled @ read_b), "the normalisation takes off mu: the bias shift is (w / sigma) @ (read_b - mu)"),
        (out(scaled @ read_w, torch.zeros(256)),
         "the read-out's bias and the normalisation's mean make a constant: it goes into the bias shift"),
    ]
    want = out(*reference_read_through(w_target, mu, sigma, read_w, read_b))
    expect_answer(out(columns, shift), want, "the grafted layer's output on pixel features", wrong,
                  rtol=1e-4, atol=1e-4)
    passed("read_through", "the combined network now acts on what its reader sees, as the modular one on the state")


REFERENCE = {"mlp_inputs": reference_mlp_inputs, "split_first_conv": reference_split_first_conv,
             "read_through": reference_read_through}
CHECKS = {"mlp_inputs": check_mlp_inputs, "split_first_conv": check_split_first_conv,
          "read_through": check_read_through}
