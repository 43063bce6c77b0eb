"""The ``train`` command: PPO on a mirror environment with logs, tests and checkpoints.

A run folder holds:

- ``log.csv``: one row per PPO update (columns in :data:`LOG_COLUMNS`);
- ``last.pt``: the latest checkpoint, written after every update (for ``--resume``);
- ``best.pt``: the checkpoint with the best periodic test (the thesis's test: mean
  episode reward over ``test_episodes`` episodes, mean actions; or, with
  ``best_by="poses"``, the most periodic test poses reached);
- ``run.json``: the run's settings and the command that started it.

Everything is written atomically; Ctrl-C or a kill loses at most the update
in progress, and ``--resume`` carries on from ``last.pt``.
"""
from __future__ import annotations

import csv
import io
import json
import math
import os
import time
from dataclasses import asdict
from pathlib import Path

import gymnasium as gym
import numpy as np
import torch
from gymnasium.vector import AutoresetMode

from mirrorlab import envs as mirror_envs
from mirrorlab.checkpoint import (FORMAT, VERSION, atomic_save, atomic_write_text, command_line, git_commit,
                                  load_checkpoint)
from mirrorlab.envs.mirror import FEATURES
from mirrorlab.errors import MirrorlabError, unknown_name
from mirrorlab.evaluation import evaluate_poses
from mirrorlab.moving import tracking_test, training_env_kwargs
from mirrorlab.networks import NETWORKS, PixelPolicyNet, make_network

APPROACHES = NETWORKS
"""every approach ``train`` builds (the thesis's three and mirrorlab's tracking network)"""
from mirrorlab.ppo import PPO, Policy, PPOConfig, act_on, get_preset
from mirrorlab.rewards import get_reward

LOG_COLUMNS = [
    "frames", "updates", "time_s", "episode_reward_mean", "episode_reward_std", "episodes",
    "policy_loss", "value_loss", "approx_kl", "clip_fraction", "std", "lr", "steps_per_s", "test_score",
    "aux_loss", "test_poses_reached", "cpu_s", "teacher_loss", "test_tracking_under", "test_tracking_lag",
]
BEST_BY = ("score", "poses")
"""what can pick best.pt (``PPOConfig.best_by``)"""
VECTOR_MODES = ("async", "sync")
"""how the training envs run (``PPOConfig.vector``): one process each, or all in this one"""
TEST_SEED = 10_000
"""seed of the periodic test's episodes and poses (fixed, so scores compare across the run;
never an evaluation seed of the results)"""


def device() -> torch.device:
    """The GPU when torch sees one, else the CPU."""
    return torch.device("cuda" if torch.cuda.is_available() else "cpu")


def make_envs(env: str, num_envs: int, vector: str = "sync", **env_kwargs):
    """``num_envs`` copies of ``env`` in a gymnasium vector env (autoreset SAME_STEP); seeded at reset."""
    if vector not in VECTOR_MODES:
        raise unknown_name("vector mode", vector, VECTOR_MODES)
    return gym.make_vec(mirror_envs.env_id(env), num_envs=num_envs, vectorization_mode=vector,
                        vector_kwargs={"autoreset_mode": AutoresetMode.SAME_STEP}, **env_kwargs)


def build_policy(approach: str, obs_space, action_space, config: PPOConfig) -> Policy:
    """The approach's network wrapped with the action distribution of ``config``."""
    net = make_network(approach, obs_space, action_space, hidden=config.hidden,
                       separate_critic=config.separate_critic, ortho_init=config.ortho_init)
    norm_shapes = None
    if config.obs_norm:
        norm_shapes = {k: obs_space[k].shape for k in net.obs_keys if obs_space[k].dtype != np.uint8}
    aux_dim = 0
    if config.aux_target_coef > 0 and isinstance(net, PixelPolicyNet) and not net.use_target_state:
        aux_dim = obs_space["state"].shape[0] - action_space.shape[0]  # the target state's size
    return Policy(net, action_space.shape[0], config.std_start, config.learned_std, norm_shapes, aux_dim,
                  target_offset=config.target_offset, zero_at_target=config.zero_at_target)


def init_pixels(policy: Policy, path: str | Path, env: str, image_size: int) -> None:
    """Start a pixel policy's convolutions (and the combined network's auxiliary read-out)
    from a pretrained :class:`mirrorlab.understanding.PixelReader` (``understand --network pixels``)."""
    from mirrorlab.understand import load_pixel_reader

    net = policy.net
    maps = tuple(m.out_channels for m in net.pixels if isinstance(m, torch.nn.Conv2d))
    reader, _ = load_pixel_reader(path, env, image_size, maps)
    net.pixels.load_state_dict(reader.pixels.state_dict())
    if policy.aux_head is not None:  # the reader's last feature_dim outputs read the target pose
        f = policy.aux_head.out_features
        with torch.no_grad():
            policy.aux_head.weight.copy_(reader.readout.weight[-f:])
            policy.aux_head.bias.copy_(reader.readout.bias[-f:])


