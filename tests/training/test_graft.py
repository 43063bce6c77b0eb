"""Pixel networks started as a trained modular one (mirrorlab.training.graft)."""
import pytest
import torch

from mirrorlab import envs as mirror_envs
from mirrorlab.core.errors import MirrorlabError
from mirrorlab.learning.networks import APPROACHES
from mirrorlab.core.paths import DATA
from mirrorlab.learning.ppo import obs_to_tensors
from mirrorlab.learning.settings import Settings
from mirrorlab.training.graft import start_from
from mirrorlab.learning.loaders import load_policy
from mirrorlab.learning.policies import build_policy

MODULAR = DATA / "reacher-modular" / "last.pt"


def semi_modular(**settings):
    """A fresh semi-modular policy with the shipped modular run's settings (but for ``settings``)."""
    _, ckpt = load_policy(MODULAR)
    env = mirror_envs.make("reacher", obs_keys=APPROACHES["semi-modular"].obs_keys, **ckpt["env_kwargs"])
    policy = build_policy("semi-modular", env.observation_space, env.action_space,
                          Settings.from_flat({**ckpt["ppo"], **settings}))
    return policy, env


def test_a_grafted_semi_modular_policy_acts_exactly_as_its_modular_start():
    torch.manual_seed(0)
    modular, _ = load_policy(MODULAR)
    semi, env = semi_modular()
    fresh = [v.clone() for v in semi.state_dict().values()]
    start_from(semi, MODULAR, "reacher", "semi-modular")
    semi.eval()
    assert any(not torch.equal(a, b) for a, b in zip(fresh, semi.state_dict().values()))
    obs, _ = env.reset(seed=3)
    for _ in range(100):  # a closed loop: the pictures change every frame, the actions must not differ
        x = obs_to_tensors({k: v[None] for k, v in obs.items()}, semi.obs_keys, "cpu")
        action, value = semi.act(x, True), semi.net(semi.normalise(x))[1]
        mx = {k: x[k] for k in modular.obs_keys}
        # the same function; only float rounding may differ (a matrix product over 134 inputs, 128 of them
        # times zero, need not sum in the same order as one over 6 on every CPU)
        torch.testing.assert_close(action, modular.act(mx, True), rtol=0, atol=1e-5)
        torch.testing.assert_close(value, modular.net(modular.normalise(mx))[1], rtol=0, atol=1e-5)
        obs, *_ = env.step(action[0].numpy())
    env.close()
    pixel_dim = semi.net.pixel_dim
    assert torch.count_nonzero(semi.net.trunk[0].weight[:, :pixel_dim]) == 0
    assert torch.equal(semi.log_std, modular.log_std)


def test_the_gradient_reaches_a_grafted_networks_pixel_columns():
    semi, env = semi_modular()
    start_from(semi, MODULAR, "reacher", "semi-modular")
    obs, _ = env.reset(seed=1)
    env.close()
    x = obs_to_tensors({k: v[None] for k, v in obs.items()}, semi.obs_keys, "cpu")
    mean, value = semi.net(semi.normalise(x))
    (mean.square().sum() + value.square().sum()).backward()
    pixel_columns = semi.net.trunk[0].weight.grad[:, :semi.net.pixel_dim]
    assert pixel_columns.abs().sum() > 0  # so training can make the pictures count
    assert semi.net.pixels[0].weight.grad.abs().sum() == 0  # the convolutions only once those columns do


def test_a_modular_start_with_other_network_settings_is_a_one_line_error():
    semi, env = semi_modular(hidden=64)
    env.close()
    with pytest.raises(MirrorlabError, match="start from a modular run of the same agent and hidden") as e:
        start_from(semi, MODULAR, "reacher", "semi-modular")
    assert "\n" not in str(e.value)
    semi, env = semi_modular(separate_critic=False)
    env.close()
    with pytest.raises(MirrorlabError, match="other network settings .*critic_trunk"):
        start_from(semi, MODULAR, "reacher", "semi-modular")


