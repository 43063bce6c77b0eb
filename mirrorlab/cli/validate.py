"""Checks of the command line's values: a bad one ends in one line naming its flag and the fix.

Three kinds of check, each where it can first be made:

- numbers, as argparse parses them: ``add_argument("--poses", type=whole(1, "poses"))``
  refuses ``--poses 0`` and ``--poses abc`` alike, before the command starts;
- names, paths and what depends on several flags, at the start of the command, before
  it makes an env or a folder: :func:`choose` (its choices live in the modules that use
  them), :func:`existing` and :func:`writable`, and :func:`flag` to attribute a library
  check's error to the flag it came from;
- PPO settings given as ``--set FIELD=VALUE``, by :func:`parse_overrides`, each field with
  its own check (:func:`ppo_settings`).

Every message reads ``--flag: what is wrong: the fix``.
"""
from __future__ import annotations

import argparse
import math
from contextlib import contextmanager
from pathlib import Path

from mirrorlab.core.errors import MirrorlabError, unknown_name
from mirrorlab.envs.moving import TRAINING_SEQUENCES, parse_moving
from mirrorlab.learning.networks import TRACKING_APPROACHES
from mirrorlab.training.kickstart import COMPUTED_TORQUE
from mirrorlab.training.loop import VECTOR_MODES
from mirrorlab.training.spec import BEST_BY

SEED_MAX = 2**32 - 1
"""the largest seed numpy's global generator takes (``np.random.seed``)"""


class BadValue(MirrorlabError, argparse.ArgumentTypeError):
    """A value its check refused. argparse prints an ArgumentTypeError's own message
    (any other ValueError from a ``type=`` would become "invalid value")."""


def whole(least: int, unit: str = "", most: int | None = None):
    """A check (text -> int) for a whole number from ``least`` (up to ``most``) of ``unit``."""
    wanted = f"{least} or more {unit}".rstrip() if most is None else f"{unit or 'a whole number'} from {least} to {most}"

    def check(text: str) -> int:
        try:
            n = int(text)
        except ValueError:
            raise BadValue(f"{text!r} is not a whole number: give {wanted}") from None
        if n < least or (most is not None and n > most):
            raise BadValue(f"{n} is {'too small' if n < least else 'too large'}: give {wanted}")
        return n

    return check


SEED = whole(0, "a seed", most=SEED_MAX)
POSES = whole(1, "poses")
FRAMES = whole(1, "frames")


def real(above: float | None = None, least: float | None = None, below: float | None = None,
         most: float | None = None):
    """A check (text -> float) for a finite number within the bounds given (``above`` and
    ``below`` exclusive, ``least`` and ``most`` inclusive). NaN and inf are never meant."""
    bounds = [(b, word, ok) for b, word, ok in ((above, "above", float.__gt__), (least, "at least", float.__ge__),
                                                 (below, "below", float.__lt__), (most, "at most", float.__le__))
              if b is not None]
    wanted = "a number " + " and ".join(f"{word} {b:g}" for b, word, _ in bounds) if bounds else "a number"

    def check(text: str) -> float:
        try:
            x = float(text)
        except ValueError:
            raise BadValue(f"{text!r} is not a number: give {wanted}") from None
        if not math.isfinite(x):
            raise BadValue(f"{text} is not a finite number: give {wanted}")
        if not all(ok(x, float(b)) for b, _, ok in bounds):
            raise BadValue(f"{x:g} is out of range: give {wanted}")
        return x

    return check


def one_of(kind: str, choices):
    """A check (text -> text) for one of ``choices``."""
    def check(text: str) -> str:
        if text not in choices:
            raise BadValue(str(unknown_name(kind, text, choices)))
        return text

    return check


def boolean(text: str) -> bool:
    """true/false/1/0 (any case) -> bool."""
    if text.lower() not in ("true", "false", "1", "0"):
        raise BadValue(f"{text!r} is not true or false: give true or false")
    return text.lower() in ("true", "1")


def checkpoint_or_none(text: str) -> str:
    """A checkpoint file to start from, or "" for none."""
    if text and not Path(text).is_file():
        raise BadValue(f"{text} is not a file: give a checkpoint (a run's best.pt), or nothing for none")
    return text


def teacher_or_none(text: str) -> str:
    """A teacher: a checkpoint file, the agent's own ``computed-torque`` controller, or "" for none."""
    if text and text != COMPUTED_TORQUE and not Path(text).is_file():
        raise BadValue(f"{text} is not a file: give a checkpoint (a run's best.pt), {COMPUTED_TORQUE} (the "
                       f"agent's own controller), or nothing for none")
    return text


@contextmanager
def flag(name: str):
    """Attribute a :class:`MirrorlabError` raised inside to the flag ``name``:
    ``with flag("--env"): get_agent(a.env)`` -> ``--env: unknown env 'x': choose one of ...``."""
    try:
        yield
    except MirrorlabError as e:
        raise MirrorlabError(f"{name}: {e}") from None


def choose(name: str, value: str, choices, kind: str | None = None) -> str:
    """``value`` of flag ``name`` if it is one of ``choices``; else the error listing them."""
    with flag(name):
        return one_of(kind or name.lstrip("-"), choices)(value)


