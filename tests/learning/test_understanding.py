"""The understanding dataset, its training, and its use at test time."""
import contextlib

import numpy as np
import pytest
import torch

from conftest import error_line
from mirrorlab.training.dataset import load_split, make_dataset
from mirrorlab.core.errors import MirrorlabError
from mirrorlab.core.paths import DATA


@pytest.fixture(scope="module")
def small_dataset(tmp_path_factory):
    out = tmp_path_factory.mktemp("ds") / "reacher"
    make_dataset("reacher", out, train=600, val=200, seed=5, workers=2, progress=False, chunk=250)
    return out


def test_dataset_is_deterministic_by_seed_not_by_worker_count(small_dataset, tmp_path):
    other = make_dataset("reacher", tmp_path / "again", train=600, val=200, seed=5, workers=1, progress=False,
                         chunk=250)
    third = make_dataset("reacher", tmp_path / "seed6", train=600, val=200, seed=6, workers=1, progress=False,
                         chunk=250)
    for split in ("train", "val"):
        a, _ = load_split(small_dataset, split)
        b, _ = load_split(other, split)
        c, _ = load_split(third, split)
        assert np.array_equal(a.images, b.images) and np.array_equal(a.states, b.states)
        assert not np.array_equal(a.states, c.states)
    train, meta = load_split(small_dataset, "train")
    assert train.images.shape == (600, 3, 40, 40) and train.images.dtype == np.uint8
    assert train.states.shape == (600, 4) and meta["env"] == "reacher"
    # the poses differ from picture to picture (random movement, not one pose)
    assert train.states.std(axis=0).min() > 0.05


def test_stored_states_match_the_rendered_images(small_dataset):
    from mirrorlab.envs import get_agent
    from mirrorlab.envs.world import PybulletWorld

    split, _ = load_split(small_dataset, "val")
    agent = get_agent("reacher")
    world = PybulletWorld(agent)
    try:
        for i in (0, 57, 199):
            world.set_pose(split.q[i].astype(np.float64))
            assert np.array_equal(world.render(40), split.images[i])
            assert np.allclose(world.features(), split.states[i], atol=1e-5)
    finally:
        world.close()
    # and different states give different pictures
    assert not np.array_equal(split.images[0], split.images[199])


def test_short_understanding_training_lowers_validation_loss(small_dataset, tmp_path):
    from mirrorlab.training.runfolder import read_log
    from mirrorlab.learning.loaders import load_understanding
    from mirrorlab.training.understanding_training import train_understanding

    out = train_understanding(small_dataset, tmp_path / "u", epochs=4, batch=64, lr=1e-3, progress=False)
    rows = read_log(out / "log.csv")
    assert [r["epoch"] for r in rows] == [1, 2, 3, 4]
    assert rows[-1]["val_mse"] < rows[0]["val_mse"]
    assert rows[-1]["val_error_mean_m"] > 0 and "val_error_hand_m" in rows[-1]
    net, ckpt = load_understanding(out / "best.pt", env="reacher", image_size=40)
    assert ckpt["val_mse"] == min(r["val_mse"] for r in rows)
    assert torch.load(out / "best.pt", weights_only=True)["kind"] == "understanding"
    before = torch.load(out / "last.pt", weights_only=True)["cpu_s"]
    assert before > 0
    # resume: two more epochs continue the log, and the CPU count goes on from the first run's
    train_understanding(small_dataset, out, epochs=6, batch=64, lr=1e-3, progress=False, resume=True)
    assert [r["epoch"] for r in read_log(out / "log.csv")] == [1, 2, 3, 4, 5, 6]
    assert torch.load(out / "last.pt", weights_only=True)["cpu_s"] > before


def test_an_annealed_run_ends_near_zero_and_resumes_on_the_same_rates(small_dataset, tmp_path, monkeypatch):
    import mirrorlab.training.understanding_training as ut

    whole = ut.train_understanding(small_dataset, tmp_path / "whole", epochs=2, batch=100, lr=1e-3, anneal=True,
                                   progress=False)
    last = torch.load(whole / "last.pt", weights_only=True)
    # 12 steps of 100 pictures: the last one ran at 1/12 of the rate
    assert last["optimizer"]["param_groups"][0]["lr"] == pytest.approx(1e-3 / 12)
    assert last["settings"]["anneal"] is True

    # killed in the second epoch's validation, then resumed: the same weights as the run in one go
    real_predict, calls = ut.predict, []

    def dies_on_the_second_epoch(*args, **kwargs):
        calls.append(1)
        if len(calls) == 2:
            raise KeyboardInterrupt
        return real_predict(*args, **kwargs)

    monkeypatch.setattr(ut, "predict", dies_on_the_second_epoch)
    with pytest.raises(KeyboardInterrupt):
        ut.train_understanding(small_dataset, tmp_path / "killed", epochs=2, batch=100, lr=1e-3, anneal=True,
                               progress=False)
    monkeypatch.setattr(ut, "predict", real_predict)
    resumed = ut.train_understanding(small_dataset, tmp_path / "killed", epochs=2, batch=100, lr=1e-3, anneal=True,
                                     progress=False, resume=True)
    a = torch.load(whole / "last.pt", weights_only=True)["network"]
    b = torch.load(resumed / "last.pt", weights_only=True)["network"]
    assert all(torch.equal(a[k], b[k]) for k in a)


