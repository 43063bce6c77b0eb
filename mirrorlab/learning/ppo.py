"""Proximal Policy Optimization, from scratch, readable top to bottom.

The algorithm of Schulman et al. (2017) as the thesis used it (section 2.6.4,
Tables 3-4), with the implementation details of modern PPO code available as
switches (Huang et al., "The 37 implementation details of PPO", 2022):

1. collect ``rollout_steps`` frames in each of ``num_envs`` environments
   (``gymnasium.vector``), actions ~ Normal(mean(s), std);
2. compute advantages with GAE(gamma, lambda);
3. for ``epochs`` passes over the rollout in minibatches, minimise
   the clipped surrogate loss + value_coef * value loss - entropy_coef * entropy
   (+ any extra loss terms a caller adds: :class:`Loss`).

This module knows PPO only. What mirrorlab adds (a teacher, an auxiliary read-out,
the mean that is zero at the target, grafting) lives in modules of its own and
reaches PPO as extra :class:`Loss` terms or as a :class:`Policy` subclass; the
presets and every other setting are in :mod:`mirrorlab.learning.settings`. The same seed
gives the same numbers on the CPU.
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass
from typing import Protocol

import numpy as np
import torch
from torch import nn


@dataclass(frozen=True)
class PPOConfig:
    """PPO's hyperparameters, with the thesis's value as the default (Tables 3-4)."""

    num_envs: int = 4
    """parallel environments (the thesis ran 4 processes)"""
    rollout_steps: int = 2048
    """frames collected per environment before each update ("exploration steps")"""
    epochs: int = 8
    """passes over each rollout"""
    minibatch_size: int = 256
    """samples per gradient step"""
    gamma: float = 0.99
    """discount factor"""
    gae_lambda: float = 0.95
    """GAE's lambda (the thesis's tau)"""
    clip: float = 0.2
    """the surrogate's clip range epsilon: ratios outside [1 - clip, 1 + clip] get no gradient"""
    lr: float = 3e-4
    """Adam learning rate"""
    anneal_lr: bool = False
    """decay the learning rate linearly to 0 over training"""
    adam_eps: float = 1e-8
    """Adam's epsilon"""
    value_coef: float = 1.0
    """weight of the value loss mean((V - R)^2)"""
    entropy_coef: float = 0.0
    """weight of the entropy bonus (the thesis used none)"""
    max_grad_norm: float = 5.0
    """gradient-norm clip"""
    norm_adv: bool = True
    """normalise advantages per minibatch"""
    clip_value: bool = False
    """clip the value update like the policy's (CleanRL's value clipping)"""
    std_start: float = math.exp(-0.6)
    """action std at the start of training"""
    std_end: float = math.exp(-1.7)
    """action std at the end of training, reached linearly over the total frames
    (the thesis code counted frames per process, so its std stopped at e^-0.875)"""
    learned_std: bool = False
    """learn a state-independent log std (initialised at std_start) instead of the schedule"""
    obs_norm: bool = False
    """normalise float observations by running mean and std (kept in the policy, so
    checkpoints carry them); the statistics change only between updates"""
    reward_scale: float = 1.0
    """rewards are multiplied by this before the advantages are computed"""
    bootstrap_truncation: bool = False
    """at a time-limit truncation, bootstrap from the value of the final state
    instead of treating the episode as over (the thesis code did the latter)"""

    @property
    def batch_size(self) -> int:
        return self.num_envs * self.rollout_steps


# --- the pieces -------------------------------------------------------------

def compute_gae(rewards: torch.Tensor, values: torch.Tensor, dones: torch.Tensor,
                next_value: torch.Tensor, gamma: float, lam: float) -> tuple[torch.Tensor, torch.Tensor]:
    """Generalised advantage estimation.

    ``rewards``, ``values``, ``dones``: (T, N); ``dones[t] = 1`` when the episode
    ended with step t (the next observation belongs to a new episode).
    ``next_value``: (N,) value of the observation after the last step.
    Returns (advantages, returns), each (T, N), with returns = advantages + values.

        delta_t = r_t + gamma * V_{t+1} * (1 - done_t) - V_t
        A_t     = delta_t + gamma * lam * (1 - done_t) * A_{t+1}
    """
    # the deltas and the decay factors need no loop (the same float operations, in the same order,
    # as computing them step by step); only the backward recursion of A_t does
    live = 1.0 - dones
    v_next = torch.cat([values[1:], next_value.unsqueeze(0)])
    deltas = rewards + gamma * v_next * live - values
    decay = gamma * lam * live
    advantages = torch.zeros_like(rewards)
    last = torch.zeros_like(next_value)
    for t in reversed(range(rewards.shape[0])):
        last = deltas[t] + decay[t] * last
        advantages[t] = last
    return advantages, advantages + values