def existing(name: str, path, kind: str = "file", fix: str = "") -> Path:
    """The path given to flag ``name``, which must be an existing ``kind`` ("file" or "folder")."""
    p = Path(path)
    if not (p.is_file() if kind == "file" else p.is_dir()):
        problem = "does not exist" if not p.exists() else f"is not a {kind}"
        raise MirrorlabError(f"{name}: {path} {problem}: {fix or f'give an existing {kind}'}")
    return p


def writable(name: str, path, kind: str = "file", suffixes: tuple[str, ...] = (), fix: str = "") -> Path:
    """The path given to flag ``name``, where a ``kind`` ("file" or "folder") is to be written:
    not an existing thing of the other kind, nor inside a file, and ending in one of ``suffixes``
    (``fix`` says which, when they are too many to list)."""
    p = Path(path)
    if p.exists() and p.is_dir() != (kind == "folder"):
        raise MirrorlabError(f"{name}: {path} is a {'folder' if p.is_dir() else 'file'}: give a {kind} to write")
    inside = next((q for q in p.parents if q.exists()), None)
    if inside is not None and not inside.is_dir():
        raise MirrorlabError(f"{name}: {path} is inside the file {inside}: give a {kind} in a folder")
    if suffixes and p.suffix.lower() not in suffixes:
        fix = fix or f"give a file name ending in {' or '.join(suffixes)}"
        raise MirrorlabError(f"{name}: {path}: {fix}")
    return p


def ppo_settings() -> dict:
    """The check of every training setting ``--set FIELD=VALUE`` may give, by name
    (the fields of :class:`mirrorlab.learning.settings.Settings`' configs; the tests hold the two to the same names).
    Bounds are what keeps training meaningful: 0 environments or a NaN learning rate
    crash or train nothing, ``gamma`` above 1 diverges."""
    count, positive, weight = whole(1), real(above=0), real(least=0)
    fraction = real(least=0, most=1)
    return {
        "num_envs": count, "rollout_steps": count, "epochs": count, "minibatch_size": count,
        "gamma": fraction, "gae_lambda": fraction, "clip": positive, "lr": positive, "anneal_lr": boolean,
        "adam_eps": positive, "value_coef": weight, "entropy_coef": weight, "max_grad_norm": positive,
        "norm_adv": boolean, "clip_value": boolean, "std_start": positive, "std_end": positive,
        "learned_std": boolean, "obs_norm": boolean, "zero_at_target": boolean, "init_action_gain": positive,
        "init_policy": checkpoint_or_none, "init_pixels": checkpoint_or_none, "hidden": count,
        "separate_critic": boolean, "ortho_init": boolean, "reward_scale": positive,
        "bootstrap_truncation": boolean, "aux_target_coef": weight, "teacher": teacher_or_none,
        "teacher_coef": weight, "teacher_lead": weight, "teacher_still": boolean, "vector": one_of("vector mode", VECTOR_MODES), "test_every": count,
        "test_episodes": count, "test_poses": whole(0), "retry_missed": real(least=0, below=1),
        "train_episode_frames": whole(0), "best_by": one_of("best_by", BEST_BY), "moving": parse_moving,
        "train_sequences": one_of("train_sequences", TRAINING_SEQUENCES),
    }


def parse_overrides(items: list[str]) -> dict:
    """``--set FIELD=VALUE`` items -> {field: checked value}."""
    checks, out = ppo_settings(), {}
    for item in items:
        key, eq, text = item.partition("=")
        if not eq:
            raise MirrorlabError(f"--set {item}: give FIELD=VALUE, e.g. --set lr=1e-4")
        if key not in checks:
            raise MirrorlabError(f"--set {item}: {unknown_name('PPO setting', key, checks)}")
        with flag(f"--set {item}"):
            out[key] = checks[key](text)
    return out


def naoqi_url(name: str, url: str) -> str:
    """A NAOqi URL, ``tcp://HOST:PORT`` or ``tcps://HOST:PORT`` (port 0 to 65535)."""
    scheme, sep, rest = url.partition("://")
    host, _, port = rest.rpartition(":")
    if not sep or scheme not in ("tcp", "tcps") or not host or not port.isdigit() or int(port) > 65535:
        raise MirrorlabError(f"{name}: {url!r} is not a NAOqi URL: give a URL like tcp://127.0.0.1:9559 (tcp://HOST:PORT; "
                             f"tcps://IP:9503 for NAOqi 2.9)")
    return url


def check_lead(lead: float | None, ckpt: dict, checkpoint: str) -> None:
    """--lead needs a policy that reads the target's velocity: checked on the checkpoint ``ckpt`` (read from
    the path ``checkpoint``), before any env."""
    if lead is not None and ckpt.get("approach") not in TRACKING_APPROACHES:
        raise MirrorlabError(f"--lead needs a tracking policy, one that reads target_velocity; {checkpoint} is "
                             f"{ckpt.get('approach')}: give a policy trained with --approach tracking, or leave --lead out")
