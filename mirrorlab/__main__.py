"""The command line: ``python -m mirrorlab COMMAND ...`` (or ``mirrorlab COMMAND``).

Commands:
  train      train an approach on an env with PPO (progress bar, CSV log, checkpoints, --resume)
  evaluate   pose evaluation of a checkpoint (JSON with --json, else a short table); --moving N: tracking
  dataset    make the understanding dataset (pictures of the agent's own poses and their states)
  understand train the understanding network on a dataset (progress bar, log.csv, best.pt, --resume)
  poses      write a pose set (poses visited under random movement) to a .npz file, or a sequence pool
  reproduce  evaluate the shipped checkpoints and write the results table and figures
             (--retrain: remake every result from its recipe, locally or on Ray)
  student-copy  write the notebooks with their solutions replaced by `raise NotImplementedError()`
  serve-pepper  serve the simulated Pepper as NAOqi services (ALMotion, ALRobotPosture, ALVideoDevice)
  drive      run a trained Pepper policy on whatever answers NAOqi at a URL (serve-pepper or a robot)
  clip       a motion-capture clip's arms retargeted onto an agent: its demands and the one-frame-behind
             baseline (--out: the target sequence as .npz)
  dance      a trained humanoid or Pepper policy follows a clip: joint, elbow and wrist errors, lag, the
             one-frame-behind baseline (--video: the human, the agent and its target side by side)

A mistake in the input ends with one line on stderr naming the problem and the fix.
"""
from __future__ import annotations

import argparse
import re
import sys

from mirrorlab.cli import (clip, dance, dataset, drive, evaluate, poses, reproduce, serve_pepper, student_copy, train,
                           understand)
from mirrorlab.core.errors import MirrorlabError, unknown_name

COMMANDS = {"train": train, "evaluate": evaluate, "dataset": dataset, "understand": understand, "poses": poses,
            "reproduce": reproduce, "student-copy": student_copy, "serve-pepper": serve_pepper, "drive": drive,
            "clip": clip, "dance": dance}
"""command name -> its module in :mod:`mirrorlab.cli` (``add_parser(subparsers)`` adds its flags, ``run(args)``
runs it and returns the exit code)"""


class Parser(argparse.ArgumentParser):
    """argparse whose own errors (a missing value, an unknown choice...) are one-line
    :class:`MirrorlabError`s naming the flag and the fix, without the usage dump."""

    def error(self, message: str):
        raise MirrorlabError(_one_line(message, self.prog))


def _one_line(message: str, prog: str) -> str:
    """argparse's error ``message`` as ``--flag: what is wrong: the fix``."""
    see = f"see `{prog} --help`"
    if m := re.fullmatch(r"argument (\S+): (.*)", message):
        name, problem = m[1].split("/")[-1], m[2]
        if c := re.fullmatch(r"invalid choice: '(.*)' \(choose from (.*)\)", problem):
            choices = [s.strip("'") for s in c[2].split(", ")]
            error = str(unknown_name(name.lstrip("-"), c[1], choices))
            return f"{name}: {error}" if name.startswith("-") else error  # the command itself has no flag
        if problem.startswith("expected"):
            return f"{name}: no value given: put one after {name} ({see})"
        if problem.startswith("ignored explicit argument"):
            return f"{name}: takes no value: give {name} alone"
        return f"{name}: {problem}"
    if m := re.fullmatch(r"the following arguments are required: (.*)", message):
        return f"{m[1]}: missing: give {m[1]} ({see})"
    if m := re.fullmatch(r"ambiguous option: (\S+) could match (.*)", message):
        return f"{m[1]}: ambiguous: use one of {m[2]}"
    return f"{message}: {see}"


def build_parser() -> Parser:
    parser = Parser(prog="python -m mirrorlab", description=__doc__.split("\n")[0])
    sub = parser.add_subparsers(dest="command")
    for command in COMMANDS.values():
        command.add_parser(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    try:
        a, extra = parser.parse_known_args(argv)
        if a.command is None:
            raise MirrorlabError(f"no command given: choose one of {', '.join(COMMANDS)} (see `{parser.prog} --help`)")
        if extra:
            raise MirrorlabError(f"{extra[0]}: {a.command} takes no such argument: use "
                                 f"`{parser.prog} {a.command} --help` to list what it takes")
        return COMMANDS[a.command].run(a)
    except MirrorlabError as e:
        print(f"mirrorlab: error: {e}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        return 130


if __name__ == "__main__":
    sys.exit(main())
