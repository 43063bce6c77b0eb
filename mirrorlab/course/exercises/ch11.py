"""Checks for chapter 11, the humanoid (thesis 3.8, 4.2.2).

| exercise | the learner writes |
|---|---|
| ``gravity_torque(masses, centres, angles)`` | the torque gravity puts on a shoulder holding a straight arm at each of ``angles`` (degrees from hanging, any shape) |
| ``train_reach(seed, updates)`` | a short actor-critic script with one silent bug, found and fixed (the student copy holds the buggy script) |

The references are the lever-arm formula the humanoid's torque margin was
designed with, and the fixed training script (:func:`reference_train`), run on
the same seed: a fixed script reproduces its rewards, update by update.
``REFERENCE`` holds correct answers (the tests feed them to the checks).
"""
from __future__ import annotations

import math

from functools import lru_cache

import numpy as np
import torch
from torch import nn

from mirrorlab.course.exercises import KEEP_INPUTS, call, expect_answer, expect_same_dtype, fail, is_close, passed

G = 9.81
"""m/s^2"""


def reference_gravity_torque(masses, centres, angles):
    """g sin(theta) sum_i m_i r_i for each angle (degrees from hanging, any shape): N m, in the angles' dtype."""
    angles = np.asarray(angles)
    lever = float(np.dot(np.asarray(masses, dtype=np.float64), np.asarray(centres, dtype=np.float64)))
    return (G * lever * np.sin(np.radians(angles.astype(np.float64)))).astype(angles.dtype)


def _written_gravity_torque(masses, centres, angles):
    theta = angles * (math.pi / 180)  # degrees -> radians, a new array in the angles' dtype
    lever = float(np.sum(masses * centres))  # kg m; a Python float keeps float32 angles float32
    return 9.81 * lever * np.sin(theta)


ARM = (np.array([1.5, 1.0, 0.4]), np.array([0.14, 0.405, 0.575]))
"""upper arm, forearm, hand of mirrorlab's humanoid: kg, and m from the shoulder"""


def _torque_cases():
    return [(*ARM, np.linspace(0.0, 180.0, 13)),
            (np.array([1.5]), np.array([0.14]), np.array([[17.0, 90.0, 135.0], [0.0, 45.0, 160.0]], dtype=np.float32)),
            (np.array([2.0, 1.0]), np.array([0.1, 0.3]), np.array([143.0]))]


def check_gravity_torque(fn) -> None:
    """``fn(masses (S,), centres (S,), angles (...) degrees)`` -> N m (...), in the angles' dtype."""
    for masses, centres, angles in _torque_cases():
        want = reference_gravity_torque(masses, centres, angles)
        got = call(fn, masses, centres, angles, name="gravity_torque", rules=KEEP_INPUTS,
                   references=_references("gravity_torque"))
        what = f"gravity_torque of a {len(masses)}-segment arm at angles {angles.dtype} {angles.shape}"
        if np.shape(got) != angles.shape:
            fail(f"{what} has shape {np.shape(got)}, expected {angles.shape}: one torque per angle, summing over the "
                 f"segments only")
        expect_same_dtype(np.asarray(got), angles, "gravity_torque")
        theta, lever = np.radians(angles.astype(np.float64)), float(np.dot(masses, centres))
        wrong = [
            (G * lever * np.sin(angles.astype(np.float64)),
             "np.sin takes radians: convert the angles from degrees first, theta = angle * pi / 180"),
            (G * lever * np.cos(theta),
             "the lever arm is r sin(theta) (theta measured from hanging straight down), not r cos(theta)"),
            (lever * np.sin(theta), "the weight is m g: multiply the masses by g = 9.81 m/s^2"),
            (G * masses.sum() * centres.max() * np.sin(theta),
             "each segment's weight acts at its own centre, not all at the arm's end"),
        ]
        expect_answer(np.asarray(got, dtype=np.float64), want, what, wrong,
                      rtol=1e-6 if angles.dtype == np.float32 else 1e-9, atol=1e-6)
    arm = float(reference_gravity_torque(*ARM, np.array(90.0)))
    passed("gravity_torque", f"{arm:.1f} N m for a 1.5 + 1.0 + 0.4 kg arm held out sideways")