def clipped_surrogate(ratio: torch.Tensor, advantages: torch.Tensor, clip: float) -> torch.Tensor:
    """PPO's policy loss, to be minimised: -mean(min(r A, clip(r, 1-eps, 1+eps) A))."""
    unclipped = ratio * advantages
    clipped = torch.clamp(ratio, 1.0 - clip, 1.0 + clip) * advantages
    return -torch.min(unclipped, clipped).mean()


def gaussian_log_prob(actions: torch.Tensor, mean: torch.Tensor, log_std: torch.Tensor) -> torch.Tensor:
    """log N(actions; mean, exp(log_std)) summed over action dimensions: (B, A) -> (B,)."""
    var = torch.exp(2 * log_std)
    return (-((actions - mean) ** 2) / (2 * var) - log_std - 0.5 * math.log(2 * math.pi)).sum(-1)


class RunningNorm(nn.Module):
    """(x - mean) / std, clipped to +-10, with statistics merged batch by batch (Chan et al.).
    ``centred=False``: x / rms (rms^2 = var + mean^2), which keeps zero at zero (a still target's velocity,
    :class:`mirrorlab.learning.networks.ResidualTrackingNet`); the statistics are the same either way."""

    def __init__(self, shape: tuple[int, ...], centred: bool = True):
        super().__init__()
        self.register_buffer("mean", torch.zeros(shape))
        self.register_buffer("var", torch.ones(shape))
        self.register_buffer("count", torch.tensor(1e-4))
        self.centred = centred

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        if not self.centred:
            return torch.clamp(x / torch.sqrt(self.var + self.mean ** 2 + 1e-8), -10.0, 10.0)
        return torch.clamp((x - self.mean) / torch.sqrt(self.var + 1e-8), -10.0, 10.0)

    @torch.no_grad()
    def update(self, x: torch.Tensor) -> None:
        x = x.reshape(-1, *self.mean.shape).double()
        n, mean, var = x.shape[0], x.mean(0), x.var(0, unbiased=False)
        total = self.count + n
        delta = mean - self.mean
        new_mean = self.mean + delta * n / total
        m2 = self.var * self.count + var * n + delta ** 2 * self.count * n / total
        self.mean.copy_(new_mean)
        self.var.copy_(m2 / total)
        self.count.copy_(total)


class Policy(nn.Module):
    """A network plus the Gaussian action distribution around its mean.

    ``log_std`` (action_dim,) is a learned parameter (``learned_std``) or a
    buffer that PPO sets from the thesis's linear schedule; in the latter case
    the policy's parameters are exactly the network's (Table 5). With
    ``obs_norm_shapes`` given, float observations are normalised by running
    statistics (buffers, not parameters). ``heads``: extra trainable modules
    that a :class:`Loss` owns (trained with the policy, saved with it, never
    used to act), by attribute name.
    """

    def __init__(self, net: nn.Module, action_dim: int, std: float, learned_std: bool,
                 obs_norm_shapes: dict[str, tuple[int, ...]] | None = None, heads: dict[str, nn.Module] | None = None):
        super().__init__()
        self.net = net
        self.obs_keys = net.obs_keys
        for name, head in (heads or {}).items():  # registered before log_std: the parameters' order is fixed
            self.add_module(name, head)
        log_std = torch.full((action_dim,), math.log(std))
        if learned_std:
            self.log_std = nn.Parameter(log_std)
        else:
            self.register_buffer("log_std", log_std)
        uncentred = getattr(net, "uncentred_norms", ())  # inputs whose zero must stay zero
        self.norms = nn.ModuleDict({k: RunningNorm(s, centred=k not in uncentred)
                                    for k, s in (obs_norm_shapes or {}).items()})

    def normalise(self, obs: dict[str, torch.Tensor]) -> dict[str, torch.Tensor]:
        if not self.norms:
            return obs
        return {k: (self.norms[k](v) if k in self.norms else v) for k, v in obs.items()}

    def update_norms(self, obs: dict[str, torch.Tensor]) -> None:
        frozen = getattr(self.net, "frozen_norms", ())  # a frozen part's inputs keep the statistics it knows
        for k, norm in self.norms.items():
            if k not in frozen:
                norm.update(obs[k])

    def forward(self, obs: dict[str, torch.Tensor], **kwargs):
        """(action mean (B, A), value (B,), ...): the network's outputs on the normalised observations."""
        return self.net(self.normalise(obs), **kwargs)

    @torch.no_grad()
    def act(self, obs: dict[str, torch.Tensor], deterministic: bool = True) -> torch.Tensor:
        """Actions for a batch of observations: the mean, or a sample around it."""
        mean, _ = self(obs)
        if deterministic:
            return mean
        return mean + torch.randn_like(mean) * self.log_std.exp()


