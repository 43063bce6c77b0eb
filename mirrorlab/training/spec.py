"""What a training run is, checked once: :class:`RunSpec`.

The ``train`` command, :func:`mirrorlab.training.loop.train`'s keyword form and a recipe's stage
(:mod:`mirrorlab.results.retrain`) all build one :class:`RunSpec` with :meth:`RunSpec.build`: the env resolved
to its agent, every name and setting checked, before any env, network or folder is made. Training then
reads the spec and checks nothing again.

A refused choice raises :class:`BadChoice`, a :class:`MirrorlabError` naming the field it came from, so that
the command line can put its flag in front (``--env: unknown env 'x': choose one of ...``) and the library
keeps the bare message.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

from mirrorlab.core.errors import MirrorlabError, unknown_name
from mirrorlab.envs import get_agent
from mirrorlab.envs.body import AgentSpec
from mirrorlab.envs.humanoid_body import BODIES
from mirrorlab.envs.mirror import FEATURES, TARGET_SAMPLING
from mirrorlab.envs.moving import training_env_kwargs
from mirrorlab.envs.rewards import get_reward
from mirrorlab.training.kickstart import COMPUTED_TORQUE
from mirrorlab.learning.networks import NETWORKS, TRACKING_APPROACHES, PixelPolicyNet
from mirrorlab.learning.settings import Settings, get_preset
from mirrorlab.training.curricula import training_wrappers

APPROACHES = NETWORKS
"""every approach ``train`` builds (the thesis's three and mirrorlab's tracking network)"""
BEST_BY = ("score", "poses")
"""what can pick best.pt (the ``best_by`` setting)"""


class BadChoice(MirrorlabError):
    """A choice :meth:`RunSpec.build` refused; ``field`` names it (the command line's flag is ``--field``)."""

    def __init__(self, field: str, message: str):
        super().__init__(message)
        self.field = field


def check_settings(settings: Settings, approach: str) -> None:
    """One-line errors for settings that do not go together, before any work."""
    harness, ext = settings.harness, settings.extensions
    if harness.best_by not in BEST_BY:
        raise unknown_name("best_by", harness.best_by, BEST_BY)
    if harness.best_by == "poses" and not harness.test_poses:
        raise MirrorlabError("best_by=poses needs periodic test poses: set test_poses to a positive number")
    curriculum = settings.curriculum
    training_wrappers(curriculum.retry_missed, curriculum.train_episode_frames)  # checks the curriculum's values
    # moving targets: a bad rate or pool is a one-line error
    training_env_kwargs(curriculum.moving, curriculum.retry_missed, curriculum.train_sequences)
    if ext.init_pixels and not issubclass(APPROACHES[approach], PixelPolicyNet):
        raise MirrorlabError(f"init_pixels is for the pixel approaches (semi-modular, combined): the {approach} "
                             f"network has no convolutions")
    if ext.init_action_gain != 1.0 and not ext.init_policy:
        raise MirrorlabError("init_action_gain scales the policy a run starts from: add --set init_policy=PATH, or "
                             "leave init_action_gain at 1")
    if ext.teacher_coef > 0 and not ext.teacher:
        raise MirrorlabError("teacher_coef needs a teacher: add --set teacher=PATH (a modular run's checkpoint)")
    if ext.teacher and ext.teacher_coef <= 0:
        raise MirrorlabError("a teacher needs a weight: add --set teacher_coef=1 (or another positive number)")
    if approach == "tracking-residual" and not ext.init_policy:
        raise MirrorlabError("approach tracking-residual grows from a still-target policy, which it keeps frozen: "
                             "add --set init_policy=PATH (a modular run's checkpoint)")
    if ext.teacher_lead and ext.teacher != COMPUTED_TORQUE:
        raise MirrorlabError(f"teacher_lead leads a controller teacher: add --set teacher={COMPUTED_TORQUE} "
                             f"(a checkpoint teacher acts as it was trained)")
    if ext.teacher_still and not ext.teacher:
        raise MirrorlabError("teacher_still needs a teacher: add --set teacher=PATH (a still-target run's checkpoint)")
    if ext.teacher_still and approach not in TRACKING_APPROACHES:
        raise MirrorlabError(f"teacher_still teaches on the frames whose target is still, which only a tracking "
                             f"network sees (its target_velocity): use --approach tracking, or leave it out")


@dataclass(frozen=True)
class RunSpec:
    """One training run, every choice checked (:meth:`build` makes it; :func:`mirrorlab.training.loop.train`
    runs it)."""

    agent: AgentSpec
    """the env, resolved once to its agent"""
    approach: str
    """the network (a key of :data:`APPROACHES`)"""
    preset: str
    """the PPO preset the settings start from"""
    settings: Settings
    """the preset with ``overrides`` applied, checked by :func:`check_settings` (a resumed run reads its own
    from its last.pt instead)"""
    reward: str
    targets: str
    """still targets' sampling (visited, balanced, uniform) or one of the agent's named poses"""
    features: str | None
    """what state and target are made of: None for the agent's own, else key_points or joint_angles"""
    frames: int
    """total environment frames (all training envs together)"""
    seed: int
    out: Path
    """the run folder (log.csv, last.pt, best.pt)"""
    resume: bool = False
    """continue the run in ``out`` from its last.pt"""
    body: str | None = None
    """the humanoid torso's motors: None for the thesis's, "dance" for the dance's (``HumanoidEnv(body=...)``)"""
    overrides: dict = field(default_factory=dict)
    """the settings given by name (``{"lr": 1e-4}``; teacher, init_policy and init_pixels are paths), as given"""

    @property
    def env(self) -> str:
        """The env's short name ("reacher")."""
        return self.agent.name

    @property
    def env_kwargs(self) -> dict:
        """The env's keyword arguments, as run.json and the checkpoints record them: ``features`` only when
        given, so that older runs' env_kwargs (and --resume checks) stay as they were."""
        return {"reward": self.reward, "targets": self.targets, **({"features": self.features} if self.features else {}),
                **({"body": self.body} if self.body else {})}

    @classmethod
    def build(cls, env: str = "reacher", approach: str = "modular", preset: str = "tuned", frames: int = 1_000_000,
              seed: int = 0, out: str | Path = "runs/reacher", resume: bool = False, reward: str = "velocity",
              targets: str = "visited", overrides: dict | None = None, features: str | None = None,
              body: str | None = None) -> "RunSpec":
        """The checked spec of a run of ``approach`` on ``env``: a bad name is a :class:`BadChoice`, settings
        that do not go together a :class:`MirrorlabError`, both one line."""
        try:
            agent = get_agent(env)
        except MirrorlabError as e:
            raise BadChoice("env", str(e)) from None
        _choose("approach", approach, APPROACHES)
        try:
            get_preset(preset)
        except MirrorlabError as e:
            raise BadChoice("preset", str(e)) from None
        try:
            get_reward(reward)
        except MirrorlabError as e:
            raise BadChoice("reward", str(e)) from None
        _choose("targets", targets, (*TARGET_SAMPLING, *agent.named_poses), "target sampling")
        if features is not None:
            _choose("features", features, FEATURES)
            if features == "key_points" and not agent.key_points:
                raise BadChoice("features", f"{env} has no key points: use --features joint_angles (or leave it out)")
        if body is not None:
            if agent.name != "humanoid":
                raise BadChoice("body", f"{env} has one body: use --body with --env humanoid (it chooses the torso's motors), "
                                         f"or leave it out")
            _choose("body", body, BODIES, "humanoid body")
        if frames <= 0:
            raise MirrorlabError(f"--frames {frames} must be a positive number of frames")
        overrides = dict(overrides or {})
        settings = get_preset(preset, **overrides)
        check_settings(settings, approach)
        return cls(agent=agent, approach=approach, preset=preset, settings=settings, reward=reward, targets=targets,
                   features=features, body=body, frames=frames, seed=seed, out=Path(out), resume=resume, overrides=overrides)


def _choose(name: str, value: str, choices, kind: str | None = None) -> None:
    """``value`` of field ``name`` must be one of ``choices``; else the :class:`BadChoice` listing them."""
    if value not in choices:
        raise BadChoice(name, str(unknown_name(kind or name, value, choices)))