def test_dataset_of_wrong_agent_or_size_and_incomplete_dataset_give_one_line_errors(small_dataset, tmp_path):
    with pytest.raises(MirrorlabError, match="has 40-pixel images, not 32"):
        load_split(small_dataset, "train", expect_image_size=32)
    with pytest.raises(MirrorlabError, match="is of agent 'reacher', not 'pepper'"):
        load_split(small_dataset, "train", expect_env="pepper")
    (tmp_path / "half").mkdir()
    with pytest.raises(MirrorlabError, match="incomplete"):
        load_split(tmp_path / "half", "train")


def test_understanding_and_policy_checkpoints_are_not_confused(small_dataset, tmp_path):
    from mirrorlab.core.paths import DATA
    from mirrorlab.learning.loaders import load_policy
    from mirrorlab.learning.loaders import load_understanding
    from mirrorlab.training.understanding_training import train_understanding

    out = train_understanding(small_dataset, tmp_path / "u", epochs=1, batch=128, progress=False)
    with pytest.raises(MirrorlabError, match="is an understanding network, not a policy"):
        load_policy(out / "best.pt")
    with pytest.raises(MirrorlabError, match="not an understanding network"):
        load_understanding(DATA / "reacher-modular" / "last.pt")
    with pytest.raises(MirrorlabError, match="reads 40-pixel images, the env makes 64"):
        load_understanding(out / "best.pt", image_size=64)


def test_cli_dataset_and_understand(cli, tmp_path):
    ds = tmp_path / "ds"
    p = cli("dataset", "--env", "reacher", "--train", 300, "--val", 100, "--seed", 1, "--out", ds)
    assert p.returncode == 0, p.stderr
    p = cli("understand", "--dataset", ds, "--epochs", 1, "--batch", 100, "--anneal", "--out", tmp_path / "u",
            "--no-progress")
    assert p.returncode == 0, p.stderr
    assert torch.load(tmp_path / "u" / "best.pt", weights_only=True)["settings"]["anneal"] is True
    p = cli("understand", "--dataset", tmp_path / "nothing", "--epochs", 1, "--out", tmp_path / "v")
    assert p.returncode == 2 and error_line(p.stderr).count("\n") == 0
    assert "does not exist" in p.stderr


def test_understand_targets_give_the_policy_no_ground_truth(monkeypatch):
    """Under --targets understand the policy sees the network's guess, never the true target state."""
    from mirrorlab.evaluation import still as evaluation
    from mirrorlab.core.paths import DATA
    from mirrorlab.learning.loaders import load_policy
    from mirrorlab.learning.understanding import UnderstandingNet

    policy, ckpt = load_policy(DATA / "reacher-modular" / "last.pt")
    guess = np.array([0.11, 0.22, 0.33, 0.05], dtype=np.float32)

    class Constant(UnderstandingNet):
        def forward(self, image):
            return torch.from_numpy(guess).expand(len(image), -1)

    monkeypatch.setattr(evaluation, "_understanding_net", lambda *a: Constant(4))
    seen = []  # the target states the policy acted on, (lanes, 4) per step

    class Watched:
        obs_keys = policy.obs_keys

        def act(self, obs, deterministic=True):
            seen.append(obs["target_state"].numpy())
            return policy.act(obs, deterministic)

    result = evaluation.evaluate_poses(Watched(), "reacher", ckpt["env_kwargs"], poses=2, seed=3, max_frames=20,
                                       targets="understand")
    assert result.attempted == 2 and len(seen) > 0
    assert all(np.array_equal(row, guess) for batch in seen for row in batch)
    truth = evaluation.evaluate_poses(policy, "reacher", ckpt["env_kwargs"], poses=1, seed=3, max_frames=5)
    assert truth.traces[0] != result.traces[0][:5]  # acting on the guess moves the arm elsewhere