def train_obs_keys(approach: str, config: PPOConfig, teacher_keys: tuple[str, ...] | None = None) -> tuple[str, ...]:
    """What training envs must observe: the network's keys, plus the target state
    when the auxiliary loss needs it, plus what the teacher reads (``teacher_keys``;
    by default a modular teacher's): acting never reads those."""
    keys = APPROACHES[approach].obs_keys
    if config.aux_target_coef > 0 and issubclass(APPROACHES[approach], PixelPolicyNet) and "target_state" not in keys:
        # only networks that do not read the target state learn to see it this way
        keys = keys + ("target_state",)
    if config.teacher:  # the teacher, a modular policy, reads the state and the true target state
        teacher_keys = APPROACHES["modular"].obs_keys if teacher_keys is None else teacher_keys
        keys = keys + tuple(k for k in teacher_keys if k not in keys)
    return keys


class JointSpaceTeacher(torch.nn.Module):
    """A teacher trained with ``features="joint_angles"`` (its state: joint angles and
    speeds; its target: the target's joint angles), teaching a student whose state is
    made of key points. It reads the student env's privileged keys
    (:data:`mirrorlab.envs.mirror.PRIVILEGED_KEYS`), which hold exactly those numbers.

    Learning by cheating (Chen et al. 2019): the teacher sees what the body knows
    about itself and what the mirror knows about the target; the student learns to act
    the same from what it will have at test time.
    """

    obs_keys = ("joint_state", "target_joints")

    def __init__(self, policy: Policy):
        super().__init__()
        self.policy = policy

    def forward(self, obs: dict[str, torch.Tensor], **kwargs):
        out = self.policy({"state": obs["joint_state"], "target_state": obs["target_joints"]}, **kwargs)
        # the action the teacher takes, as the env clips it: far from its target the joint-space teacher's
        # means are bang-bang torques up to 5 units that the env executes as 1, and an MSE on the raw
        # values (measured: teacher losses of 0.2-2.9, not falling) would pull the student towards numbers
        # that mean nothing more than full torque
        return (out[0].clamp(-1.0, 1.0), *out[1:])


def env_features(env: str, env_kwargs: dict) -> str:
    """What a run's state is made of: its ``features`` override, else the agent's own."""
    return env_kwargs.get("features") or mirror_envs.get_agent(env).features


def load_teacher(path: str | Path, env: str, features: str | None = None) -> torch.nn.Module:
    """The teacher of ``PPOConfig.teacher``: a state-only policy trained on ``env``,
    on the student's features (a plain :class:`Policy`) or, for a key-point student,
    on joint angles (wrapped in :class:`JointSpaceTeacher`)."""
    teacher, ckpt = load_policy(path, {"env": env})
    if issubclass(APPROACHES[ckpt["approach"]], PixelPolicyNet):
        raise MirrorlabError(f"teacher {path} is a {ckpt['approach']} policy: a teacher must read states, not "
                             f"images; pass a modular run's checkpoint")
    for p in teacher.parameters():
        p.requires_grad_(False)
    theirs, ours = env_features(env, ckpt["env_kwargs"]), env_features(env, {"features": features})
    if theirs == ours:
        return teacher
    if theirs == "joint_angles":
        return JointSpaceTeacher(teacher)
    raise MirrorlabError(f"teacher {path} acts on {theirs} and this run on {ours}: a teacher must use this run's "
                         f"features or joint angles")


def load_weights(policy: Policy, ckpt: dict, path) -> None:
    """Put a ``train`` checkpoint's weights into ``policy``; a mismatch is a one-line error."""
    try:
        policy.load_state_dict(ckpt["policy"])
    except RuntimeError as e:
        raise MirrorlabError(f"checkpoint {path} does not fit the {ckpt['approach']} network "
                             f"({str(e).splitlines()[0][:100]}): use one trained with the same network settings") from None


