"""Training on moving targets: ``train --set moving=...``, the tracking network grown from a
modular policy, and the reacher-tracking recipe."""
import math

import numpy as np
import pytest
import torch

from conftest import ROOT
from mirrorlab.__main__ import main
from mirrorlab.core.errors import MirrorlabError
from mirrorlab.envs.moving import MOVING_SCHEDULE, parse_moving, training_env_kwargs
from mirrorlab.core.paths import DATA
from mirrorlab.training.runfolder import read_log
from mirrorlab.training.loop import train

STATIC = str(ROOT / "data" / "reacher-modular" / "last.pt")  # Table 8's modular reacher
SMALL = {"num_envs": 2, "rollout_steps": 256, "minibatch_size": 128, "epochs": 4, "vector": "sync",
         "test_every": 1024, "test_episodes": 1, "test_poses": 0}


@pytest.mark.parametrize("text, value", [("1", 1), ("10", 10), ("inf", math.inf), ("inf,10,1", (math.inf, 10, 1)),
                                         ("schedule", MOVING_SCHEDULE), ("none", None)])
def test_the_moving_setting_reads_a_rate_rates_or_the_schedule(text, value):
    assert parse_moving(text) == value
    kwargs = training_env_kwargs(parse_moving(text))
    assert kwargs == ({} if value is None else {"moving": value, "sequences": "train"})


