"""``train``: PPO on an env, into a run folder (progress bar, log.csv, last.pt, best.pt, --resume)."""
from __future__ import annotations

import torch

from mirrorlab.cli.validate import FRAMES, SEED, parse_overrides, whole, writable
from mirrorlab.core.errors import MirrorlabError
from mirrorlab.training.loop import train
from mirrorlab.training.spec import BadChoice, RunSpec


def add_parser(sub) -> None:
    p = sub.add_parser("train", help="train with PPO")
    p.add_argument("--env", default="reacher", help="agent: reacher (default), humanoid or pepper")
    p.add_argument("--approach", default="modular", help="network approach: modular (default), semi-modular, "
                   "combined, or tracking (reads the target's velocity too: for moving targets)")
    p.add_argument("--preset", default="tuned", help="PPO preset: tuned (default) or thesis")
    p.add_argument("--frames", type=FRAMES, default=1_000_000, help="total environment frames (all envs together)")
    p.add_argument("--seed", type=SEED, default=0)
    p.add_argument("--reward", default="velocity", help="absolute, velocity (default), velocity-costs, velocity-hold (mirrorlab's: a bonus for frames within the threshold) or velocity-distance (mirrorlab's, for moving targets: a cost for every frame of distance)")
    p.add_argument("--targets", default="visited", help="visited (default), balanced (visited poses, rare ones drawn more often) or uniform target sampling")
    p.add_argument("--features", default=None,
                   help="what the state and target are made of: the agent's own (default), key_points or "
                        "joint_angles (e.g. a joint-space teacher for the humanoid)")
    p.add_argument("--body", default=None, help="the humanoid torso's motors: thesis (default: 16 N m, 4 rad/s) or "
                   "dance (64 N m, 16 rad/s: fast enough for a human dance at 1x)")
    p.add_argument("--out", required=True, help="run folder (log.csv, last.pt, best.pt)")
    p.add_argument("--resume", action="store_true", help="continue the run in --out from its last.pt")
    p.add_argument("--set", action="append", default=[], metavar="FIELD=VALUE",
                   help="override a PPO setting, e.g. --set lr=1e-4 (repeatable)")
    p.add_argument("--threads", type=whole(1, "threads"), default=1,
                   help="torch threads (default 1: the networks are small, and two processes each spinning two "
                        "threads on two cores run 20-30x slower)")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")


def run(a) -> int:
    try:
        spec = RunSpec.build(env=a.env, approach=a.approach, preset=a.preset, frames=a.frames, seed=a.seed,
                             out=writable("--out", a.out, "folder"), resume=a.resume, reward=a.reward,
                             targets=a.targets, overrides=parse_overrides(a.set), features=a.features,
                             body=a.body)
    except BadChoice as e:  # the same message, led by the flag it came from
        raise MirrorlabError(f"--{e.field}: {e}") from None
    torch.set_num_threads(a.threads)
    out = train(spec, progress=not a.no_progress)
    print(f"done: {out}/best.pt (best test), {out}/last.pt, {out}/log.csv")
    return 0
