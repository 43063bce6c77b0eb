"""Speed benchmark: env-only ceiling, mirrorlab's PPO, Stable-Baselines3's PPO.

All measured in one run, on this machine, on the same environment
(``mirrorlab/Reacher-v0``, state-only observations), the same number of
environments, rollout length, epochs, minibatch size and network size
(two hidden layers of 256, tanh, separate actor and critic), one torch
thread each. Measurements alternate between the contenders for ``--rounds``
rounds and the median of each is reported, so a noisy neighbour hurts all
alike. Prints a table and the ratios; ``--json`` writes them to a file.

"gradient steps only" times PPO's update alone (the same epochs and
minibatches on a stored rollout): no PPO with these hyperparameters can train
faster than one frame per (update time + env time), which gives the "best
possible" ratios: a target above them cannot be met by implementation alone.

    python benchmarks/speed.py                 # state-only reacher
    python benchmarks/speed.py --frames 40960 --rounds 3
    python benchmarks/speed.py --approaches    # also each approach's training speed on 2 cores
    python benchmarks/speed.py --agents        # env-only speed of every agent, with and without images
    python benchmarks/speed.py --precision     # pixel training in float32 vs bfloat16 convolutions

``--approaches`` adds a second table: training frames per second of every
approach (modular, semi-modular, combined) with the settings its shipped
result was trained with (its recipe's, ``mirrorlab.results.recipes``), on all cores (2 torch
threads on the 2-core machine), with the env-only speed with and without images.

``--precision`` times the semi-modular approach's training (its shipped settings,
one torch thread) with its convolutions in float32 (``MIRRORLAB_BF16=0``) and in
bfloat16 (``MIRRORLAB_BF16=1``), alternating, and prints the ratio beside the
choice mirrorlab makes on this CPU by default.

SB3 comes with ``pip install -e .[bench]`` (it is in environment.txt).
"""
from __future__ import annotations

import argparse
import json
import platform
import statistics
import time

import numpy as np
import torch

import mirrorlab  # noqa: F401  (registers the envs)
from mirrorlab.core.checkpoint import atomic_write_text
from mirrorlab.learning.ppo import PPO
from mirrorlab.learning.settings import get_preset
from mirrorlab.learning.policies import build_policy
from mirrorlab.training.loop import extra_losses, make_envs

OBS = ("state", "target_state")


def env_only(config, frames: int, vector: str, obs_keys: tuple[str, ...] = OBS, env: str = "reacher") -> float:
    """Frames per second of the vector env alone under uniform random actions: the ceiling."""
    envs = make_envs(env, config.num_envs, vector, obs_keys=obs_keys)
    envs.reset(seed=0)
    rng = np.random.default_rng(0)
    steps = frames // config.num_envs
    actions = rng.uniform(-1, 1, (steps,) + envs.action_space.shape).astype(np.float32)
    t0 = time.perf_counter()
    for a in actions:
        envs.step(a)
    dt = time.perf_counter() - t0
    envs.close()
    return steps * config.num_envs / dt


def _timed_learn(approach: str, config, frames: int, vector: str, obs_keys) -> float:
    """Training frames per second of mirrorlab's PPO (rollouts and updates) for one approach."""
    envs = make_envs("reacher", config.num_envs, vector, obs_keys=obs_keys)
    policy = build_policy(approach, envs.single_observation_space, envs.single_action_space, config)
    ppo = PPO(envs, policy, config.ppo, total_frames=frames, seed=0, losses=extra_losses(policy, config))
    ppo.reset_envs(0)
    t0 = time.perf_counter()
    ppo.learn()
    dt = time.perf_counter() - t0
    envs.close()
    return ppo.frames / dt


def mirrorlab_ppo(config, frames: int, vector: str) -> float:
    """Training frames per second of mirrorlab's PPO (rollouts and updates)."""
    return _timed_learn("modular", config, frames, vector, OBS)


