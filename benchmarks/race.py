"""The race: wall-clock time and frames to 95 % of the test poses, mirrorlab against Stable-Baselines3.

Each contender trains on the same ``mirrorlab/Reacher-v0`` (state-only observations, velocity reward) for
``--frames`` frames on each of ``--seeds`` training seeds, one torch thread per run, ``--jobs`` runs at once. Every
``--every`` frames its policy is scored by mirrorlab's own pose protocol (``--poses`` test poses, seed 10000,
float32 for both libraries); the scoring time is left out of the training time. Reported per contender: the median over
seeds of the training seconds and frames at the first score of 95 % or more, and the median final score on
``--final-poses`` poses of validation seed 10001; then the ratios of mirrorlab's times to SB3's. Contenders:

- ``mirrorlab-tuned``: ``train --preset tuned`` (8 envs x 256 steps, 10 epochs, minibatch 256, gamma 0.95,
  lambda 0.9, 2x256 tanh actor and critic, observation normalisation);
- ``mirrorlab-fast``: the ``fast`` preset, tuned for wall-clock time (``mirrorlab/learning/settings.py``: 2x128 tanh layers,
  16 envs x 128 steps);
- ``mirrorlab-taught``: the ``fast`` preset kickstarted by the reacher's own controller (``teacher=computed-torque``,
  :class:`mirrorlab.training.kickstart.ArmatureTeacher`, weight 10; :data:`MIRRORLAB`): it reads the privileged joint angles of
  the body and the target in training only, and the policy it trains acts on the same state as every other;
- ``sb3-tuned``: SB3's PPO with the tuned preset's settings (the same sizes, epochs, minibatch, gamma,
  lambda, learning rate, clip, gradient norm, networks) and VecNormalize on the observations;
- ``sb3-fast``: SB3's PPO with the ``fast`` preset's settings (2x128 layers, 16 envs x 128 steps, the rest as
  ``sb3-tuned``): set against ``mirrorlab-fast``, it tells the implementation's share of the lead from the settings';
- ``sb3-defaults``: SB3's PPO with its defaults (``PPO("MultiInputPolicy", env)``, 8 envs).

    python benchmarks/race.py --only mirrorlab-fast sb3-tuned sb3-defaults --jobs 2 --json benchmarks/race.json
                                                  # the race (about 40 minutes on 2 cores)
    python benchmarks/race.py --frames 20000 --every 10000 --seeds 1 --poses 4 --final-poses 4   # a smoke run

The JSON names the machine (cores, CPU model) and the command.
"""
from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import sys
import time

import numpy as np
import torch

import mirrorlab  # noqa: F401  (registers the envs)
from mirrorlab.core.checkpoint import atomic_write_text
from mirrorlab.evaluation.still import evaluate_poses

OBS = ("state", "target_state")
TEST_SEED, FINAL_SEED = 10_000, 10_001
CONTENDERS = ("mirrorlab-tuned", "mirrorlab-fast", "mirrorlab-taught", "sb3-tuned", "sb3-fast", "sb3-defaults")


def machine() -> dict:
    model = platform.processor() or "unknown"
    try:
        with open("/proc/cpuinfo") as f:
            model = next(line.split(":", 1)[1].strip() for line in f if line.startswith("model name"))
    except (OSError, StopIteration):
        pass
    return {"cores": os.cpu_count(), "cpu": model, "python": platform.python_version(), "torch": torch.__version__}


class Clock:
    """Training seconds: the wall clock with the scoring pauses taken out."""

    def __init__(self):
        self.start, self.paused = time.perf_counter(), 0.0

    def pause(self):
        return _Pause(self)

    @property
    def seconds(self) -> float:
        return time.perf_counter() - self.start - self.paused


class _Pause:
    def __init__(self, clock):
        self.clock = clock

    def __enter__(self):
        self.t = time.perf_counter()

    def __exit__(self, *exc):
        self.clock.paused += time.perf_counter() - self.t


def score(policy, poses: int, seed: int) -> float:
    """The fraction of test poses reached. In float32 for both libraries (SB3's policy casts its
    inputs to float32, so it cannot act in float64): the same protocol for every contender."""
    return evaluate_poses(policy, "reacher", {"reward": "velocity", "targets": "visited"}, poses=poses,
                          seed=seed, exact=False).success_rate


MIRRORLAB = {"mirrorlab-tuned": ("tuned", {}), "mirrorlab-fast": ("fast", {}),
             "mirrorlab-taught": ("fast", {"teacher": "computed-torque", "teacher_coef": 10.0})}
"""each mirrorlab contender's preset and the settings it changes (``train --set`` names)"""