def test_combined_policies_refuse_understand_targets(tmp_path):
    from mirrorlab.evaluation.still import evaluate_poses
    from mirrorlab.learning.policies import build_policy
    from mirrorlab.envs import make
    from mirrorlab.learning.settings import get_preset

    env = make("reacher", obs_keys=("state", "image", "target_image"))
    policy = build_policy("combined", env.observation_space, env.action_space, get_preset("tuned"))
    env.close()
    with pytest.raises(MirrorlabError, match="reads no target state"):
        evaluate_poses(policy, "reacher", poses=1, targets="understand")


def test_target_id_shortcut_computes_the_same_features(monkeypatch):
    """The target half of the first convolution, computed once per target, changes nothing."""
    from mirrorlab.learning import networks
    from mirrorlab.learning.networks import SemiModularNet
    from mirrorlab.learning.understanding import to_float_image

    monkeypatch.setattr(networks, "conv_precision", lambda device, dtype=None: contextlib.nullcontext())
    net = SemiModularNet(6, 4, 2)
    ids = torch.tensor([3, 3, 7, 3, 7, 9])
    targets = torch.randint(0, 256, (10, 3, 40, 40), dtype=torch.uint8)
    obs = {"image": torch.randint(0, 256, (6, 3, 40, 40), dtype=torch.uint8), "target_image": targets[ids],
           "state": torch.zeros(6, 6), "target_state": torch.zeros(6, 4)}
    reference = net.pixels(to_float_image(torch.cat([obs["image"], obs["target_image"]], dim=1)))
    assert torch.allclose(net.pixel_features(obs), reference, atol=1e-5)
    assert torch.allclose(net.pixel_features({**obs, "target_id": ids}), reference, atol=1e-5)


def test_ppo_numbers_each_target_once_per_change():
    from mirrorlab.learning.ppo import PPO
    from mirrorlab.learning.settings import get_preset
    from mirrorlab.learning.policies import build_policy
    from mirrorlab.training.loop import extra_losses, make_envs, train_obs_keys

    config = get_preset("tuned", num_envs=2, rollout_steps=8, vector="sync", epochs=1, minibatch_size=8)
    envs = make_envs("reacher", 2, "sync", obs_keys=train_obs_keys("combined", config), episode_frames=5)
    policy = build_policy("combined", envs.single_observation_space, envs.single_action_space, config)
    ppo = PPO(envs, policy, config.ppo, total_frames=16, losses=extra_losses(policy, config))
    rollout = ppo.collect()
    envs.close()
    ids = rollout.obs["target_id"]  # (T=8, N=2)
    # episodes of 5 frames: a new number at frame 0 and 5 of each env, the same number in between
    assert (ids[0:5] == ids[0]).all() and (ids[5:] != ids[0]).all()
    assert len(torch.unique(ids)) == 4
    # the combined network's training observes the target state (for the auxiliary
    # read-out) but the network itself does not read it
    assert "target_state" in rollout.obs and "target_state" not in policy.obs_keys
    stats = ppo.update(rollout)
    assert stats["aux_loss"] > 0


def test_pixel_reader_pretraining_learns_and_starts_a_pixel_policy(small_dataset, tmp_path):
    from mirrorlab.envs import make
    from mirrorlab.learning.settings import get_preset
    from mirrorlab.training.graft import init_pixels
    from mirrorlab.learning.policies import build_policy
    from mirrorlab.training.runfolder import read_log
    from mirrorlab.learning.loaders import load_pixel_reader
    from mirrorlab.training.understanding_training import train_understanding

    out = train_understanding(small_dataset, tmp_path / "px", epochs=3, batch=64, lr=1e-3, progress=False,
                              network="pixels")
    rows = read_log(out / "log.csv")
    # three epochs on 600 pictures lower the training error (by about 13 %); 200 validation pictures are too
    # few for the validation error to fall reliably (it went either way between float32 and bfloat16)
    assert rows[-1]["train_mse"] < 0.95 * rows[0]["train_mse"]
    ckpt = torch.load(out / "best.pt", weights_only=True)
    assert ckpt["kind"] == "pixel-reader" and set(ckpt["val_errors_own"]) == {"forearm", "hand", "mean"}
    reader, _ = load_pixel_reader(out / "best.pt", "reacher", 40, (64, 64, 32))

    env = make("reacher", obs_keys=("state", "image", "target_image", "target_state"))
    policy = build_policy("combined", env.observation_space, env.action_space, get_preset("tuned"))
    init_pixels(policy, out / "best.pt", "reacher", 40)
    for a, b in zip(policy.net.pixels.state_dict().values(), reader.pixels.state_dict().values()):
        assert torch.equal(a, b)
    obs, _ = env.reset(seed=3)
    env.close()
    batch = {k: torch.as_tensor(v)[None] for k, v in obs.items()}
    with torch.no_grad():  # the policy's split first convolution + aux read-out = the reader's target half
        read = policy.aux_head(policy.net.pixel_features(batch))
        want = reader(batch["image"], batch["target_image"])[:, 4:]
    torch.testing.assert_close(read, want, atol=2e-2, rtol=2e-2)


