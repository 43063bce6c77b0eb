"""The ``train`` command: PPO on a mirror environment, with logs, periodic tests and checkpoints.

The story of :func:`train`: take the run's checked spec (:class:`mirrorlab.training.spec.RunSpec`: the
env's agent, the settings, a preset and overrides, :mod:`mirrorlab.learning.settings`); open the run folder
(:class:`mirrorlab.training.runfolder.RunFolder`: run.json, log.csv, last.pt to resume from, best.pt); build
the training envs with the run's curriculum (:mod:`mirrorlab.training.curricula`) and the policy
(:func:`mirrorlab.learning.policies.build_policy`), started from other runs' weights where the settings say so
(:mod:`mirrorlab.training.graft`); hand PPO the extra losses of the extensions in use (the auxiliary read-out,
:mod:`mirrorlab.learning.auxiliary`; the teacher, :mod:`mirrorlab.training.kickstart`); then after every update
log a row and save ``last.pt``, and every ``test_every`` frames run the periodic test, which keeps the best
checkpoint as ``best.pt``.
"""
from __future__ import annotations

import math
import resource
import time
from pathlib import Path

import gymnasium as gym
import numpy as np
import torch
from gymnasium.vector import AutoresetMode
from tqdm import tqdm

from mirrorlab import envs as mirror_envs
from mirrorlab.core.checkpoint import FORMAT, VERSION, command_line, git_commit
from mirrorlab.core.errors import unknown_name
from mirrorlab.envs.moving import training_env_kwargs
from mirrorlab.evaluation.still import evaluate_poses
from mirrorlab.training.periodic import tracking_test
from mirrorlab.learning.auxiliary import HEAD, AuxTargetLoss
from mirrorlab.learning.networks import PixelPolicyNet
from mirrorlab.learning.policies import build_policy
from mirrorlab.learning.ppo import PPO, Policy, act_on
from mirrorlab.learning.settings import Settings
from mirrorlab.training.curricula import training_wrappers
from mirrorlab.training.graft import init_pixels, scale_action_mean, start_from
from mirrorlab.training.kickstart import TeacherLoss, load_teacher
from mirrorlab.training.runfolder import RunFolder
from mirrorlab.training.spec import APPROACHES, RunSpec

LOG_COLUMNS = [
    "frames", "updates", "time_s", "episode_reward_mean", "episode_reward_std", "episodes",
    "policy_loss", "value_loss", "approx_kl", "clip_fraction", "std", "lr", "steps_per_s", "test_score",
    "aux_loss", "test_poses_reached", "cpu_s", "teacher_loss", "test_tracking_under", "test_tracking_lag",
]
VECTOR_MODES = ("async", "sync")
"""how the training envs run (the ``vector`` setting): one process each, or all in this one"""
TEST_SEED = 10_000
"""seed of the periodic test's episodes and poses (fixed, so scores compare across the run;
never an evaluation seed of the results)"""


def device() -> torch.device:
    """The GPU when torch sees one, else the CPU."""
    return torch.device("cuda" if torch.cuda.is_available() else "cpu")


def cpu_seconds() -> float:
    """CPU time (user + system, s) of this process and its finished children (async env workers)."""
    own, children = resource.getrusage(resource.RUSAGE_SELF), resource.getrusage(resource.RUSAGE_CHILDREN)
    return own.ru_utime + own.ru_stime + children.ru_utime + children.ru_stime


def make_envs(env: str, num_envs: int, vector: str = "sync", wrappers=(), **env_kwargs):
    """``num_envs`` copies of ``env`` in a gymnasium vector env (autoreset SAME_STEP), each wrapped in
    ``wrappers`` (innermost first); seeded at reset."""
    if vector not in VECTOR_MODES:
        raise unknown_name("vector mode", vector, VECTOR_MODES)
    return gym.make_vec(mirror_envs.env_id(env), num_envs=num_envs, vectorization_mode=vector,
                        vector_kwargs={"autoreset_mode": AutoresetMode.SAME_STEP}, wrappers=list(wrappers) or None,
                        **env_kwargs)


def train_obs_keys(approach: str, settings: Settings, teacher_keys: tuple[str, ...] | None = None) -> tuple[str, ...]:
    """What training envs must observe: the network's keys, plus the target state
    when the auxiliary loss needs it, plus what the teacher reads (``teacher_keys``;
    by default a modular teacher's): acting never reads those."""
    keys = APPROACHES[approach].obs_keys
    ext = settings.extensions
    if ext.aux_target_coef > 0 and issubclass(APPROACHES[approach], PixelPolicyNet) and "target_state" not in keys:
        # only networks that do not read the target state learn to see it this way
        keys = keys + ("target_state",)
    if ext.teacher:  # the teacher, a modular policy, reads the state and the true target state
        teacher_keys = APPROACHES["modular"].obs_keys if teacher_keys is None else teacher_keys
        keys = keys + tuple(k for k in teacher_keys if k not in keys)
    return keys


