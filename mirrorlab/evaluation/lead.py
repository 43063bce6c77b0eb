"""Leading a moving target: the policy acts on where the target will be, ``frames`` frames ahead.

A tracker that closes the gap to what it sees follows a moving target a few frames behind: at each frame
it sees where the target *is*, and its own inertia (the reacher's and the humanoid's joints are driven by
torques) takes frames to turn a wish into a place. A controller's classic fix is feedforward: aim at the
target extrapolated along its velocity,

    g_led = g + k * v,

with ``g`` the target state, ``v`` the ``target_velocity`` input (per frame, :class:`mirrorlab.envs.moving.
TargetMotion`) and ``k`` the lead in frames. Nothing is trained: the same network acts on a target
``k`` frames ahead, so a still target (``v = 0``) is unchanged and the still-pose counts stay what they
were. ``k`` is chosen on the validation sequences (docs/decisions.md, "Tracking"): :func:`choose_lead`, the
rule that set :data:`TRACKING_LEAD`, :data:`HUMANOID_LEAD`, :data:`DANCE_LEAD` and :data:`THESIS_DANCE_LEAD`.
"""
from __future__ import annotations

import tempfile
from pathlib import Path

import torch
from torch import nn

from mirrorlab.core.errors import MirrorlabError
from mirrorlab.envs import get_agent
from mirrorlab.envs.sequences import record_sequences
from mirrorlab.evaluation.tracking import evaluate_moving


class Lead(nn.Module):
    """``policy`` acting on its target led ``frames`` frames along the target's velocity (see the module
    docstring). Acts, and can be evaluated, like the policy it wraps (which it shares, not copies)."""

    def __init__(self, policy: nn.Module, frames: float):
        super().__init__()
        keys = set(policy.obs_keys)
        if not {"target_state", "target_velocity"} <= keys:
            raise MirrorlabError(f"--lead needs a tracking policy, one that reads target_state and target_velocity; "
                                 f"this one reads {', '.join(policy.obs_keys)}")
        if not frames >= 0:
            raise MirrorlabError(f"--lead {frames}: give the frames to lead the target by, 0 or more")
        self.policy, self.frames, self.obs_keys = policy, float(frames), policy.obs_keys

    def led(self, obs: dict[str, torch.Tensor]) -> dict[str, torch.Tensor]:
        """``obs`` with ``target_state`` (B, F) moved ``frames`` frames along ``target_velocity`` (B, F)."""
        return {**obs, "target_state": obs["target_state"] + self.frames * obs["target_velocity"]}

    def forward(self, obs: dict[str, torch.Tensor], **kwargs):
        return self.policy(self.led(obs), **kwargs)

    @torch.no_grad()
    def act(self, obs: dict[str, torch.Tensor], deterministic: bool = True) -> torch.Tensor:
        return self.policy.act(self.led(obs), deterministic)


# --- the rule that sets a tracker's lead -------------------------------------------------------------------

LEAD_VALIDATION_SEED = 12
"""the seed of the random movement recorded as the lead's validation sequences (never trained on or reported)"""
LEAD_VALIDATION_SEQUENCES = 30
LEAD_VALIDATION_START_SEED = 10001
"""the agents' start poses on the validation sequences"""


LAG_BOUND = 2
"""frames: the most a tracker may lag its target at n = 1 (the lag :func:`choose_lead` holds a lead to). A tracker
"follows" a target when it is where the target was at most this many frames ago; the mean potential alone
would trade frames of lag for a millimetre (docs/decisions.md, "Tracking")"""


def choose_lead(policy, env: str, env_kwargs: dict, leads,
                sequences: int = LEAD_VALIDATION_SEQUENCES, lag_bound: int = LAG_BOUND) -> tuple[int, list]:
    """The rule that sets a tracker's lead, on ``sequences`` validation sequences at n = 1 (random movement of
    :data:`LEAD_VALIDATION_SEED`, recorded here, exact evaluation): of the ``leads`` (frames) whose led policy
    lags at most ``lag_bound`` frames, the one with the smallest mean potential; when none does, the one with the
    smallest lag (then the smallest mean potential). A tie goes to the smaller lead.
    Returns (that lead, each lead's summary)."""
    with tempfile.TemporaryDirectory() as tmp:
        validation = Path(tmp) / "validation-sequences.npz"
        record_sequences(get_agent(env), sequences, 300, seed=LEAD_VALIDATION_SEED).save(validation)
        swept = [evaluate_moving(Lead(policy, k), env, env_kwargs, moving=1, sequences=sequences,
                                 sequence_set=validation, seed=LEAD_VALIDATION_START_SEED).summary() for k in leads]
    following = [i for i in range(len(leads)) if swept[i]["lag_frames"] <= lag_bound]
    if following:
        best = min(following, key=lambda i: swept[i]["mean_potential"])  # a tie: the first, the smaller lead
    else:
        best = min(range(len(leads)), key=lambda i: (swept[i]["lag_frames"], swept[i]["mean_potential"]))
    return leads[best], swept


TRACKING_LEAD = 1
"""frames the reacher's tracking policy leads its target by in Table 10: :func:`choose_lead`'s pick on the
validation sequences (a test checks it; the sweep is in docs/experiments.md, "Tracking: what was tried")"""
HUMANOID_LEAD = 1
"""frames the humanoid's tracking policy leads its target by: :func:`choose_lead`'s pick on the torso's
validation sequences (a test checks it; the sweep is in docs/experiments.md, "Tracking: what was tried")"""
DANCE_LEAD = 0
"""frames the dance's tracker (recipe ``humanoid-dance-tracking``, on the dance's torso) leads its target by:
:func:`choose_lead`'s pick on the torso's validation sequences, never a clip (a test checks it; the sweep is in
docs/experiments.md, "The dance's tracker"). Taught by a controller that aims a frame ahead, it anticipates on
its own"""
THESIS_DANCE_LEAD = 0
"""the same for the dance's tracker on the thesis's torso (recipe ``humanoid-thesis-dance-tracking``)"""
