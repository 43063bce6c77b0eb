"""Checks for chapter 12, Pepper (thesis 2.7, 3.2, 3.9, Table 2).

| exercise | the learner writes |
|---|---|
| ``next_command(command, action, low, high, max_speeds, frame_s)`` | Pepper's incremental-angle command after one frame |
| ``zero_at_target_mean(net, obs)`` | the action mean that is zero at the target, a(s, g) = mu(s, g) - mu(s, g := pose of s) |

The references are mirrorlab's: :class:`mirrorlab.envs.actuators.IncrementalAngleActuator`
(5 % of the range per unit action, at most 10 % of max speed per frame, clipped
to the limits) and :class:`mirrorlab.learning.zero_at_target.ZeroAtTargetPolicy`.
``REFERENCE`` holds correct answers (the tests feed them to the checks).
"""
from __future__ import annotations

import numpy as np

import torch

from mirrorlab.learning import zero_at_target
from mirrorlab.course.exercises import Rules, call, expect_answer, expect_same_dtype, fail, passed
from mirrorlab.envs.actuators import IncrementalAngleActuator
from mirrorlab.envs.pepper import JOINT_RANGES, MAX_SPEEDS, STAND_INIT
from mirrorlab.learning.networks import CoordinationNet

ZERO_RULES = Rules(forbidden_objects=((zero_at_target.at_target, "build the still observation yourself"),
                                      (zero_at_target.pose_part, "take the pose part of the state yourself")),
                   keep=("obs",))

COMMAND_RULES = Rules(forbidden={"IncrementalAngleActuator": "write the two clips yourself, the actuator is what "
                                                             "the check compares with"})

STEP_FRACTION = 0.05
SPEED_FRACTION = 0.1


def reference_next_command(command, action, low, high, max_speeds, frame_s):
    """clip(command + clip(5 % range * a, +-10 % max speed * frame), low, high)."""
    command, action, low, high, speeds = (np.asarray(x, dtype=np.float64) for x in (command, action, low, high, max_speeds))
    delta = STEP_FRACTION * (high - low) * action
    reach = SPEED_FRACTION * speeds * frame_s
    return np.clip(command + np.clip(delta, -reach, reach), low, high)


def _cases():
    low, high = np.array(JOINT_RANGES).T
    rng = np.random.default_rng(12)
    yield np.array(STAND_INIT), np.zeros(12), low, high, np.array(MAX_SPEEDS), 0.05
    yield np.array(STAND_INIT), np.full(12, 0.1), low, high, np.array(MAX_SPEEDS), 0.05
    yield np.array(STAND_INIT), rng.uniform(-1, 1, 12), low, high, np.array(MAX_SPEEDS), 0.05
    yield high - 0.01, np.ones(12), low, high, np.array(MAX_SPEEDS), 0.05
    yield low + 0.005, -np.full(12, 0.05), low, high, np.array(MAX_SPEEDS), 0.05


def check_next_command(fn) -> None:
    for command, action, low, high, speeds, frame_s in _cases():
        want = reference_next_command(command, action, low, high, speeds, frame_s)
        got = call(fn, command.copy(), action.copy(), low, high, speeds, frame_s, name="next_command",
                   rules=COMMAND_RULES, references={"ch12.reference_next_command": reference_next_command,
                                                    "IncrementalAngleActuator": IncrementalAngleActuator})
        delta = STEP_FRACTION * (high - low) * action
        reach = SPEED_FRACTION * speeds * frame_s
        wrong = [
            (command + np.clip(delta, -reach, reach), "the command must stay inside the joint limits: clip it to [low, high]"),
            (np.clip(command + delta, low, high), "one frame at 10 % of max speed cannot move a joint further than "
             "0.1 * max_speed * frame_s: clip the increment to that first"),
            (np.clip(command + np.clip(STEP_FRACTION * action, -reach, reach), low, high),
             "the increment is 5 % of each joint's range (high - low) per unit action, not 0.05 rad"),
            (np.clip(command + np.clip(delta, -speeds * frame_s, speeds * frame_s), low, high),
             "the thesis moved Pepper at 10 % of max speed, not at full speed"),
        ]
        if np.shape(got) == want.shape:
            expect_same_dtype(np.asarray(got), command, "next_command")
        expect_answer(got, want, "next_command(...)", wrong, rtol=1e-7, atol=1e-9)
    passed("next_command")


def reference_zero_at_target_mean(net, obs):
    """mirrorlab's: a ZeroAtTargetPolicy around ``net``, without normalisation."""
    policy = zero_at_target.ZeroAtTargetPolicy(net, 12, std=0.1, learned_std=False)
    with torch.no_grad():
        return policy(obs)[0]


def _written_zero_at_target_mean(net, obs):
    pose = obs["state"][:, : obs["target_state"].shape[1]]
    still = {**obs, "target_state": pose}
    return net(obs)[0] - net(still)[0]


def check_zero_at_target_mean(fn) -> None:
    """``fn(net, obs)``: obs "state" (B, 24), "target_state" (B, 12) -> action means (B, 12), zero at the target."""
    torch.manual_seed(12)
    net = CoordinationNet(24, 12, 12, hidden=32)
    g = torch.Generator().manual_seed(12)
    state, target = torch.randn(6, 24, generator=g) * 0.5, torch.randn(6, 12, generator=g) * 0.5
    state[0, :12] = target[0]  # the first sample is at its target already
    obs = {"state": state, "target_state": target}
    with torch.no_grad():
        got = call(fn, net, obs, name="zero_at_target_mean", rules=ZERO_RULES, references={
            "ch12.reference_zero_at_target_mean": reference_zero_at_target_mean,
            "ch12._written_zero_at_target_mean": _written_zero_at_target_mean,
            "mirrorlab.learning.zero_at_target.ZeroAtTargetPolicy": zero_at_target.ZeroAtTargetPolicy,
            "mirrorlab.learning.zero_at_target.at_target": zero_at_target.at_target,
            "mirrorlab.learning.zero_at_target.pose_part": zero_at_target.pose_part})
    if not isinstance(got, torch.Tensor):
        fail(f"zero_at_target_mean should return the action means as a tensor (B, 12), not a {type(got).__name__}")
    want = reference_zero_at_target_mean(net, obs)
    with torch.no_grad():
        mean = net(obs)[0]
        at = lambda t: net({"state": state, "target_state": t})[0]  # noqa: E731
        wrong = [
            (mean, "zero_at_target_mean returns the network's mean as it is: subtract the mean it gives when the "
                   "target is where the agent already is"),
            (mean - at(torch.zeros_like(target)), "the still target is the agent's own pose, the first 12 numbers "
                                                  "of its state, not zero"),
            (mean - at(state[:, -12:]), "the pose is the first 12 numbers of the state (the joint angles), "
                                        "state[:, :12], not the last"),
            (at(state[:, :12]) - mean, "the sign is flipped: mu(s, g) - mu(s, g := pose of s)"),
        ]
    expect_answer(got, want, "zero_at_target_mean(net, obs)", wrong, rtol=1e-5, atol=1e-6)
    if got[0].abs().max() > 1e-6:
        fail("at the target the action must be exactly zero: the first sample stands on its target")
    passed("zero_at_target_mean", "agrees with mirrorlab's ZeroAtTargetPolicy, exactly 0 at the target")


REFERENCE = {"next_command": reference_next_command, "zero_at_target_mean": _written_zero_at_target_mean}
"""exercise name -> a correct answer"""

CHECKS = {"next_command": check_next_command, "zero_at_target_mean": check_zero_at_target_mean}
"""exercise name -> its check"""
