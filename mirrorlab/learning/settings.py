"""A training run's settings: PPO's hyperparameters and the rest, one config per concern.

``train`` takes every setting by its own name (``--set gamma=0.99``, ``overrides={"teacher_coef": 1.0}``)
and :func:`get_preset` puts each into the config it belongs to:

- :class:`mirrorlab.learning.ppo.PPOConfig`: PPO itself (the rollout, GAE, the clipped update, the action spread);
- :class:`NetworkConfig`: the network's width and initialisation;
- :class:`HarnessConfig`: how training runs and checks itself: the vector env, the periodic tests and
  what picks ``best.pt``;
- :class:`Curriculum`: what the training envs show besides the task (:mod:`mirrorlab.training.curricula`);
- :class:`Extensions`: mirrorlab's additions to PPO, each in a module of its own: starting from
  another run (:mod:`mirrorlab.training.graft`), the auxiliary target read-out (:mod:`mirrorlab.learning.auxiliary`), the
  teacher (:mod:`mirrorlab.training.kickstart`) and the mean that is zero at the target
  (:mod:`mirrorlab.learning.zero_at_target`).

Two presets: ``thesis`` (the thesis's values, Tables 3-4) and ``tuned`` (what learns fastest on a 2-core
CPU), plus ``fast`` (the tuned preset with narrower layers and more envs, for wall-clock time). A run records its
settings as one flat dict (:meth:`Settings.flat`, the checkpoint's ``"ppo"`` entry).
"""
from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field, fields, replace

from mirrorlab.core.errors import MirrorlabError, unknown_name
from mirrorlab.learning.ppo import PPOConfig


@dataclass(frozen=True)
class NetworkConfig:
    """The shape and initialisation of the approach's network (:func:`mirrorlab.learning.networks.make_network`)."""

    hidden: int = 256
    """width of the two hidden layers"""
    separate_critic: bool = False
    """give the value its own hidden layers instead of sharing the policy's"""
    ortho_init: bool = False
    """orthogonal initialisation (gain sqrt 2; policy head 0.01; value head 1)"""


@dataclass(frozen=True)
class HarnessConfig:
    """How a training run steps its envs, tests itself and picks ``best.pt``."""

    vector: str = "async"
    """"async" (one process per environment) or "sync" (all in this process)"""
    test_every: int = 200_000
    """frames between the periodic tests that pick the best checkpoint"""
    test_episodes: int = 5
    """episodes per periodic test (mean episode reward, deterministic actions)"""
    test_poses: int = 40
    """poses per periodic pose evaluation (the log's ``test_poses_reached``; 0: none)"""
    best_by: str = "score"
    """what picks best.pt among the periodic tests: "score" (the thesis's test: mean episode reward)
    or "poses" (most of the ``test_poses`` reached, the score breaking ties)"""


@dataclass(frozen=True)
class Curriculum:
    """What the training envs show besides the task; the periodic tests and the evaluation never see it."""

    retry_missed: float = 0.0
    """the probability that a target missed at the end of a training episode (final potential at least
    0.1) is the next episode's target too (:class:`mirrorlab.training.curricula.RetryMissed`)"""
    train_episode_frames: int = 0
    """frames per training episode (0: the env's own, 300): shorter episodes spend fewer frames holding
    a reached pose and more approaching one, which is what the pose evaluation times"""
    moving: float | tuple | None = None
    """moving targets (thesis 5.1, Table 10), the env's ``moving``: the frames n each pose of a train-pool
    sequence is shown (1: a new pose every frame, ``math.inf``: a still pose of a sequence), or a tuple of
    rates, one drawn per episode (:data:`mirrorlab.envs.moving.MOVING_SCHEDULE`). None: still targets from the
    pose pool. The periodic tests keep still poses, so best.pt compares with the static runs'
    (:func:`mirrorlab.envs.moving.training_env_kwargs`)"""
    train_sequences: str = "train"
    """where ``moving``'s sequences come from: "train" (the agent's own random movement), "synthetic" (smooth
    random joint paths at a dance's speed, :mod:`mirrorlab.envs.synthetic_motion`) or "train+synthetic" (both);
    never a clip (:data:`mirrorlab.envs.moving.TRAINING_SEQUENCES`)"""