def run_mirrorlab(preset: str, seed: int, frames: int, every: int, poses: int, **settings) -> tuple[list, object]:
    """Scores [(frames, training seconds, rate)] of mirrorlab's PPO with ``preset`` and ``settings``, and the final
    policy. A ``teacher`` (``computed-torque``: :class:`mirrorlab.training.kickstart.ArmatureTeacher`) is wired as ``train``
    wires it: the training envs observe what it reads, and its loss joins PPO's."""
    from mirrorlab.training.kickstart import load_teacher
    from mirrorlab.learning.ppo import PPO
    from mirrorlab.learning.settings import get_preset
    from mirrorlab.learning.policies import build_policy
    from mirrorlab.training.curricula import training_wrappers
    from mirrorlab.training.loop import extra_losses, make_envs, train_obs_keys

    torch.manual_seed(seed)
    config = get_preset(preset, vector="sync", **settings)
    teacher = load_teacher(config.extensions.teacher, "reacher") if config.extensions.teacher else None
    keys = train_obs_keys("modular", config, teacher.obs_keys if teacher is not None else None)
    curriculum = config.curriculum  # wired as train wires it, so a preset's curriculum races too
    envs = make_envs("reacher", config.num_envs, config.vector, obs_keys=keys, reward="velocity", targets="visited",
                     wrappers=training_wrappers(curriculum.retry_missed, curriculum.train_episode_frames))
    policy = build_policy("modular", envs.single_observation_space, envs.single_action_space, config)
    ppo = PPO(envs, policy, config.ppo, total_frames=frames, seed=seed, device=torch.device("cpu"),
              losses=extra_losses(policy, config, teacher))
    ppo.reset_envs(seed)
    scores, clock, next_score = [], Clock(), every

    def on_update(p, stats) -> bool:
        nonlocal next_score
        if p.frames >= next_score:
            with clock.pause():
                scores.append((p.frames, round(clock.seconds, 2), score(policy.eval(), poses, TEST_SEED)))
                policy.train()
            next_score += every
        return True

    ppo.learn(on_update)
    envs.close()
    return scores, policy.eval()


class SB3Actor(torch.nn.Module):
    """An SB3 policy as mirrorlab's evaluation reads one: ``obs_keys`` and ``act``, with the VecNormalize
    statistics applied in torch."""

    def __init__(self, model, vecnorm=None):
        super().__init__()
        self.obs_keys = OBS
        self.policy = model.policy
        self.norm = vecnorm is not None
        for k in OBS:
            rms = vecnorm.obs_rms[k] if self.norm else None
            self.register_buffer(f"mean_{k}", torch.as_tensor(rms.mean if rms else np.zeros(1)).float())
            self.register_buffer(f"var_{k}", torch.as_tensor(rms.var if rms else np.ones(1)).float())
        self.clip_obs, self.eps = (vecnorm.clip_obs, vecnorm.epsilon) if self.norm else (0.0, 0.0)

    @torch.no_grad()
    def act(self, obs, deterministic=True):
        x = {}
        for k in OBS:
            v = obs[k]
            if self.norm:
                v = ((v - getattr(self, f"mean_{k}")) / torch.sqrt(getattr(self, f"var_{k}") + self.eps))
                v = v.clamp(-self.clip_obs, self.clip_obs)
            x[k] = v
        dist = self.policy.get_distribution(x)
        return dist.mode() if deterministic else dist.sample()


SB3_PRESETS = {"sb3-tuned": "tuned", "sb3-fast": "fast"}
"""the SB3 contenders that take a mirrorlab preset's settings (sizes, epochs, minibatch, gamma, lambda, learning rate,
clip, gradient norm, networks, envs and steps per env), with VecNormalize on the observations"""


def run_sb3(kind: str, seed: int, frames: int, every: int, poses: int) -> tuple[list, object]:
    import gymnasium as gym
    from stable_baselines3 import PPO as SB3PPO
    from stable_baselines3.common.callbacks import BaseCallback
    from stable_baselines3.common.env_util import make_vec_env
    from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize

    from mirrorlab.learning.settings import get_preset

    c = get_preset(SB3_PRESETS[kind]) if kind in SB3_PRESETS else None
    envs = make_vec_env(lambda: gym.make("mirrorlab/Reacher-v0", obs_keys=OBS), n_envs=c.num_envs if c else 8,
                        seed=seed, vec_env_cls=DummyVecEnv)
    if c is not None:
        envs = VecNormalize(envs, norm_obs=True, norm_reward=False, gamma=c.gamma)
        model = SB3PPO("MultiInputPolicy", envs, n_steps=c.rollout_steps, batch_size=c.minibatch_size,
                       n_epochs=c.epochs, learning_rate=lambda f: c.lr * f, gamma=c.gamma, gae_lambda=c.gae_lambda,
                       clip_range=c.clip, max_grad_norm=c.max_grad_norm, vf_coef=c.value_coef,
                       policy_kwargs={"net_arch": {"pi": [c.hidden] * 2, "vf": [c.hidden] * 2},
                                      "activation_fn": torch.nn.Tanh, "ortho_init": True},
                       device="cpu", seed=seed, verbose=0)
    else:
        model = SB3PPO("MultiInputPolicy", envs, device="cpu", seed=seed, verbose=0)
    scores, clock = [], Clock()

    class Scorer(BaseCallback):
        def __init__(self):
            super().__init__()
            self.next = every

        def _on_step(self) -> bool:
            if self.num_timesteps >= self.next:
                with clock.pause():
                    actor = SB3Actor(model, envs if isinstance(envs, VecNormalize) else None)
                    scores.append((self.num_timesteps, round(clock.seconds, 2), score(actor, poses, TEST_SEED)))
                self.next += every
            return True

    model.learn(total_timesteps=frames, callback=Scorer())
    actor = SB3Actor(model, envs if isinstance(envs, VecNormalize) else None)
    envs.close()
    return scores, actor