@torch.no_grad()
def test_policy(policy: Policy, env: gym.Env, episodes: int, seed: int = TEST_SEED) -> float:
    """The thesis's periodic test: mean total reward over ``episodes`` episodes, mean actions."""
    totals = []
    for i in range(episodes):
        obs, _ = env.reset(seed=seed + i)
        total, done = 0.0, False
        while not done:
            obs, reward, terminated, truncated, _ = env.step(act_on(policy, obs))
            total += reward
            done = terminated or truncated
        totals.append(total)
    return float(np.mean(totals))


def extra_losses(policy: Policy, settings: Settings, teacher=None, device="cpu") -> tuple:
    """The extensions' loss terms PPO adds for this policy and these settings, in a fixed order: the
    auxiliary read-out (a combined network's ``aux_head``), then the teacher (``teacher``, loaded)."""
    ext, losses = settings.extensions, []
    if getattr(policy, HEAD, None) is not None and ext.aux_target_coef > 0:
        losses.append(AuxTargetLoss(getattr(policy, HEAD), ext.aux_target_coef))
    if teacher is not None and ext.teacher_coef > 0:
        losses.append(TeacherLoss(teacher, ext.teacher_coef, device, still_only=ext.teacher_still))
    return tuple(losses)


def train(spec: RunSpec | None = None, *, progress: bool = True, command: str | None = None,
          recipe: dict | None = None, **choices) -> Path:
    """Train the run ``spec`` describes with PPO; returns the run folder.

    Without a ``spec``, ``choices`` are :meth:`RunSpec.build`'s keyword arguments (``env``, ``approach``,
    ``preset``, ``frames``, ``seed``, ``out``, ``resume``, ``reward``, ``targets``, ``overrides``,
    ``features``): ``train(frames=20_480, out="runs/x", overrides={"lr": 1e-4})``. ``overrides`` replaces
    settings of the preset by name. ``features`` ("key_points" or "joint_angles") overrides what the agent's
    state and target are made of (see :class:`mirrorlab.envs.mirror.MirrorEnv`). With ``resume=True`` an
    interrupted run in ``out`` continues from ``last.pt``. ``recipe``: the task of
    :mod:`mirrorlab.results.recipes` that runs this training, recorded in run.json and in every checkpoint.
    """
    # 1. the spec, checked before any work
    if spec is None:
        spec = RunSpec.build(**choices)
    elif choices:
        raise TypeError(f"train() takes a spec or its choices, not both: {', '.join(choices)}")
    env, approach, preset, frames, seed = spec.env, spec.approach, spec.preset, spec.frames, spec.seed
    settings, env_kwargs, features = spec.settings, spec.env_kwargs, spec.features

    # 2. the run folder: a new run records its settings; a resumed one reads them from last.pt
    folder = RunFolder(spec.out, spec.resume, {"env": env, "approach": approach, "preset": preset, "seed": seed,
                                               "env_kwargs": env_kwargs})
    ckpt = folder.resumed
    if ckpt is not None:
        settings = Settings.from_flat(ckpt["ppo"])
    command = command or command_line()
    provenance = {"recipe": recipe} if recipe else {}
    record = {"env": env, "approach": approach, "preset": preset, "frames": frames, "seed": seed,
              "env_kwargs": env_kwargs, "ppo": settings.flat(), "command": command, "git_commit": git_commit(),
              **provenance}

    # 3. the envs, the policy and the losses
    torch.manual_seed(seed)
    np.random.seed(seed)
    dev = device()
    config, harness, ext, curriculum = settings.ppo, settings.harness, settings.extensions, settings.curriculum
    teacher = load_teacher(ext.teacher, env, features, env_kwargs.get("body"), ext.teacher_lead) if ext.teacher else None
    teacher_keys = teacher.obs_keys if teacher is not None else None
    # the curriculum reaches the training envs only (wrappers, and moving targets' env kwargs): the tests and the
    # evaluation rebuild their envs from env_kwargs
    envs = make_envs(env, config.num_envs, harness.vector,
                     wrappers=training_wrappers(curriculum.retry_missed, curriculum.train_episode_frames),
                     obs_keys=train_obs_keys(approach, settings, teacher_keys), **env_kwargs,
                     **training_env_kwargs(curriculum.moving, curriculum.retry_missed, curriculum.train_sequences))
    test_env = mirror_envs.make(env, obs_keys=APPROACHES[approach].obs_keys, **env_kwargs)
    policy = build_policy(approach, envs.single_observation_space, envs.single_action_space, settings).to(dev)
    if ckpt is None and ext.init_pixels:
        init_pixels(policy, ext.init_pixels, env, envs.single_observation_space["image"].shape[-1])
    if ckpt is None and ext.init_policy:
        start_from(policy, ext.init_policy, env, approach, ext.init_pixels)
        if ext.init_action_gain != 1.0:
            scale_action_mean(policy, ext.init_action_gain)
    ppo = PPO(envs, policy, config, total_frames=frames, seed=seed, device=dev,
              losses=extra_losses(policy, settings, teacher, dev))

    # 4. where a resumed run left off
    best = [-math.inf]  # the key of best.pt: [score] or [poses reached, score]
    elapsed0, cpu0 = 0.0, 0.0
    if ckpt is not None:
        policy.load_state_dict(ckpt["policy"])
        ppo.optimizer.load_state_dict(ckpt["optimizer"])
        ppo.generator.set_state(ckpt["rng"]["generator"])
        torch.set_rng_state(ckpt["rng"]["torch"])
        ppo.frames, ppo.updates = ckpt["frames"], ckpt["updates"]
        best = ckpt.get("best_key", [ckpt.get("best_test_score", -math.inf)])
        elapsed0 = ckpt.get("time_s", 0.0)
        cpu0 = ckpt.get("cpu_s", 0.0)
    ppo.reset_envs(seed + 1000 * ppo.updates)  # a resumed run starts fresh episodes, seeded by how far it got
    log = folder.start(record, LOG_COLUMNS, "frames", ppo.frames)
    git_commit_at_start = git_commit()
    start, cpu_start = time.perf_counter(), cpu_seconds()

    def checkpoint(extra: dict | None = None) -> dict:
        return {
            "format": FORMAT, "version": VERSION, "env": env, "approach": approach, "preset": preset,
            "env_kwargs": env_kwargs, "ppo": settings.flat(), "seed": seed, "total_frames": frames,
            "frames": ppo.frames, "updates": ppo.updates, "time_s": elapsed0 + time.perf_counter() - start,
            "cpu_s": cpu0 + cpu_seconds() - cpu_start,
            "policy": {k: v.detach().cpu() for k, v in policy.state_dict().items()},
            "command": command, "git_commit": git_commit_at_start, **provenance, **(extra or {}),
        }

    # 5. after every update: the periodic test when due (best.pt), last.pt, then the log's row
    bar = tqdm(total=frames, initial=min(ppo.frames, frames), unit="frame", unit_scale=True,
               disable=not progress, dynamic_ncols=True, desc=f"{env} {approach}")
    next_test = (ppo.frames // harness.test_every + 1) * harness.test_every

    def periodic_test(row: dict) -> None:
        nonlocal best
        acting = policy.cpu() if dev.type != "cpu" else policy
        score = test_policy(acting, test_env, harness.test_episodes)
        row["test_score"] = score
        if harness.test_poses:
            row["test_poses_reached"] = evaluate_poses(acting, env, env_kwargs, poses=harness.test_poses,
                                                       seed=TEST_SEED).success_rate
        if curriculum.moving is not None:  # logged only: best.pt is picked on still poses
            row.update(tracking_test(acting, env, env_kwargs))
        policy.to(dev)
        key = [row["test_poses_reached"], score] if harness.best_by == "poses" else [score]
        if key > best:
            best = key
            folder.save_best(checkpoint({"test_score": score, **({"test_poses_reached": key[0]}
                                                                 if harness.best_by == "poses" else {})}))

    def on_update(p: PPO, stats: dict) -> bool:
        nonlocal next_test
        episodes = p.finished_episodes[-4 * config.num_envs:]
        row = {
            "frames": p.frames, "updates": p.updates, "time_s": round(elapsed0 + time.perf_counter() - start, 2),
            "cpu_s": round(cpu0 + cpu_seconds() - cpu_start, 2),
            "episode_reward_mean": float(np.mean(episodes)) if episodes else "",
            "episode_reward_std": float(np.std(episodes)) if episodes else "",
            "episodes": len(p.finished_episodes), "steps_per_s": round(config.batch_size / stats["seconds"], 1),
            "lr": p.optimizer.param_groups[0]["lr"],
            **{k: stats[k] for k in ("policy_loss", "value_loss", "approx_kl", "clip_fraction", "std")},
            **{k: stats[k] for k in ("aux_loss", "teacher_loss") if k in stats and not math.isnan(stats[k])},
        }
        if p.frames >= next_test or p.frames >= frames:
            periodic_test(row)
            next_test = (p.frames // harness.test_every + 1) * harness.test_every
        folder.save_last(checkpoint({
            "optimizer": p.optimizer.state_dict(), "best_test_score": best[-1], "best_key": best,
            "rng": {"generator": p.generator.get_state(), "torch": torch.get_rng_state()},
        }))
        log.write(row)  # after the checkpoint: a logged row always has its checkpoint
        bar.update(min(p.frames, frames) - bar.n)
        bar.set_postfix(reward=f"{row['episode_reward_mean'] or 0:.3f}", steps_s=f"{row['steps_per_s']:.0f}",
                        best="/".join(f"{k:.3f}" for k in best), refresh=False)
        return True

    try:
        with folder.running("update", lambda: f"at {ppo.frames} frames"):
            ppo.learn(on_update)
    finally:
        bar.close()
        envs.close()
        test_env.close()
    return folder.path