def start_from(policy: Policy, path: str | Path, env: str, approach: str, init_pixels: str = "") -> None:
    """Put ``init_policy``'s weights into a new run's ``policy``: a checkpoint of the same
    env and approach (a fine-tune), or a modular one grafted in (:mod:`mirrorlab.graft`):
    a semi-modular or tracking run starts as the modular policy; a combined run, which is not told
    the target state, starts as the modular policy acting on what its pixel reader
    (``init_pixels``, already loaded into ``policy``) reads from the target image."""
    start = load_checkpoint(path, {"env": env})
    if start["approach"] == approach:
        load_weights(policy, start, path)
    elif start["approach"] == "modular" and approach == "semi-modular":
        from mirrorlab.graft import graft_coordination

        graft_coordination(policy, start, path)
    elif start["approach"] == "modular" and approach == "tracking":
        from mirrorlab.graft import graft_tracking

        graft_tracking(policy, start, path)
    elif start["approach"] == "modular" and approach == "combined":
        from mirrorlab.graft import graft_readout

        if not init_pixels or policy.aux_head is None:
            raise MirrorlabError(f"init_policy {path} is a modular run: a combined run starts from one only through "
                                 f"a pixel reader that sees the target (add --set init_pixels=READER/best.pt, made "
                                 f"by `understand --network target-pixels`, and keep aux_target_coef above 0)")
        graft_readout(policy, start, path)
    else:
        raise MirrorlabError(f"init_policy {path} is a {start['approach']} run: a {approach} run starts from one "
                             f"of its own approach (or, semi-modular, combined and tracking, from a modular one)")


def load_policy(path, expect: dict | None = None) -> tuple[Policy, dict]:
    """(policy, checkpoint) from a checkpoint file, ready to act on the CPU."""
    ckpt = load_checkpoint(path, expect)
    if ckpt.get("kind", "policy") != "policy":
        raise MirrorlabError(f"checkpoint {path} is an {ckpt['kind']} network, not a policy: pass a `train` run's "
                             f"best.pt (use it with evaluate --understanding)")
    config = PPOConfig(**ckpt["ppo"])
    env = mirror_envs.make(ckpt["env"], obs_keys=APPROACHES[ckpt["approach"]].obs_keys, **ckpt["env_kwargs"])
    try:
        policy = build_policy(ckpt["approach"], env.observation_space, env.action_space, config)
    finally:
        env.close()
    load_weights(policy, ckpt, path)
    policy.eval()
    return policy, ckpt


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


def cpu_seconds() -> float:
    """CPU time (user + system, s) of this process and its finished children (async env workers)."""
    import resource

    own, children = resource.getrusage(resource.RUSAGE_SELF), resource.getrusage(resource.RUSAGE_CHILDREN)
    return own.ru_utime + own.ru_stime + children.ru_utime + children.ru_stime


def read_log(path: str | Path) -> list[dict]:
    """The rows of a ``log.csv`` as dicts of floats (empty cells become NaN)."""
    with open(path, newline="") as f:
        rows = list(csv.DictReader(f))
    return [{k: (float(v) if v not in ("", None) else math.nan) for k, v in r.items()} for r in rows]


class RunLog:
    """``log.csv``, appended row by row and flushed, so a crash keeps every finished row.

    ``key`` is the column that counts progress ("frames" for PPO, "epoch" for
    the understanding network); resuming with ``keep_until`` drops the rows
    past the checkpoint (and a half-written last line).
    """

    def __init__(self, path: Path, keep_until: int | None = None, columns: list[str] = LOG_COLUMNS,
                 key: str = "frames"):
        self.path = path
        self.columns = columns
        if keep_until is not None and path.exists():
            buf = io.StringIO()
            w = csv.DictWriter(buf, columns)
            w.writeheader()
            with open(path, newline="") as f:
                for row in csv.DictReader(f):
                    try:
                        if None not in row.values() and int(float(row[key])) <= keep_until:
                            w.writerow(row)
                    except (ValueError, TypeError):
                        break
            atomic_write_text(path, buf.getvalue())
        elif not path.exists():
            atomic_write_text(path, ",".join(columns) + "\n")
        self._file = open(path, "a", newline="")
        self._writer = csv.DictWriter(self._file, columns)

    def write(self, row: dict) -> None:
        self._writer.writerow({k: row.get(k, "") for k in self.columns})
        self._file.flush()
        os.fsync(self._file.fileno())

    def close(self) -> None:
        self._file.close()