def first_at(scores: list, rate: float = 0.95):
    return next(((f, s) for f, s, r in scores if r >= rate), (None, None))


def run_one(job: tuple[str, int, int, int, int, int]) -> dict:
    """One contender on one training seed: its scores, the first 95 %, and the final score."""
    name, seed, frames, every, poses, final_poses = job
    torch.set_num_threads(1)
    if name in MIRRORLAB:
        preset, settings = MIRRORLAB[name]
        scores, policy = run_mirrorlab(preset, seed, frames, every, poses, **settings)
    else:
        scores, policy = run_sb3(name, seed, frames, every, poses)
    f95, s95 = first_at(scores)
    final = score(policy, final_poses, FINAL_SEED)
    print(f"== {name}, seed {seed}: first 95 % at {f95} frames, {s95} s; final {final:.3f}", flush=True)
    return {"name": name, "seed": seed, "scores": scores, "frames_to_95": f95, "seconds_to_95": s95, "final": final}


def _median_reached(values):
    """The median over seeds, a seed that never reached 95 % counted as slower than any: None if that is the median."""
    m = statistics.median(float("inf") if v is None else v for v in values)
    return None if m == float("inf") else m


def race(contenders, seeds: int, frames: int, every: int, poses: int, final_poses: int, jobs: int = 1,
         first_seed: int = 1) -> dict:
    # seed 0 is the recipes' own: the race trains others. The runs are interleaved (seed 1 of every contender,
    # then seed 2, ...) so that with --jobs 2 each contender meets the same neighbours on the other core
    work = [(name, seed, frames, every, poses, final_poses) for seed in range(first_seed, first_seed + seeds)
            for name in contenders]
    if jobs > 1:
        import multiprocessing

        with multiprocessing.get_context("spawn").Pool(jobs, maxtasksperchild=1) as pool:
            done = pool.map(run_one, work, chunksize=1)
    else:
        done = [run_one(job) for job in work]
    results = {}
    for name in contenders:
        runs = [{k: v for k, v in r.items() if k != "name"} for r in done if r["name"] == name]
        results[name] = {
            "runs": runs,
            "median_seconds_to_95": _median_reached(r["seconds_to_95"] for r in runs),
            "median_frames_to_95": _median_reached(r["frames_to_95"] for r in runs),
            "median_final": statistics.median(r["final"] for r in runs),
        }
    for r in results.values():  # the training seconds of the whole run: a bound where 95 % was never reached
        r["median_seconds_total"] = statistics.median(run["scores"][-1][1] for run in r["runs"] if run["scores"])
    ratios = {}
    for ours in (c for c in results if c.startswith("mirrorlab")):
        for theirs in (c for c in results if c.startswith("sb3")):
            a, b = results[ours]["median_seconds_to_95"], results[theirs]["median_seconds_to_95"]
            if a and b:
                ratios[f"{ours} / {theirs}"] = round(a / b, 3)
            elif a:  # they never got there: our time over their whole run's is an upper bound
                ratios[f"{ours} / {theirs}"] = f"< {a / results[theirs]['median_seconds_total']:.3f} ({theirs} never reached 95 %)"
            else:
                ratios[f"{ours} / {theirs}"] = None
    return {"results": results, "ratios": ratios}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--frames", type=int, default=800_000)
    ap.add_argument("--every", type=int, default=50_000, help="frames between two scores (50,000)")
    ap.add_argument("--seeds", type=int, default=3)
    ap.add_argument("--first-seed", type=int, default=1,
                    help="the first training seed (1; seeds 11 and up chose the fast preset, never report them)")
    ap.add_argument("--poses", type=int, default=40, help="test poses per score (40)")
    ap.add_argument("--final-poses", type=int, default=200, help="poses of the final score (200)")
    ap.add_argument("--only", nargs="+", choices=CONTENDERS, default=list(CONTENDERS))
    ap.add_argument("--jobs", type=int, default=1, help="runs at once, one core each (1); the JSON records it")
    ap.add_argument("--json", help="write the report here")
    a = ap.parse_args()
    torch.set_num_threads(1)
    report = {"machine": machine(), "command": " ".join(["python", *sys.argv]),
              "jobs": a.jobs,
              **race(a.only, a.seeds, a.frames, a.every, a.poses, a.final_poses, a.jobs, a.first_seed)}
    print(json.dumps(report["ratios"], indent=2))
    for name, r in report["results"].items():
        print(f"{name:16s} median s to 95 %: {r['median_seconds_to_95']}  frames: {r['median_frames_to_95']}  "
              f"final: {r['median_final']:.3f}")
    if a.json:
        atomic_write_text(a.json, json.dumps(report, indent=2) + "\n")


if __name__ == "__main__":
    main()
