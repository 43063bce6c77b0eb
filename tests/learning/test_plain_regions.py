"""The exact evaluation's convolutions that skip the background give the dense convolutions' numbers."""
import numpy as np
import pytest
import torch
import torch.nn.functional as F

from mirrorlab.learning import plain_regions
from mirrorlab.learning.networks import CombinedNet, SemiModularNet
from mirrorlab.learning.understanding import UnderstandingNet, conv_stack, to_float_image


def pictures(n: int, seed: int, background: float) -> torch.Tensor:
    """(n, 3, 40, 40) uint8: one background colour with random blobs over ``1 - background`` of it."""
    g = np.random.default_rng(seed)
    colour = np.array([90, 120, 200], dtype=np.uint8)[None, :, None, None]
    blobs = g.random((n, 1, 40, 40)) > background
    x = np.where(blobs, g.integers(0, 256, (n, 3, 40, 40), dtype=np.uint8), colour)
    x[:, :, 0, 0] = colour[0, :, 0, 0]  # the reference corner shows the background
    return torch.from_numpy(x.astype(np.uint8))


@pytest.mark.parametrize("background", [1.0, 0.97, 0.5, 0.0])
def test_a_stack_on_plain_maps_gives_the_dense_stacks_numbers(background):
    torch.manual_seed(0)
    stack = conv_stack(3, (16, 16, 8)).double()
    images = pictures(6, 1, background)
    dense = stack(to_float_image(images, torch.float64))
    plain = plain_regions.run_stack(stack, plain_regions.from_images(images))
    assert plain.shape == dense.shape
    assert torch.allclose(plain, dense, rtol=0, atol=1e-12)


def test_a_plain_window_is_computed_once_and_a_window_with_one_odd_pixel_is_not_plain():
    images = pictures(2, 2, 1.0)
    images[1, :, 20, 20] = 0  # one pixel off the background
    x = plain_regions.from_images(images)
    out = plain_regions.conv(x, torch.ones(4, 3, 5, 5, dtype=torch.float64), None, 2)
    assert out.plain[0].all()
    windows = [(i, j) for i in range(18) for j in range(18) if 2 * i <= 20 <= 2 * i + 4 and 2 * j <= 20 <= 2 * j + 4]
    assert sorted(map(tuple, (~out.plain[1]).nonzero().tolist())) == windows
    assert not torch.equal(out.values[1, 9, 9], out.ref[1])


@pytest.mark.parametrize("net_class", [SemiModularNet, CombinedNet])
def test_the_pixel_networks_in_float64_give_the_dense_numbers_with_their_target_memo_too(net_class):
    torch.manual_seed(0)
    net = net_class(6, 4, 2).double().eval()
    images, targets = pictures(5, 3, 0.97), pictures(5, 4, 0.97)
    ids = torch.tensor([0, 1, 1, 2, 0])
    targets = targets[torch.tensor([0, 1, 1, 2, 0])]  # equal ids, equal pictures
    with torch.no_grad():
        dense = net.pixel_features({"image": to_float_image(images, torch.float64),
                                    "target_image": to_float_image(targets, torch.float64)})
        plain = net.pixel_features({"image": images, "target_image": targets})
        net.target_memo = {}
        kept = [net.pixel_features({"image": images, "target_image": targets, "target_id": ids}) for _ in range(2)]
    assert torch.allclose(plain, dense, rtol=0, atol=1e-12)
    assert all(torch.allclose(k, dense, rtol=0, atol=1e-12) for k in kept)
    assert set(net.target_memo) == {0, 1, 2}


def test_the_understanding_network_in_float64_gives_the_dense_numbers():
    torch.manual_seed(0)
    net = UnderstandingNet(4).double().eval()
    images = pictures(4, 5, 0.95)
    with torch.no_grad():
        assert torch.allclose(net(images), net(to_float_image(images, torch.float64)), rtol=0, atol=1e-12)