def train(env: str = "reacher", approach: str = "modular", preset: str = "tuned", frames: int = 1_000_000,
          seed: int = 0, out: str | Path = "runs/reacher", resume: bool = False, reward: str = "velocity",
          targets: str = "visited", overrides: dict | None = None, progress: bool = True,
          command: str | None = None, features: str | None = None, recipe: dict | None = None) -> Path:
    """Train ``approach`` on ``env`` with PPO; returns the run folder.

    ``overrides`` replaces fields of the preset (``{"lr": 1e-4}``). ``features``
    ("key_points" or "joint_angles") overrides what the agent's state and target
    are made of (see :class:`mirrorlab.envs.mirror.MirrorEnv`). With
    ``resume=True`` an interrupted run in ``out`` continues from ``last.pt``.
    ``recipe``: the task of :mod:`mirrorlab.recipes` that runs this training, recorded in
    run.json and in every checkpoint.
    """
    from tqdm import tqdm

    out = Path(out)
    mirror_envs.env_id(env)  # one-line error for an unknown env, before any work
    if approach not in APPROACHES:
        raise unknown_name("approach", approach, APPROACHES)
    config = get_preset(preset, **(overrides or {}))
    if config.best_by not in BEST_BY:
        raise unknown_name("best_by", config.best_by, BEST_BY)
    if config.best_by == "poses" and not config.test_poses:
        raise MirrorlabError("best_by=poses needs periodic test poses: set test_poses to a positive number")
    # the curricula reach the envs only after run.json is written: check them here, by the options' names
    if config.train_episode_frames < 0:
        raise MirrorlabError(f"train_episode_frames {config.train_episode_frames} must be a positive number of "
                             f"frames, or 0 for the env's own episode length")
    if not 0.0 <= config.retry_missed < 1.0:
        raise MirrorlabError(f"retry_missed {config.retry_missed} must be a probability in [0, 1)")
    training_env_kwargs(config.moving, config.retry_missed)  # moving targets: a bad rate is a one-line error
    if config.init_pixels and not issubclass(APPROACHES[approach], PixelPolicyNet):
        raise MirrorlabError(f"init_pixels is for the pixel approaches (semi-modular, combined): the {approach} "
                             f"network has no convolutions")
    if config.teacher_coef > 0 and not config.teacher:
        raise MirrorlabError("teacher_coef needs a teacher: add --set teacher=PATH (a modular run's checkpoint)")
    if config.teacher and config.teacher_coef <= 0:
        raise MirrorlabError("a teacher needs a weight: add --set teacher_coef=1 (or another positive number)")
    env_kwargs = {"reward": reward, "targets": targets}
    if features:  # only when given, so that older runs' env_kwargs (and --resume checks) stay as they were
        if features not in FEATURES:
            raise unknown_name("features", features, FEATURES)
        env_kwargs["features"] = features
    get_reward(reward)  # one-line error for an unknown reward, before any work
    if frames <= 0:
        raise MirrorlabError(f"--frames {frames} must be a positive number of frames")

    last_path, best_path = out / "last.pt", out / "best.pt"
    ckpt = None
    if resume:
        if not last_path.exists():
            raise MirrorlabError(f"cannot resume: {last_path} does not exist (start the run without --resume)")
        ckpt = load_checkpoint(last_path, {"env": env, "approach": approach, "preset": preset, "seed": seed,
                                           "env_kwargs": env_kwargs})
        config = PPOConfig(**ckpt["ppo"])
    elif last_path.exists():
        raise MirrorlabError(f"{out} already holds a run: add --resume to continue it, or choose another --out")
    out.mkdir(parents=True, exist_ok=True)
    command = command or command_line()
    if ckpt is None:
        atomic_write_text(out / "run.json", json.dumps({
            "env": env, "approach": approach, "preset": preset, "frames": frames, "seed": seed,
            "env_kwargs": env_kwargs, "ppo": asdict(config), "command": command, "git_commit": git_commit(),
            **({"recipe": recipe} if recipe else {}),
        }, indent=2) + "\n")

    torch.manual_seed(seed)
    np.random.seed(seed)
    dev = device()
    # the training curricula (retry_missed, train_episode_frames, moving) are not part of the task: they stay out of
    # env_kwargs (which the tests and the evaluation rebuild their envs from)
    curriculum = {"retry_missed": config.retry_missed} if config.retry_missed else {}
    if config.train_episode_frames:
        curriculum["episode_frames"] = config.train_episode_frames
    curriculum.update(training_env_kwargs(config.moving, config.retry_missed))
    teacher = load_teacher(config.teacher, env, features) if config.teacher else None
    teacher_keys = teacher.obs_keys if teacher is not None else None
    envs = make_envs(env, config.num_envs, config.vector, obs_keys=train_obs_keys(approach, config, teacher_keys),
                     **env_kwargs, **curriculum)
    test_env = mirror_envs.make(env, obs_keys=APPROACHES[approach].obs_keys, **env_kwargs)
    policy = build_policy(approach, envs.single_observation_space, envs.single_action_space, config).to(dev)
    if ckpt is None and config.init_pixels:
        init_pixels(policy, config.init_pixels, env, envs.single_observation_space["image"].shape[-1])
    if ckpt is None and config.init_policy:
        start_from(policy, config.init_policy, env, approach, config.init_pixels)
    ppo = PPO(envs, policy, config, total_frames=frames, seed=seed, device=dev, teacher=teacher)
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
    # a resumed run starts fresh episodes, seeded by how far it got
    ppo.reset_envs(seed + 1000 * ppo.updates)
    if ckpt is None:
        (out / "log.csv").unlink(missing_ok=True)  # a new run starts a new log (no last.pt: nothing to resume)
    log = RunLog(out / "log.csv", keep_until=ppo.frames if ckpt is not None else None)
    git_commit_at_start = git_commit()
    start, cpu_start = time.perf_counter(), cpu_seconds()

    def checkpoint(extra: dict | None = None) -> dict:
        return {
            "format": FORMAT, "version": VERSION, "env": env, "approach": approach, "preset": preset,
            "env_kwargs": env_kwargs, "ppo": asdict(config), "seed": seed, "total_frames": frames,
            "frames": ppo.frames, "updates": ppo.updates, "time_s": elapsed0 + time.perf_counter() - start,
            "cpu_s": cpu0 + cpu_seconds() - cpu_start,
            "policy": {k: v.detach().cpu() for k, v in policy.state_dict().items()},
            "command": command, "git_commit": git_commit_at_start, **({"recipe": recipe} if recipe else {}),
            **(extra or {}),
        }

    bar = tqdm(total=frames, initial=min(ppo.frames, frames), unit="frame", unit_scale=True,
               disable=not progress, dynamic_ncols=True, desc=f"{env} {approach}")
    next_test = (ppo.frames // config.test_every + 1) * config.test_every

    def on_update(p: PPO, stats: dict) -> bool:
        episodes = p.finished_episodes[-4 * config.num_envs:]
        row = {
            "frames": p.frames, "updates": p.updates, "time_s": round(elapsed0 + time.perf_counter() - start, 2),
            "cpu_s": round(cpu0 + cpu_seconds() - cpu_start, 2),
            "episode_reward_mean": float(np.mean(episodes)) if episodes else "",
            "episode_reward_std": float(np.std(episodes)) if episodes else "",
            "episodes": len(p.finished_episodes), "steps_per_s": round(config.batch_size / stats["seconds"], 1),
            "lr": p.optimizer.param_groups[0]["lr"],
            **{k: stats[k] for k in ("policy_loss", "value_loss", "approx_kl", "clip_fraction", "std")},
            **{k: stats[k] if not math.isnan(stats[k]) else "" for k in ("aux_loss", "teacher_loss")},
        }
        nonlocal next_test, best
        if p.frames >= next_test or p.frames >= frames:
            acting = policy.cpu() if dev.type != "cpu" else policy
            score = test_policy(acting, test_env, config.test_episodes)
            row["test_score"] = score
            if config.test_poses:
                row["test_poses_reached"] = evaluate_poses(acting, env, env_kwargs, poses=config.test_poses,
                                                           seed=TEST_SEED).success_rate
            if config.moving is not None:
                row.update(tracking_test(acting, env, env_kwargs))
            policy.to(dev)
            next_test = (p.frames // config.test_every + 1) * config.test_every
            key = [row["test_poses_reached"], score] if config.best_by == "poses" else [score]
            if key > best:
                best = key
                atomic_save(checkpoint({"test_score": score, **({"test_poses_reached": key[0]}
                                                                if config.best_by == "poses" else {})}),
                            best_path)
        atomic_save(checkpoint({
            "optimizer": p.optimizer.state_dict(), "best_test_score": best[-1], "best_key": best,
            "rng": {"generator": p.generator.get_state(), "torch": torch.get_rng_state()},
        }), last_path)
        log.write(row)  # after the checkpoint: a logged row always has its checkpoint
        bar.update(min(p.frames, frames) - bar.n)
        bar.set_postfix(reward=f"{row['episode_reward_mean'] or 0:.3f}", steps_s=f"{row['steps_per_s']:.0f}",
                        best="/".join(f"{k:.3f}" for k in best), refresh=False)
        return True

    try:
        ppo.learn(on_update)
    except KeyboardInterrupt:
        bar.close()
        print(f"interrupted at {ppo.frames} frames; {last_path} holds the last finished update: "
              f"continue with the same command and --resume")
        raise
    finally:
        bar.close()
        log.close()
        envs.close()
        test_env.close()
    return out