def obs_to_tensors(obs: dict[str, np.ndarray], keys, device, dtype: torch.dtype = torch.float32) -> dict[str, torch.Tensor]:
    """numpy observations -> tensors of ``dtype``. Images stay uint8 and are scaled by /255 in the network."""
    out = {}
    for k in keys:
        t = torch.from_numpy(np.asarray(obs[k]))
        out[k] = t.to(device) if t.dtype == torch.uint8 else t.to(device, dtype)
    return out


def act_on(policy, obs: dict[str, np.ndarray], deterministic: bool = True) -> np.ndarray:
    """The action (action_dim,) of ``policy`` for one unbatched numpy observation."""
    x = obs_to_tensors({k: np.asarray(v)[None] for k, v in obs.items()}, policy.obs_keys, "cpu")
    return policy.act(x, deterministic)[0].numpy()


@dataclass
class Rollout:
    """One update's worth of experience; every tensor is (T, N, ...)."""

    obs: dict[str, torch.Tensor]
    actions: torch.Tensor
    log_probs: torch.Tensor
    values: torch.Tensor
    rewards: torch.Tensor
    dones: torch.Tensor
    advantages: torch.Tensor
    returns: torch.Tensor


class Loss(Protocol):
    """An extra term of PPO's loss (mirrorlab's teacher and auxiliary read-out are two).

    PPO adds ``coef * term(obs, mean, features)`` to every minibatch's loss and logs the
    unweighted term's mean under ``name``.
    """

    name: str
    """its column in the training log"""
    coef: float
    """its weight in the loss"""
    keys: tuple[str, ...]
    """observation keys it reads besides the policy's (the rollout stores them too)"""
    features: bool
    """whether it needs the network's pixel features (``policy(obs, with_features=True)``)"""

    def __call__(self, obs: dict[str, torch.Tensor], mean: torch.Tensor,
                 features: torch.Tensor | None) -> torch.Tensor: ...