@dataclass(frozen=True)
class Extensions:
    """mirrorlab's additions to PPO; each is off by default."""

    init_policy: str = ""
    """a ``train`` checkpoint to start from instead of random weights: the same env and approach (a
    fine-tune), or a modular one grafted into a semi-modular or combined network (:mod:`mirrorlab.training.graft`)"""
    init_pixels: str = ""
    """a pixel reader's best.pt (``understand --network pixels`` or ``target-pixels``) to start a pixel
    network's convolutions from, and the auxiliary read-out from its target read-out"""
    aux_target_coef: float = 0.0
    """weight of the auxiliary target read-out's loss, for pixel networks that are not told the target
    state (combined): :mod:`mirrorlab.learning.auxiliary`"""
    teacher: str = ""
    """a state-only policy's checkpoint whose action means this run's policy learns to match
    (kickstarting, :mod:`mirrorlab.training.kickstart`); "" for none"""
    teacher_coef: float = 0.0
    """weight of the teacher loss"""
    teacher_lead: float = 0.0
    """frames a controller teacher (``teacher=computed-torque``) aims ahead of its target, along the target's
    joint velocity (the privileged ``target_joint_velocity``): 1 on a path that moves every frame puts the body
    on the target when the frame ends, as :func:`mirrorlab.control.ceiling.computed_torque` does, and teaches
    the student to anticipate"""
    teacher_still: bool = False
    """teach only on the frames whose target is still (its ``target_velocity`` zero): a tracker keeps its
    still-target teacher's actions there and is free where the target moves"""
    zero_at_target: bool = False
    """act with the network's mean minus the mean it gives when its target is where it already is:
    :mod:`mirrorlab.learning.zero_at_target`"""
    init_action_gain: float = 1.0
    """the ``init_policy``'s action mean multiplied by this at the start (its mean layer scaled,
    :func:`mirrorlab.training.graft.scale_action_mean`): a tracker grown from a still-target policy that approaches
    its targets too slowly to keep up starts faster; PPO trains on from there"""


GROUPS = {"ppo": PPOConfig, "network": NetworkConfig, "harness": HarnessConfig, "curriculum": Curriculum,
          "extensions": Extensions}
"""each config of :class:`Settings`, by its attribute name"""
OWNER = {f.name: group for group, cls in GROUPS.items() for f in fields(cls)}
"""setting name -> the config that holds it"""
RETIRED = {"target_offset": False}
"""settings older runs record that no longer exist, with the only value they may hold"""


@dataclass(frozen=True)
class Settings:
    """Every setting of a training run, one config per concern (see the module docstring)."""

    ppo: PPOConfig = field(default_factory=PPOConfig)
    network: NetworkConfig = field(default_factory=NetworkConfig)
    harness: HarnessConfig = field(default_factory=HarnessConfig)
    curriculum: Curriculum = field(default_factory=Curriculum)
    extensions: Extensions = field(default_factory=Extensions)

    def __getattr__(self, name: str):
        """Any setting by its own name (``settings.gamma`` is ``settings.ppo.gamma``), read-only."""
        group = OWNER.get(name)
        if group is None:
            raise AttributeError(f"no setting {name!r}: choose from {', '.join(sorted(OWNER))}")
        return getattr(object.__getattribute__(self, group), name)

    def with_(self, **settings) -> "Settings":
        """A copy with some settings, named as ``train`` names them, replaced."""
        unknown = sorted(set(settings) - set(OWNER))
        if unknown:
            raise MirrorlabError(f"unknown PPO setting {unknown[0]!r}: choose from {', '.join(sorted(OWNER))}")
        groups = {}
        for group in GROUPS:
            mine = {k: v for k, v in settings.items() if OWNER[k] == group}
            groups[group] = replace(getattr(self, group), **mine) if mine else getattr(self, group)
        return Settings(**groups)

    def flat(self) -> dict:
        """Every setting by its name, as run.json and the checkpoints record them."""
        return {k: v for group in GROUPS for k, v in asdict(getattr(self, group)).items()}

    @classmethod
    def from_flat(cls, record: dict) -> "Settings":
        """The settings a run recorded (:meth:`flat`); a retired setting at its only value is dropped."""
        record = dict(record)
        for name, only in RETIRED.items():
            if name in record and record.pop(name) != only:
                raise MirrorlabError(f"this run was trained with {name}={not only}, a setting mirrorlab no longer "
                                     f"has: retrain it without")
        return cls().with_(**record)


# --- the presets ----------------------------------------------------------------------------------------------

PRESETS: dict[str, Settings] = {
    "thesis": Settings(),
    # what learns fastest on the reacher, each change measured from the thesis's values (docs/decisions.md,
    # "Presets"; docs/experiments.md, "PPO and the presets")
    "tuned": Settings(
        ppo=PPOConfig(num_envs=8, rollout_steps=256, epochs=10, minibatch_size=256, gamma=0.95, gae_lambda=0.9,
                      lr=3e-4, anneal_lr=True, adam_eps=1e-5, value_coef=0.5, max_grad_norm=0.5,
                      std_start=math.exp(-0.6), learned_std=True, obs_norm=True, reward_scale=10.0,
                      bootstrap_truncation=True),
        network=NetworkConfig(separate_critic=True, ortho_init=True),
        harness=HarnessConfig(test_every=50_000),
        extensions=Extensions(aux_target_coef=10.0),
    ),
}
# for wall-clock time on one core (benchmarks/race.py races it against SB3): the tuned preset with hidden layers of
# 128 instead of 256, a quarter of the work in the widest layer of the update's 80 minibatch steps, and 16 envs
# of 128 steps instead of 8 of 256 (the same 2,048 frames an update), so each policy call of the rollout serves
# twice the frames. Chosen on training seeds 11 and 12 of the reacher, never the race's: docs/decisions.md, "Presets"
PRESETS["fast"] = PRESETS["tuned"].with_(hidden=128, num_envs=16, rollout_steps=128)


def get_preset(name: str, **settings) -> Settings:
    """The preset called ``name`` with some settings (by their names) replaced."""
    if name not in PRESETS:
        raise unknown_name("preset", name, PRESETS)
    return PRESETS[name].with_(**settings)