def test_init_pixels_errors_are_one_line(small_dataset, tmp_path):
    from mirrorlab.training.loop import train
    from mirrorlab.learning.loaders import load_pixel_reader
    from mirrorlab.training.understanding_training import train_understanding

    with pytest.raises(MirrorlabError, match="init_pixels is for the pixel approaches"):
        train(env="reacher", approach="modular", frames=256, out=tmp_path / "m", overrides={"init_pixels": "x.pt"},
              progress=False)
    u = train_understanding(small_dataset, tmp_path / "u", epochs=1, batch=128, progress=False)
    with pytest.raises(MirrorlabError, match="is not a pixel reader"):
        load_pixel_reader(u / "best.pt", "reacher", 40, (64, 64, 32))
    px = train_understanding(small_dataset, tmp_path / "px", epochs=1, batch=128, progress=False, network="pixels")
    with pytest.raises(MirrorlabError, match="this policy needs reacher at 64"):
        load_pixel_reader(px / "best.pt", "reacher", 64, (64, 64, 32))


@pytest.mark.parametrize("capability, expected", [
    ({"avx512_f": True, "avx512_bf16": False, "amx_bf16": False}, False),  # plain AVX-512: oneDNN emulates
    ({"avx512_f": True, "avx512_bf16": True, "amx_bf16": False}, True),
    ({"avx512_f": True, "avx512_bf16": False, "amx_bf16": True}, True),
])
def test_bf16_convolutions_only_where_the_cpu_has_the_instructions(monkeypatch, capability, expected):
    """Emulated bfloat16 is about 3x slower than float32 on a CPU without the instructions."""
    from mirrorlab.learning import understanding

    monkeypatch.delenv("MIRRORLAB_BF16", raising=False)
    monkeypatch.setattr(torch._C._cpu, "_get_cpu_capability", lambda: capability)
    understanding.bf16_convolutions.cache_clear()
    try:
        assert understanding.bf16_convolutions("cpu") is expected
        monkeypatch.setenv("MIRRORLAB_BF16", "0")
        understanding.bf16_convolutions.cache_clear()
        assert understanding.bf16_convolutions("cpu") is False
        monkeypatch.setenv("MIRRORLAB_BF16", "1")  # forced on: wherever oneDNN runs bfloat16 at all
        understanding.bf16_convolutions.cache_clear()
        assert understanding.bf16_convolutions("cpu") is bool(torch.ops.mkldnn._is_mkldnn_bf16_supported())
    finally:
        understanding.bf16_convolutions.cache_clear()  # the real machine's answer for the other tests


def test_a_target_reader_reads_the_target_alone_and_grafts_a_combined_run(small_dataset, tmp_path):
    from mirrorlab.training.runfolder import read_log
    from mirrorlab.training.loop import train
    from mirrorlab.learning.loaders import load_pixel_reader
    from mirrorlab.training.understanding_training import train_understanding

    from conftest import SMALL

    out = train_understanding(small_dataset, tmp_path / "tpx", epochs=3, batch=64, lr=1e-3, progress=False,
                              network="target-pixels")
    rows = read_log(out / "log.csv")
    assert rows[-1]["train_mse"] < 0.95 * rows[0]["train_mse"]
    reader, ckpt = load_pixel_reader(out / "best.pt", "reacher", 40, (64, 64, 32))
    assert ckpt["reads"] == "target" and reader.readout.out_features == 4 and "val_errors_own" not in ckpt
    assert torch.count_nonzero(reader.pixels[0].weight[:, :3]) == 0  # trained, and still blind to its own image
    split, _ = load_split(small_dataset, "val")
    images, targets = torch.from_numpy(split.images[:8]), torch.from_numpy(split.images[8:16])
    with torch.no_grad():
        torch.testing.assert_close(reader(images, targets), reader(images.flip(0), targets))

    modular = DATA / "reacher-modular" / "last.pt"
    run = train(approach="combined", frames=512, out=tmp_path / "run", progress=False,
                overrides={**SMALL, "lr": 0.0, "epochs": 1, "init_policy": str(modular),
                           "init_pixels": str(out / "best.pt")})
    saved = torch.load(run / "last.pt", weights_only=True)["policy"]
    theirs = torch.load(modular, weights_only=True)["policy"]
    assert torch.equal(saved["net.trunk.0.weight"][:, -6:], theirs["net.trunk.0.weight"][:, :6])  # state columns
    assert torch.equal(saved["aux_head.weight"], reader.readout.weight)
    assert torch.count_nonzero(saved["net.trunk.0.weight"][:, :-6]) > 0  # the pixels now carry the target