def test_a_grafted_combined_policy_acts_as_the_modular_one_on_its_readers_guess():
    torch.manual_seed(0)
    modular, ckpt = load_policy(MODULAR)
    env = mirror_envs.make("reacher", obs_keys=APPROACHES["combined"].obs_keys, **ckpt["env_kwargs"])
    combined = build_policy("combined", env.observation_space, env.action_space, Settings.from_flat(ckpt["ppo"]))
    with torch.no_grad():  # a reader of the target alone (random weights will do: the graft is exact for any)
        combined.net.pixels[0].weight[:, :3] = 0.0
        combined.aux_head.weight.mul_(0.1)  # keep its guesses within the modular policy's normalised range
    start_from(combined, MODULAR, "reacher", "combined", init_pixels="a reader")
    combined.eval()
    obs, _ = env.reset(seed=3)
    for _ in range(50):
        x = obs_to_tensors({k: v[None] for k, v in obs.items()}, combined.obs_keys, "cpu")
        with torch.no_grad():
            guess = combined.aux_head(combined.net.pixel_features(x))  # (1, 4) metres
        mx = {"state": x["state"], "target_state": guess}
        action = combined.act(x, True)
        torch.testing.assert_close(action, modular.act(mx, True), rtol=0, atol=1e-4)
        torch.testing.assert_close(combined.net(combined.normalise(x))[1],
                                   modular.net(modular.normalise(mx))[1], rtol=0, atol=1e-4)
        obs, *_ = env.step(action[0].numpy())
    env.close()
    assert "norms.target_state.mean" not in combined.state_dict()  # it observes no target state
    assert torch.equal(combined.net.trunk[0].weight[:, -6:], modular.net.trunk[0].weight[:, :6])


def test_a_pixel_run_starts_from_its_own_approach_or_a_modular_one():
    semi, env = semi_modular()
    env.close()
    with pytest.raises(MirrorlabError, match="is a combined run: a semi-modular run starts from one of its own"):
        start_from(semi, DATA / "reacher-combined" / "best.pt", "reacher", "semi-modular")
    combined, _ = load_policy(DATA / "reacher-combined" / "best.pt")
    with pytest.raises(MirrorlabError, match="a combined run starts from one only through a pixel reader .*"
                                             "target-pixels"):
        start_from(combined, MODULAR, "reacher", "combined")  # no init_pixels: nothing would read the target
    semi_ckpt = DATA / "reacher-semi-modular" / "best.pt"
    loaded, _ = load_policy(semi_ckpt)
    start_from(semi, semi_ckpt, "reacher", "semi-modular")  # its own approach: a plain fine-tune's start
    for (k, a), b in zip(semi.state_dict().items(), loaded.state_dict().values()):
        assert torch.equal(a, b), k


def test_train_starts_a_semi_modular_run_from_a_modular_checkpoint(tmp_path):
    from mirrorlab.training.loop import train

    from conftest import SMALL

    # lr 0: what the run saves is what it started from: the modular weights, grown
    run = train(approach="semi-modular", frames=512, out=tmp_path / "run", progress=False,
                overrides={**SMALL, "lr": 0.0, "epochs": 1, "init_policy": str(MODULAR)})
    saved = torch.load(run / "last.pt", weights_only=True)
    modular = torch.load(MODULAR, weights_only=True)["policy"]
    assert saved["ppo"]["init_policy"] == str(MODULAR)
    assert torch.equal(saved["policy"]["net.trunk.0.weight"][:, -10:], modular["net.trunk.0.weight"])
    assert torch.equal(saved["policy"]["net.mean.weight"], modular["net.mean.weight"])


def test_init_action_gain_scales_the_started_policys_mean_and_keeps_it_zero_at_the_target():
    """Pepper's still-target policy grown into a tracker, its mean ten times larger: exactly ten times, and
    still zero where the target is."""
    from mirrorlab.training.graft import scale_action_mean
    from mirrorlab.training.loop import APPROACHES as EVERY_APPROACH
    from mirrorlab.learning.zero_at_target import at_target

    start = DATA / "pepper-random" / "best.pt"
    static, ckpt = load_policy(start)
    env = mirror_envs.make("pepper", obs_keys=EVERY_APPROACH["tracking"].obs_keys, **ckpt["env_kwargs"])
    tracker = build_policy("tracking", env.observation_space, env.action_space, Settings.from_flat(ckpt["ppo"]))
    start_from(tracker, start, "pepper", "tracking")
    obs, _ = env.reset(seed=4)
    env.close()
    x = obs_to_tensors({k: v[None] for k, v in obs.items()}, tracker.obs_keys, "cpu")
    before = tracker.act(x, True)
    scale_action_mean(tracker, 10.0)
    torch.testing.assert_close(tracker.act(x, True), 10 * before, rtol=1e-5, atol=1e-6)
    assert before.abs().max() > 1e-3  # a target away from the start: a mean to scale
    torch.testing.assert_close(tracker.act(at_target(x), True), torch.zeros_like(before), rtol=0, atol=1e-6)


def test_init_action_gain_without_a_start_is_a_one_line_error(tmp_path):
    from mirrorlab.training.loop import train

    with pytest.raises(MirrorlabError, match="init_action_gain scales the policy a run starts from"):
        train(frames=1024, out=tmp_path / "run", progress=False, overrides={"init_action_gain": 10.0})