def reference_train(seed=0, updates=30, bug=False):
    """The notebook's training script, fixed (``bug=True``: as the student copy has it).

    Actor-critic on a 1-D reach: a hand at x in [-1, 1] moves 0.1 a per frame towards a
    goal in [-1, 1]; the reward is the velocity reward |x - goal| before the frame minus
    after (metres); 64 episodes of 20 frames per update. Returns the mean episode reward
    (m) of each update's episodes.
    """
    torch.manual_seed(seed)
    g = torch.Generator().manual_seed(seed)
    actor = nn.Sequential(nn.Linear(2, 32), nn.Tanh(), nn.Linear(32, 1))
    critic = nn.Sequential(nn.Linear(2, 32), nn.Tanh(), nn.Linear(32, 1))
    std, n, frames, gamma = 0.3, 64, 20, 0.9
    optimizer = torch.optim.Adam([*actor.parameters(), *critic.parameters()], lr=0.01)
    curve = []
    for _ in range(updates):
        x, goal = torch.rand(n, generator=g) * 2 - 1, torch.rand(n, generator=g) * 2 - 1
        states, actions, rewards = [], [], []
        for _ in range(frames):
            s = torch.stack([x, goal], 1)
            with torch.no_grad():
                a = actor(s)[:, 0] + std * torch.randn(n, generator=g)
            x_next = x + 0.1 * a.clamp(-1, 1)
            states.append(s)
            actions.append(a)
            rewards.append((x - goal).abs() - (x_next - goal).abs())
            x = x_next
        S, A, R = torch.stack(states), torch.stack(actions), torch.stack(rewards)
        returns, running = torch.zeros_like(R), torch.zeros(n)
        for t in reversed(range(frames)):
            if bug:  # the return from t + 1 on: the action of frame t is not credited with its own reward
                returns[t] = running
                running = R[t] + gamma * running
            else:
                running = R[t] + gamma * running
                returns[t] = running
        values = critic(S)[..., 0]
        advantages = (returns - values).detach()
        log_probs = torch.distributions.Normal(actor(S)[..., 0], std).log_prob(A)
        loss = -(log_probs * advantages).mean() + 0.5 * ((values - returns) ** 2).mean()
        optimizer.zero_grad()
        loss.backward()
        optimizer.step()
        curve.append(R.sum(0).mean().item())
    return curve


@lru_cache(maxsize=4)
def _curves(seed: int, updates: int) -> tuple[tuple[float, ...], tuple[float, ...]]:
    """(fixed, buggy) reward curves, computed once per process."""
    return tuple(reference_train(seed, updates)), tuple(reference_train(seed, updates, bug=True))


def check_train_reach(train_reach) -> None:
    """``train(seed, updates)`` -> the mean episode reward of each update: the fixed script's, on seed 0."""
    seed, updates = 0, 30
    fixed, buggy = _curves(seed, updates)
    got = call(train_reach, seed, updates, name="train_reach",
               references={"ch11.reference_train": reference_train, "ch11._curves": _curves})
    try:
        got = [float(v) for v in got]
    except (TypeError, ValueError):
        fail(f"train_reach should return the list of mean episode rewards, one per update, not a {type(got).__name__}")
    if len(got) != updates:
        fail(f"train_reach returned {len(got)} rewards for {updates} updates: keep the script's loop and its return value")
    if is_close(got, fixed, rtol=1e-3, atol=1e-4):
        passed("train_reach", f"the fixed script earns {fixed[-1]:.2f} m an episode after {updates} updates; with the bug "
                        f"it earned {buggy[-1]:.2f} m")
        return
    if is_close(got, buggy, rtol=1e-3, atol=1e-4):
        fail(f"the bug is still there: after {updates} updates an episode earns {got[-1]:.2f} m, where the fixed "
             f"script earns {fixed[-1]:.2f} m (look at what each action is credited with)")
    k = next(i for i, (a, b) in enumerate(zip(got, fixed)) if not is_close(a, b, rtol=1e-3, atol=1e-4))
    fail(f"update {k + 1} earns {got[k]:.4f} m an episode where the fixed script earns {fixed[k]:.4f} m: fix the one "
         f"bug and change nothing else (seed, sizes, the order of the random draws)")


REFERENCE = {"gravity_torque": _written_gravity_torque, "train_reach": reference_train}
"""exercise name -> a correct answer"""

CHECKS = {"gravity_torque": check_gravity_torque, "train_reach": check_train_reach}
"""exercise name -> its check"""


def _references(name):
    """What an answer to exercise ``name`` may not call: the check's own answers."""
    return {"gravity_torque": {"ch11.reference_gravity_torque": reference_gravity_torque,
                               "ch11._written_gravity_torque": _written_gravity_torque}}[name]