def test_a_strided_convolution_of_an_odd_size_matches_torchs():
    g = torch.Generator().manual_seed(1)
    images = torch.randint(0, 3, (3, 3, 23, 23), generator=g, dtype=torch.uint8)  # few colours: many plain windows
    w = torch.randn(5, 3, 5, 5, generator=g, dtype=torch.float64)
    b = torch.randn(5, generator=g, dtype=torch.float64)
    out = plain_regions.conv(plain_regions.from_images(images), w, b, 3)
    dense = F.conv2d(to_float_image(images, torch.float64), w, b, 3)
    assert torch.allclose(out.values.permute(0, 3, 1, 2), dense, rtol=0, atol=1e-12)


def moving_frames(frames: int, seed: int) -> list[torch.Tensor]:
    """(frames) pictures (1, 3, 40, 40) uint8 of one episode: a blob that moves one pixel a frame, or stays."""
    base = pictures(1, seed, 1.0)
    out = []
    for t in range(frames):
        x = base.clone()
        r = 10 + t // 2  # every second frame the same as the one before
        x[:, :, r:r + 6, 12:20] = torch.tensor([250, 30, 30], dtype=torch.uint8)[None, :, None, None]
        out.append(x)
    return out


@pytest.mark.parametrize("net_class", [SemiModularNet, CombinedNet])
def test_the_frame_memo_gives_the_dense_numbers_as_lanes_start_and_end_episodes(net_class):
    torch.manual_seed(0)
    net = net_class(6, 4, 2).double().eval()
    episodes = {i: moving_frames(8, 10 + i) for i in range(4)}
    targets = {i: pictures(1, 20 + i, 0.97) for i in range(4)}
    # lanes: episodes 0 and 1 side by side, then 1 and 2 (0 ended, 2 started, in lane 0's place), then 2 alone
    schedule = [(0, 1)] * 3 + [(2, 1)] * 3 + [(2,)] * 2
    step = {i: 0 for i in episodes}
    net.target_memo, net.frame_memo = {}, plain_regions.FrameMemo()
    with torch.no_grad():
        for ids in schedule:
            images = torch.cat([episodes[i][step[i]] for i in ids])
            target = torch.cat([targets[i] for i in ids])
            for i in ids:
                step[i] += 1
            dense = net.pixel_features({"image": to_float_image(images, torch.float64),
                                        "target_image": to_float_image(target, torch.float64)})
            kept = net.pixel_features({"image": images, "target_image": target, "target_id": torch.tensor(ids)})
            assert torch.allclose(kept, dense, rtol=0, atol=1e-12)


def test_a_frame_that_did_not_change_computes_no_window_and_a_new_episode_reuses_nothing():
    torch.manual_seed(0)
    w = torch.randn(4, 3, 5, 5, dtype=torch.float64)
    frame = pictures(2, 6, 0.9)
    memo = plain_regions.FrameMemo()
    outs = []
    for ids in ([0, 1], [0, 1], [0, 2]):
        memo.start(torch.tensor(ids))
        x = plain_regions.from_images(frame)
        x.same = memo.unchanged(frame, memo.before())
        memo.keep(frame)
        outs.append(plain_regions.conv(x, w, None, 2, memo.before()))
        memo.keep(outs[-1].values)
        memo.finish()
    assert outs[0].same is None  # nothing before the first frame
    assert outs[1].same.all()  # the same pictures: every window copied
    assert outs[2].same[0].all() and not outs[2].same[1].any()  # episode 2 is new in lane 1
    assert all(torch.equal(o.values, outs[0].values) for o in outs)


def test_changed_weights_are_not_read_from_an_old_patch_matrix():
    images = pictures(2, 7, 0.5)
    w = torch.ones(3, 3, 5, 5, dtype=torch.float64)
    before = plain_regions.conv(plain_regions.from_images(images), w, None, 2).values
    w.mul_(2.0)  # in place: the same tensor, a new version
    after = plain_regions.conv(plain_regions.from_images(images), w, None, 2).values
    assert torch.allclose(after, 2 * before, rtol=1e-12, atol=0)