class PPO:
    """PPO over a ``gymnasium.vector`` environment (autoreset mode SAME_STEP).

    ``learn()`` alternates :meth:`collect` and :meth:`update`; a callback sees
    each update's statistics (used by ``mirrorlab.training.loop`` for logs, tests
    and checkpoints). ``losses``: extra loss terms (:class:`Loss`), in the order
    they are added.
    """

    def __init__(self, envs, policy: Policy, config: PPOConfig, total_frames: int,
                 seed: int = 0, device: str | torch.device = "cpu", losses: tuple[Loss, ...] = ()):
        if not isinstance(config, PPOConfig):
            raise TypeError(f"PPO takes a PPOConfig, not a {type(config).__name__} (a run's Settings hold it as .ppo)")
        self.envs, self.policy, self.config = envs, policy, config
        self.losses = tuple(losses)
        # what the rollout stores: the policy's keys, plus what the extra losses read
        keys = tuple(policy.obs_keys)
        for term in self.losses:
            keys += tuple(k for k in term.keys if k not in keys)
        self.train_keys = keys
        self.total_frames = int(total_frames)
        self.device = torch.device(device)
        # foreach: every parameter updated by one call per step of Adam's arithmetic instead of a loop over the
        # tensors (torch's default on CPU), the same numbers bit for bit and a quarter of an update's time less
        # on the small networks here (benchmarks/same_numbers.py holds the numbers)
        self.optimizer = torch.optim.Adam(policy.parameters(), lr=config.lr, eps=config.adam_eps, foreach=True)
        self.frames = 0
        self.updates = 0
        self.seed = seed
        self.generator = torch.Generator().manual_seed(seed)  # action noise and minibatch order
        self._obs = None
        self._episode_return = np.zeros(config.num_envs)
        self.finished_episodes: list[float] = []  # raw (unscaled) episode rewards
        self.first_minibatch_ratio = None
        self._target_ids = np.zeros(config.num_envs, dtype=np.int64)
        self._last_targets: np.ndarray | None = None
        self._next_target_id = 0

    # --- schedules ----------------------------------------------------------
    def std(self) -> float:
        """The thesis's action std, linear in the frames done out of the total."""
        c = self.config
        progress = min(self.frames / max(self.total_frames, 1), 1.0)
        return c.std_start + (c.std_end - c.std_start) * progress

    def _set_schedules(self) -> None:
        c = self.config
        if not c.learned_std:
            self.policy.log_std.fill_(math.log(self.std()))
        if c.anneal_lr:
            frac = 1.0 - min(self.frames / max(self.total_frames, 1), 1.0)
            self.optimizer.param_groups[0]["lr"] = c.lr * max(frac, 0.0)

    # --- 1. rollout ---------------------------------------------------------
    def reset_envs(self, seed: int) -> None:
        obs, _ = self.envs.reset(seed=seed)
        self._obs = obs
        self._episode_return[:] = 0.0
        self._last_targets = None

    def _target_id(self, obs: dict[str, np.ndarray]) -> torch.Tensor:
        """(N,) int64: a number per distinct target, new whenever an env's target image changes.

        The pixel networks compute the target image's part of their first
        convolution once per number (see ``networks.PixelPolicyNet``).
        """
        targets = np.asarray(obs["target_image"])
        if self._last_targets is None:
            changed = np.ones(len(targets), dtype=bool)
        else:
            changed = (targets != self._last_targets).reshape(len(targets), -1).any(axis=1)
        for i in np.flatnonzero(changed):
            self._target_ids[i] = self._next_target_id
            self._next_target_id += 1
        self._last_targets = targets.copy()
        return torch.from_numpy(self._target_ids.copy())

    @torch.no_grad()
    def collect(self) -> Rollout:
        c, keys, dev = self.config, self.train_keys, self.device
        T, N = c.rollout_steps, c.num_envs
        if self._obs is None:
            self.reset_envs(self.seed)
        track_targets = "target_image" in keys

        def tensors(o):
            x = obs_to_tensors(o, keys, dev)
            if track_targets:
                x["target_id"] = self._target_id(o).to(dev)
            return x

        first = tensors(self._obs)
        obs = {k: torch.zeros((T, N) + v.shape[1:], dtype=v.dtype, device=dev) for k, v in first.items()}
        actions = torch.zeros((T, N) + self.envs.single_action_space.shape, device=dev)
        means = torch.zeros_like(actions)
        values, rewards, dones = (torch.zeros((T, N), device=dev) for _ in range(3))
        log_std = self.policy.log_std.detach()
        current = first
        for t in range(T):
            for k in current:
                obs[k][t] = current[k]
            mean, value = self.policy(current)
            noise = torch.randn(mean.shape, generator=self.generator).to(dev)
            action = mean + noise * log_std.exp()
            # the env clips to [-1, 1]; the unclipped action is stored, so its
            # log-probability is the one the policy really sampled
            next_obs, reward, terminated, truncated, info = self.envs.step(action.cpu().numpy())
            done = np.logical_or(terminated, truncated)
            self._episode_return += reward
            for i in np.flatnonzero(done):
                self.finished_episodes.append(float(self._episode_return[i]))
                self._episode_return[i] = 0.0
            reward = reward * c.reward_scale
            if c.bootstrap_truncation and truncated.any():
                # the episode did not end, time ran out: credit what the final
                # state was still worth (SAME_STEP keeps it in info["final_obs"])
                idx = np.flatnonzero(np.logical_and(truncated, ~terminated))
                final = {k: np.stack([info["final_obs"][i][k] for i in idx]) for k in self.policy.obs_keys}
                _, final_value = self.policy(obs_to_tensors(final, self.policy.obs_keys, dev))
                reward = reward.copy()
                reward[idx] += c.gamma * final_value.cpu().numpy()
            actions[t], means[t], values[t] = action, mean, value
            rewards[t] = torch.from_numpy(np.asarray(reward, dtype=np.float32))
            dones[t] = torch.from_numpy(done.astype(np.float32))
            self._obs = next_obs
            current = tensors(next_obs)
        _, next_value = self.policy(current)
        log_probs = gaussian_log_prob(actions, means, log_std)  # all T * N at once
        self.frames += T * N
        advantages, returns = compute_gae(rewards, values, dones, next_value, c.gamma, c.gae_lambda)
        return Rollout(obs, actions, log_probs, values, rewards, dones, advantages, returns)

    # --- 2. update ----------------------------------------------------------
    def update(self, rollout: Rollout) -> dict[str, float]:
        c = self.config
        B = rollout.actions.shape[0] * rollout.actions.shape[1]
        flat = lambda x: x.reshape((B,) + x.shape[2:])  # noqa: E731
        obs = {k: flat(v) for k, v in rollout.obs.items()}
        actions, old_log_probs = flat(rollout.actions), flat(rollout.log_probs)
        advantages, returns, old_values = flat(rollout.advantages), flat(rollout.returns), flat(rollout.values)
        stats = {k: [] for k in ("policy_loss", "value_loss", "approx_kl", "clip_fraction")}
        stats.update({term.name: [] for term in self.losses})
        with_features = any(term.features for term in self.losses)
        self.first_minibatch_ratio = None
        for _ in range(c.epochs):
            order = torch.randperm(B, generator=self.generator).to(self.device)
            for start in range(0, B, c.minibatch_size):
                mb = order[start:start + c.minibatch_size]
                mb_obs = {k: v[mb] for k, v in obs.items()}
                if with_features:
                    mean, value, features = self.policy(mb_obs, with_features=True)
                else:
                    (mean, value), features = self.policy(mb_obs), None
                log_prob = gaussian_log_prob(actions[mb], mean, self.policy.log_std)
                log_ratio = log_prob - old_log_probs[mb]
                ratio = log_ratio.exp()
                if self.first_minibatch_ratio is None:
                    # before any step of this update the policy is the one that
                    # collected the data: the ratio must be exactly 1
                    self.first_minibatch_ratio = ratio.detach().clone()
                adv = advantages[mb]
                if c.norm_adv:
                    adv = (adv - adv.mean()) / (adv.std() + 1e-8)
                policy_loss = clipped_surrogate(ratio, adv, c.clip)
                if c.clip_value:
                    v_clipped = old_values[mb] + torch.clamp(value - old_values[mb], -c.clip, c.clip)
                    value_loss = torch.max((value - returns[mb]) ** 2, (v_clipped - returns[mb]) ** 2).mean()
                else:
                    value_loss = ((value - returns[mb]) ** 2).mean()
                loss = policy_loss + c.value_coef * value_loss
                for term in self.losses:
                    extra = term(mb_obs, mean, features)
                    loss = loss + term.coef * extra
                    stats[term.name].append(extra.item())
                if c.entropy_coef:
                    entropy = (self.policy.log_std + 0.5 * math.log(2 * math.pi * math.e)).sum()
                    loss = loss - c.entropy_coef * entropy
                self.optimizer.zero_grad(set_to_none=True)
                loss.backward()
                nn.utils.clip_grad_norm_(self.policy.parameters(), c.max_grad_norm)
                self.optimizer.step()
                with torch.no_grad():
                    stats["policy_loss"].append(policy_loss.item())
                    stats["value_loss"].append(value_loss.item())
                    stats["approx_kl"].append(((ratio - 1) - log_ratio).mean().item())
                    stats["clip_fraction"].append(((ratio - 1).abs() > c.clip).float().mean().item())
        # new observation statistics only now, so that the next rollout and its
        # update see the same normalisation (and the first ratio stays exactly 1)
        self.policy.update_norms(obs)
        self.updates += 1
        return {k: float(np.mean(v)) if v else math.nan for k, v in stats.items()}

    # --- 3. the loop --------------------------------------------------------
    def learn(self, callback=None) -> None:
        """Train until ``total_frames``; ``callback(self, stats)`` after each update
        may return False to stop early."""
        while self.frames < self.total_frames:
            self._set_schedules()
            t0 = time.perf_counter()
            rollout = self.collect()
            stats = self.update(rollout)
            stats["seconds"] = time.perf_counter() - t0
            stats["std"] = float(self.policy.log_std.detach().exp().mean())
            if callback is not None and callback(self, stats) is False:
                break