def gradient_steps_only(config, frames: int, vector: str) -> float:
    """Frames per second if collecting the rollout cost nothing: only PPO's gradient steps.

    The same epochs x minibatches of the same network on a stored rollout. Any
    PPO with these hyperparameters and these torch kernels does at least this
    work per frame, so this is an upper bound for every contender.
    """
    envs = make_envs("reacher", config.num_envs, vector, obs_keys=OBS)
    policy = build_policy("modular", envs.single_observation_space, envs.single_action_space, config)
    ppo = PPO(envs, policy, config.ppo, total_frames=frames, seed=0, losses=extra_losses(policy, config))
    ppo.reset_envs(0)
    rollout = ppo.collect()
    envs.close()
    updates = max(frames // config.batch_size, 1)
    t0 = time.perf_counter()
    for _ in range(updates):
        ppo.update(rollout)
    dt = time.perf_counter() - t0
    return updates * config.batch_size / dt


def sb3_ppo(config, frames: int, vector: str) -> float:
    """Training frames per second of Stable-Baselines3's PPO with the same settings."""
    import gymnasium as gym
    from stable_baselines3 import PPO as SB3PPO
    from stable_baselines3.common.env_util import make_vec_env
    from stable_baselines3.common.vec_env import DummyVecEnv, SubprocVecEnv

    vec_cls = DummyVecEnv if vector == "sync" else SubprocVecEnv
    envs = make_vec_env(lambda: gym.make("mirrorlab/Reacher-v0", obs_keys=OBS), n_envs=config.num_envs,
                        vec_env_cls=vec_cls)
    model = SB3PPO(
        "MultiInputPolicy", envs, n_steps=config.rollout_steps, batch_size=config.minibatch_size,
        n_epochs=config.epochs, learning_rate=config.lr, gamma=config.gamma, gae_lambda=config.gae_lambda,
        clip_range=config.clip, max_grad_norm=config.max_grad_norm, vf_coef=config.value_coef,
        policy_kwargs={"net_arch": {"pi": [config.hidden] * 2, "vf": [config.hidden] * 2},
                       "activation_fn": torch.nn.Tanh},
        device="cpu", seed=0, verbose=0,
    )
    t0 = time.perf_counter()
    model.learn(total_timesteps=frames)
    dt = time.perf_counter() - t0
    envs.close()
    return model.num_timesteps / dt


def approach_ppo(approach: str, overrides: dict, frames: int) -> float:
    """Training frames per second of one approach, with its shipped run's PPO settings."""
    from mirrorlab.training.loop import train_obs_keys

    config = get_preset("tuned", **overrides)
    return _timed_learn(approach, config, frames, config.vector, train_obs_keys(approach, config))


def shipped_overrides(approach: str) -> dict:
    """The PPO overrides of the recipe behind Table 8's ``approach`` row (``reacher-<approach>``), without the
    checkpoints it starts from or learns from: those change what is learned, not what a frame costs."""
    from mirrorlab.results.recipes import RECIPES

    overrides = dict(RECIPES[f"reacher-{approach}"].result.settings["overrides"])
    return {k: v for k, v in overrides.items() if k not in ("init_policy", "init_pixels", "teacher", "teacher_coef")}


def approaches_table(frames: int, rounds: int) -> dict:
    threads = torch.get_num_threads()
    rows = {}
    config = get_preset("tuned", vector="sync")
    rows["env-only, state (random actions)"] = [env_only(config, frames, "sync") for _ in range(rounds)]
    rows["env-only, with both images"] = [env_only(config, frames, "sync", IMAGES) for _ in range(rounds)]
    for approach in ("modular", "semi-modular", "combined"):
        overrides = shipped_overrides(approach)
        n = frames if approach == "modular" else max(frames // 8, 4096)
        rows[f"mirrorlab PPO, {approach} {overrides or ''}"] = [approach_ppo(approach, overrides, n)
                                                                for _ in range(rounds)]
        print(f"  {approach}: {statistics.median(rows[list(rows)[-1]]):.0f} frames/s", flush=True)
    med = {k: statistics.median(v) for k, v in rows.items()}
    print()
    print(f"each approach with its shipped settings, torch threads {threads}, {rounds} rounds (median)")
    for k, v in med.items():
        print(f"{k:<60} {v:9.0f} frames/s")
    return {"torch_threads": threads, "frames_per_s": med, "all": rows}


IMAGES = ("state", "target_state", "image", "target_image")


def agents_table(frames: int, rounds: int) -> dict:
    """Env-only frames per second of every agent, without and with both images (one process,
    the tuned preset's 8 envs in sync), alternating agents each round."""
    from mirrorlab.envs import ENVS

    config = get_preset("tuned", vector="sync")
    rows = {f"{env}, {kind}": [] for env in ENVS for kind in ("state only", "with both images")}
    for r in range(rounds):
        for env in ENVS:
            for kind, keys in (("state only", OBS), ("with both images", IMAGES)):
                rows[f"{env}, {kind}"].append(env_only(config, frames, "sync", keys, env=env))
                print(f"round {r + 1}/{rounds}  {env + ', ' + kind:<30} {rows[f'{env}, {kind}'][-1]:8.0f} frames/s",
                      flush=True)
    med = {k: statistics.median(v) for k, v in rows.items()}
    print()
    print(f"env-only, uniform random actions, {config.num_envs} envs in one process, {rounds} rounds (median)")
    for k, v in med.items():
        print(f"{k:<30} {v:9.0f} frames/s")
    return {"frames_per_s": med, "all": rows, "frames": frames, "rounds": rounds}


def precision_table(frames: int, rounds: int) -> dict:
    """Semi-modular training frames/s with float32 and with bfloat16 convolutions, alternating."""
    import os

    from mirrorlab.learning import understanding

    def measure(setting: str) -> float:
        os.environ["MIRRORLAB_BF16"] = setting
        understanding.bf16_convolutions.cache_clear()  # the choice is cached per process
        return approach_ppo("semi-modular", shipped_overrides("semi-modular"), frames)

    before = os.environ.get("MIRRORLAB_BF16")
    rows = {"float32 (MIRRORLAB_BF16=0)": [], "bfloat16 (MIRRORLAB_BF16=1)": []}
    try:
        for r in range(rounds):
            for name, setting in zip(rows, ("0", "1")):
                rows[name].append(measure(setting))
                print(f"round {r + 1}/{rounds}  {name:<28} {rows[name][-1]:7.0f} frames/s", flush=True)
        os.environ.pop("MIRRORLAB_BF16", None)
        understanding.bf16_convolutions.cache_clear()
        default = "bfloat16" if understanding.bf16_convolutions("cpu") else "float32"
    finally:
        if before is None:
            os.environ.pop("MIRRORLAB_BF16", None)
        else:
            os.environ["MIRRORLAB_BF16"] = before
        understanding.bf16_convolutions.cache_clear()
    med = {k: statistics.median(v) for k, v in rows.items()}
    ratio = med["bfloat16 (MIRRORLAB_BF16=1)"] / med["float32 (MIRRORLAB_BF16=0)"]
    print()
    print(f"semi-modular training, shipped settings, torch threads 1, {frames} frames x {rounds} rounds (median)")
    for k, v in med.items():
        print(f"{k:<30} {v:7.0f} frames/s")
    print(f"bfloat16 / float32: {ratio:.2f}; mirrorlab's default on this CPU: {default}")
    return {"frames_per_s": med, "all": rows, "bf16_over_f32": ratio, "default": default,
            "frames": frames, "rounds": rounds, "cpu": platform.processor() or platform.machine()}


def _write_json(path: str | None, report: dict) -> None:
    """Write ``report`` to ``path`` (``--json``) atomically; nothing when no path was given."""
    if path:
        atomic_write_text(path, json.dumps(report, indent=2))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--frames", type=int, default=32768, help="frames per measurement")
    ap.add_argument("--rounds", type=int, default=3, help="alternating rounds; the median is reported")
    ap.add_argument("--vector", default="sync", help="sync (default) or async, for every contender")
    ap.add_argument("--json", help="write the results to this file")
    ap.add_argument("--approaches", action="store_true",
                    help="also measure each approach's training speed with all cores")
    ap.add_argument("--only-approaches", action="store_true", help="measure only the approaches table")
    ap.add_argument("--agents", action="store_true",
                    help="measure only the env-only speed of every agent (reacher, humanoid, pepper), with and "
                         "without images")
    ap.add_argument("--precision", action="store_true",
                    help="measure only pixel training with float32 vs bfloat16 convolutions")
    a = ap.parse_args()
    report = {}
    if a.precision:
        torch.set_num_threads(1)
        report = precision_table(max(a.frames // 8, 4096), a.rounds)
        _write_json(a.json, report)
        return
    if a.agents:
        torch.set_num_threads(1)
        report = agents_table(a.frames, a.rounds)
        _write_json(a.json, report)
        return
    if a.approaches or a.only_approaches:
        torch.set_num_threads(max(torch.get_num_threads(), 1))
        report["approaches"] = approaches_table(a.frames, a.rounds)
        if a.only_approaches:
            _write_json(a.json, report)
            return
    torch.set_num_threads(1)
    # the tuned preset's batch shape, with a separate critic so that SB3's net_arch matches exactly
    config = get_preset("tuned", vector=a.vector)
    contenders = {"env-only (random actions)": env_only, "gradient steps only (bound)": gradient_steps_only,
                  "mirrorlab PPO": mirrorlab_ppo}
    try:
        import stable_baselines3  # noqa: F401

        contenders["Stable-Baselines3 PPO"] = sb3_ppo
    except ImportError:
        print("stable-baselines3 is not installed (pip install -e .[bench]): skipping it")
    results = {name: [] for name in contenders}
    for r in range(a.rounds):
        for name, fn in contenders.items():
            results[name].append(fn(config, a.frames, a.vector))
            print(f"round {r + 1}/{a.rounds}  {name:<28} {results[name][-1]:8.0f} frames/s", flush=True)
    med = {k: statistics.median(v) for k, v in results.items()}
    print()
    print(f"machine: {platform.processor() or platform.machine()}, torch threads 1, vector={a.vector}, "
          f"{config.num_envs} envs x {config.rollout_steps} steps, {config.epochs} epochs, "
          f"minibatch {config.minibatch_size}, {a.frames} frames x {a.rounds} rounds (median)")
    print(f"{'':<28} {'frames/s':>9}")
    for k, v in med.items():
        print(f"{k:<28} {v:9.0f}")
    ceiling, ours = med["env-only (random actions)"], med["mirrorlab PPO"]
    bound = med["gradient steps only (bound)"]
    ratios = {"mirrorlab / env-only": ours / ceiling,
              "bound / env-only (best possible)": 1 / (1 / bound + 1 / ceiling) / ceiling}
    if "Stable-Baselines3 PPO" in med:
        ratios["mirrorlab / SB3"] = ours / med["Stable-Baselines3 PPO"]
        ratios["bound / SB3 (best possible)"] = 1 / (1 / bound + 1 / ceiling) / med["Stable-Baselines3 PPO"]
    for k, v in ratios.items():
        print(f"{k:<28} {v:9.2f}")
    _write_json(a.json, {"frames_per_s": med, "all": results, "ratios": ratios, "frames": a.frames,
                         "rounds": a.rounds, "vector": a.vector, **report})


if __name__ == "__main__":
    main()