@pytest.mark.parametrize("channels, size, maps, stride", [(64, 18, 64, 2), (64, 7, 32, 2), (16, 11, 8, 1)])
def test_the_float64_convolution_as_one_product_is_torchs(channels, size, maps, stride):
    from torch.nn import functional as F

    from mirrorlab.learning.understanding import im2col_conv2d

    g = torch.Generator().manual_seed(0)
    x = torch.rand(5, size, size, channels, generator=g, dtype=torch.float64).permute(0, 3, 1, 2)  # not contiguous
    w = torch.randn(maps, channels, 5, 5, generator=g, dtype=torch.float64)
    b = torch.randn(maps, generator=g, dtype=torch.float64)
    assert torch.allclose(im2col_conv2d(x, w, b, stride), F.conv2d(x, w, b, stride), rtol=0, atol=1e-12)


def test_target_parts_kept_between_calls_change_nothing_and_keep_only_the_batchs_targets():
    from mirrorlab.learning.networks import SemiModularNet

    net = SemiModularNet(6, 4, 2).double()
    targets = torch.randint(0, 256, (10, 3, 40, 40), dtype=torch.uint8)

    def obs(ids):
        ids = torch.tensor(ids)
        return {"image": torch.randint(0, 256, (len(ids), 3, 40, 40), dtype=torch.uint8), "target_image": targets[ids],
                "state": torch.zeros(len(ids), 6, dtype=torch.float64),
                "target_state": torch.zeros(len(ids), 4, dtype=torch.float64), "target_id": ids}

    calls = [obs([1, 2, 3]), obs([1, 2, 3]), obs([2, 3, 4])]
    fresh = [net.pixel_features(o) for o in calls]
    net.target_memo = {}
    kept = [net.pixel_features(o) for o in calls]
    assert all(torch.equal(a, b) for a, b in zip(fresh, kept))
    assert set(net.target_memo) == {2, 3, 4}


def test_understood_targets_share_the_guesses_of_one_network_and_not_of_another():
    from mirrorlab.envs import make
    from mirrorlab.learning.understanding import UnderstandingNet, UnderstoodTargets, shared_guesses

    torch.manual_seed(0)
    net, other = UnderstandingNet(4), UnderstandingNet(4)
    copy = UnderstandingNet(4)
    copy.load_state_dict(net.state_dict())
    reads = []
    read = copy.forward
    copy.forward = lambda image: reads.append(len(image)) or read(image)  # counts the pictures it reads
    assert shared_guesses(copy) is shared_guesses(net) and shared_guesses(other) is not shared_guesses(net)
    wrapped = [UnderstoodTargets(make("reacher", obs_keys=("state", "target_image")), n, guesses=shared_guesses(n))
               for n in (net, copy)]
    first, _ = wrapped[0].reset(seed=4)
    second, _ = wrapped[1].reset(seed=4)  # the same target picture: read by the first already
    assert reads == [] and np.array_equal(first["target_state"], second["target_state"])
    wrapped[1].reset(seed=5)  # a new one
    assert reads == [1]
    for w in wrapped:
        w.close()


def test_a_reader_of_other_features_than_the_policys_is_one_line():
    """The torso's reader of the human reads key points (12 numbers); a policy on joint angles (6) cannot act on
    them: refused when the env is made, naming both and the fix."""
    from mirrorlab import envs as mirror_envs
    from mirrorlab.learning.loaders import load_understanding
    from mirrorlab.learning.understanding import UnderstoodTargets

    net, _ = load_understanding(DATA / "humanoid-human-understanding" / "best.pt", env="humanoid")
    base = mirror_envs.make("humanoid", obs_keys=("state", "target_image"), features="joint_angles")
    with pytest.raises(MirrorlabError, match=r"reads 12 numbers .* target is 6 \(joint_angles of humanoid\): give a "
                                             r"reader trained on labels of the same features"):
        UnderstoodTargets(base, net)
    base.close()