@pytest.mark.parametrize("value", ["0", "-3", "1.5", "nan", "inf,0", "fast", "1,,3"])
def test_a_bad_moving_setting_is_one_line_before_any_work(value, tmp_path, capsys):
    out = tmp_path / "run"
    assert main(["train", "--env", "reacher", "--frames", "512", "--set", f"moving={value}", "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and err.startswith(f"mirrorlab: error: --set moving={value}: moving "), err
    assert "whole number of at least 1" in err and not out.exists()


def test_moving_is_refused_beside_retry_missed_and_from_python_too(tmp_path):
    with pytest.raises(MirrorlabError, match="retry_missed is for still targets"):
        train(frames=512, out=tmp_path / "x", progress=False, overrides={**SMALL, "moving": 1, "retry_missed": 0.5})
    with pytest.raises(MirrorlabError, match="give the frames per target pose"):
        train(frames=512, out=tmp_path / "y", progress=False, overrides={**SMALL, "moving": (math.inf, 0)})
    assert not (tmp_path / "x").exists() and not (tmp_path / "y").exists()


def test_moving_reaches_the_training_envs_only_and_the_log_tracks(tmp_path, monkeypatch):
    import mirrorlab.training.loop as training

    made, tested = [], []
    real, real_make = training.make_envs, training.mirror_envs.make
    monkeypatch.setattr(training, "make_envs", lambda *a, **kw: made.append(kw) or real(*a, **kw))
    monkeypatch.setattr(training.mirror_envs, "make", lambda *a, **kw: tested.append(kw) or real_make(*a, **kw))
    out = train(frames=1024, approach="tracking", out=tmp_path / "run", progress=False,
                overrides={**SMALL, "moving": MOVING_SCHEDULE})
    assert made[0]["moving"] == MOVING_SCHEDULE and made[0]["sequences"] == "train"
    # the periodic still-target test keeps still poses (best.pt compares with the static runs')
    assert tested and "moving" not in tested[0]
    ckpt = torch.load(out / "last.pt", weights_only=True)
    assert "moving" not in ckpt["env_kwargs"] and tuple(ckpt["ppo"]["moving"]) == MOVING_SCHEDULE
    row = read_log(out / "log.csv")[-1]  # the tracking test, logged at n = 1
    assert 0.0 <= row["test_tracking_under"] <= 1.0 and 0 <= row["test_tracking_lag"] <= 30


@pytest.mark.parametrize("approach", ["tracking", "tracking-history"])
def test_a_tracking_policy_grown_from_a_modular_one_acts_as_it_whatever_the_velocity(approach):
    from mirrorlab import envs as mirror_envs
    from mirrorlab.learning.networks import NETWORKS
    from mirrorlab.learning.settings import Settings
    from mirrorlab.training.graft import start_from
    from mirrorlab.learning.loaders import load_policy
    from mirrorlab.learning.policies import build_policy

    static, ckpt = load_policy(STATIC)
    env = mirror_envs.make("reacher", obs_keys=NETWORKS[approach].obs_keys)
    grown = build_policy(approach, env.observation_space, env.action_space, Settings.from_flat(ckpt["ppo"]))
    before = {k: v.clone() for k, v in grown.state_dict().items()}
    start_from(grown, STATIC, "reacher", approach)
    grown.eval()
    obs, _ = env.reset(seed=3)
    env.close()
    batch = {k: torch.as_tensor(v)[None].repeat(5, 1) for k, v in obs.items()}
    g = torch.Generator().manual_seed(0)
    batch["target_velocity"] = torch.randn(5, 4, generator=g)  # any motion: the new columns start at zero
    if "target_history" in batch:
        batch["target_history"] = torch.randn(5, 16, generator=g)
    with torch.no_grad():
        ours = grown(batch)[0]
        theirs = static({k: batch[k] for k in ("state", "target_state")})[0]
    torch.testing.assert_close(ours, theirs, rtol=0, atol=1e-6)
    assert not torch.equal(before["net.trunk.0.weight"], grown.state_dict()["net.trunk.0.weight"])
    with pytest.raises(MirrorlabError, match="other network settings"):
        small = build_policy(approach, env.observation_space, env.action_space,
                             Settings.from_flat({**ckpt["ppo"], "separate_critic": False}))
        start_from(small, STATIC, "reacher", approach)


def test_a_short_tracking_training_run_through_train_lowers_the_mean_potential_at_n_1(tmp_path):
    # train --approach tracking --set moving=1, 8k frames from scratch (the tuned preset, 4 sync envs, seed 1):
    # the mean potential at n = 1 on 2 test sequences falls against the same untrained network (measured with
    # one torch thread: 0.327 -> 0.135; seed 2 falls less, 0.328 -> 0.294, and 4k frames of seed 2 not at all)
    from mirrorlab import envs as mirror_envs
    from mirrorlab.learning.networks import TrackingNet
    from mirrorlab.learning.settings import get_preset
    from mirrorlab.evaluation.tracking import evaluate_moving
    from mirrorlab.learning.loaders import load_policy
    from mirrorlab.learning.policies import build_policy

    torch.set_num_threads(1)
    overrides = {"num_envs": 4, "vector": "sync", "test_every": 8192, "test_episodes": 1, "test_poses": 0,
                 "moving": 1}
    out = train(approach="tracking", frames=8192, seed=1, out=tmp_path / "run", progress=False, overrides=overrides)
    trained, _ = load_policy(out / "last.pt")
    env = mirror_envs.make("reacher", obs_keys=TrackingNet.obs_keys)
    torch.manual_seed(1)  # as train() seeds before it builds the network: the run's starting point
    untrained = build_policy("tracking", env.observation_space, env.action_space,
                             get_preset("tuned", **overrides)).eval()
    env.close()

    def mean_potential_at_1(policy):
        return evaluate_moving(policy, "reacher", {"reward": "velocity", "targets": "visited"}, moving=1,
                               sequences=2).summary()["mean_potential"]

    before, after = mean_potential_at_1(untrained), mean_potential_at_1(trained)
    assert after < 0.75 * before, (before, after)


def test_the_tracking_recipe_plans_from_the_modular_policy_on_moving_targets():
    from mirrorlab.results.recipes import RECIPES, check_recipes, plan
    from mirrorlab.cli.validate import ppo_settings

    check_recipes(RECIPES)
    recipe = RECIPES["reacher-tracking"]
    assert recipe.seeds == (0,) and recipe.checkpoint == "last.pt"  # Table 10 reads seed 0
    tasks = plan(only=["reacher-modular", "reacher-tracking"], runs="/nonexistent-runs")
    ids = [t.id for t in tasks]
    assert [i for i in ids if i.startswith("reacher-tracking/")] == ["reacher-tracking/seed0/policy"]
    for seed in (0,):
        task = next(t for t in tasks if t.id == f"reacher-tracking/seed{seed}/policy")
        assert task.needs == (f"reacher-modular/seed{seed}/policy",)
        assert ids.index(task.needs[0]) < ids.index(task.id)
        overrides = task.settings["overrides"]
        assert overrides["init_policy"] == f"/nonexistent-runs/reacher-modular/seed{seed}/policy/last.pt"
        # moving episodes only: on a still one the residual network's correction is zero and learns nothing
        assert task.settings["approach"] == "tracking-residual" and overrides["moving"] == (30, 10, 3, 1)
        assert overrides["teacher"] == "computed-torque"  # the reacher's controller, on every frame
        assert task.settings["reward"] == "velocity-distance" and task.settings["frames"] == 1_000_000
        assert set(overrides) <= set(ppo_settings())  # every setting is one train takes
        assert training_env_kwargs(overrides["moving"], overrides.get("retry_missed", 0.0))["moving"] == (30, 10, 3, 1)
    with pytest.raises(MirrorlabError, match="add --only reacher-modular"):
        plan(only=["reacher-tracking"], runs="/nonexistent-runs")


def test_table_10_rows_give_what_their_command_prints(capsys):
    from mirrorlab.results.table_10 import TABLE_10, TrackingRow, table_10, table_10_markdown

    reacher = ("reacher-velocity/best.pt", "reacher-modular/last.pt", "reacher-tracking/last.pt")
    others = ("humanoid-modular/best.pt", "humanoid-tracking/last.pt", "pepper-random/best.pt",
              "pepper-tracking/last.pt")
    assert {(r.checkpoint, r.moving, r.targets) for r in TABLE_10} == {
        (c, n, t) for c in reacher for n in (10, 3, 1) for t in ("ground-truth", "understand")} | {
        (c, n, "ground-truth") for c in others for n in (10, 3, 1)}
    assert all(r.sequences * r.moving * 300 <= 30_000 for r in TABLE_10)  # every row's frames bounded
    # the headline rate on 100 sequences; on understood targets every rate on 9,000 frames
    assert all(r.sequences == (100 if r.targets == "ground-truth" else 30) for r in TABLE_10 if r.moving == 1)
    [result] = table_10([TrackingRow("static", "reacher-modular/last.pt", 3, sequences=1)])
    assert result["command"] == "python -m mirrorlab evaluate data/reacher-modular/last.pt --moving 3 " \
                                "--sequences 1 --seed 1"
    assert main(result["command"].split()[3:]) == 0
    printed = dict(line.split(None, 1) for line in capsys.readouterr().out.splitlines() if line.strip())
    for key in ("fraction_under_threshold", "mean_potential", "lag_frames"):
        assert float(printed[key]) == pytest.approx(result[key]), key
    table = table_10_markdown([result])
    # the row names the controller that taught its policy (mirrorlab.results.provenance)
    assert (f"| static (kickstarted by the reacher's one-frame controller) | ground-truth | 3 | 1 | "
            f"{100 * result['fraction_under_threshold']:.1f} % |") in table


def test_a_still_only_teacher_teaches_on_still_frames_alone(tmp_path):
    from mirrorlab.training.kickstart import TeacherLoss

    class Zero(torch.nn.Module):
        obs_keys = ("state", "target_state")

        def forward(self, obs):
            return torch.zeros(len(obs["state"]), 2), torch.zeros(len(obs["state"]))

    obs = {"state": torch.zeros(4, 6), "target_state": torch.zeros(4, 4),
           "target_velocity": torch.tensor([[0.0] * 4, [0.1, 0, 0, 0], [0.0] * 4, [0, 0, 0, -0.2]])}
    mean = torch.ones(4, 2)
    assert TeacherLoss(Zero(), 1.0)(obs, mean).item() == 1.0
    still = TeacherLoss(Zero(), 1.0, still_only=True)
    assert "target_velocity" in still.keys and still(obs, mean).item() == 0.5  # 2 still frames of 4
    with pytest.raises(MirrorlabError, match="teacher_still teaches on the frames whose target is still"):
        train(frames=512, out=tmp_path / "x", progress=False,
              overrides={**SMALL, "teacher": str(DATA / "reacher-modular" / "last.pt"), "teacher_coef": 1.0,
                         "teacher_still": True})
    assert not (tmp_path / "x").exists()


def test_a_residual_tracker_stays_the_still_target_policy_on_a_still_target_through_training(tmp_path):
    """approach tracking-residual: the modular policy frozen plus a correction that a zero velocity cancels.
    After a short run taught by the reacher's controller on targets moving every frame, it acts exactly as the
    modular policy on any still target (float64), its still part's input statistics unchanged, and
    differently on a moving one; without a policy to grow from it is refused in one line."""
    from mirrorlab.learning.loaders import load_policy

    torch.set_num_threads(1)
    overrides = {**SMALL, "init_policy": STATIC, "teacher": "computed-torque", "teacher_coef": 10.0,
                 "moving": 1, "lr": 1e-3}
    out = train(approach="tracking-residual", frames=2048, seed=0, out=tmp_path / "run", progress=False,
                overrides=overrides)
    residual, _ = load_policy(out / "last.pt")
    static, _ = load_policy(STATIC)
    residual, static = residual.double().eval(), static.double().eval()
    g = torch.Generator().manual_seed(0)
    s, t = torch.randn(64, 6, generator=g, dtype=torch.float64), torch.randn(64, 4, generator=g, dtype=torch.float64)
    with torch.no_grad():
        still = residual({"state": s, "target_state": t, "target_velocity": torch.zeros(64, 4, dtype=torch.float64)})[0]
        moving = residual({"state": s, "target_state": t,
                           "target_velocity": 0.01 * torch.randn(64, 4, generator=g, dtype=torch.float64)})[0]
        theirs = static({"state": s, "target_state": t})[0]
    torch.testing.assert_close(still, theirs, rtol=0, atol=1e-12)
    assert (moving - theirs).abs().max() > 1e-4
    for key in ("mean", "var"):
        assert torch.equal(getattr(residual.norms["state"], key), getattr(static.norms["state"], key))
    with pytest.raises(MirrorlabError, match="tracking-residual grows from a still-target policy"):
        train(approach="tracking-residual", frames=512, out=tmp_path / "x", progress=False, overrides=SMALL)
    assert not (tmp_path / "x").exists()


@pytest.mark.parametrize("agent, static", [("reacher", "reacher-modular/last.pt"), ("pepper", "pepper-random/best.pt")])
def test_each_shipped_residual_tracker_is_its_still_target_policy_on_a_still_target(agent, static):
    """The shipped reacher and Pepper trackers (tracking-residual) hold the still-target policies they grew from:
    on any still target they act exactly as those (float64; Pepper's with its mean zero at the target), so their
    still-pose counts are those policies' own."""
    from mirrorlab.learning.loaders import load_policy

    tracker, ckpt = load_policy(DATA / f"{agent}-tracking" / "last.pt")
    still, _ = load_policy(DATA / static)
    assert ckpt["approach"] == "tracking-residual"
    tracker, still = tracker.double().eval(), still.double().eval()
    state_dim, target_dim = tracker.norms["state"].mean.shape[0], tracker.norms["target_state"].mean.shape[0]
    g = torch.Generator().manual_seed(1)
    s = torch.randn(32, state_dim, generator=g, dtype=torch.float64) * 0.3
    t = torch.randn(32, target_dim, generator=g, dtype=torch.float64) * 0.3
    with torch.no_grad():
        ours = tracker({"state": s, "target_state": t, "target_velocity": torch.zeros_like(t)})[0]
        moving = tracker({"state": s, "target_state": t, "target_velocity": 0.02 + torch.zeros_like(t)})[0]
        theirs = still({"state": s, "target_state": t})[0]
    torch.testing.assert_close(ours, theirs, rtol=0, atol=1e-12)
    assert (moving - theirs).abs().max() > 1e-3  # the correction is there on a moving target
