"""``evaluate``: the pose evaluation of a checkpoint (JSON with --json, else a short table); --moving N: the
tracking metrics on moving targets instead."""
from __future__ import annotations

import json

from matplotlib.figure import Figure

from mirrorlab.cli.validate import FRAMES, POSES, SEED, check_lead, choose, flag, real, whole, writable
from mirrorlab.core.checkpoint import load_checkpoint
from mirrorlab.core.errors import MirrorlabError
from mirrorlab.envs import get_agent
from mirrorlab.envs.poses import POOL_SEEDS, PoseSet
from mirrorlab.envs.sequences import SEQUENCE_SEEDS, SequenceSet, sequence_pool
from mirrorlab.evaluation.still import POTENTIALS, TARGET_SOURCES, understanding_checkpoint
from mirrorlab.learning.loaders import load_understanding
from mirrorlab.results.evaluate import evaluate_checkpoint


def add_parser(sub) -> None:
    p = sub.add_parser("evaluate", help="pose evaluation of a checkpoint")
    p.add_argument("checkpoint")
    p.add_argument("--poses", type=POSES, default=100, help="number of target poses (100)")
    p.add_argument("--seed", type=SEED, default=1, help="evaluation seed (targets and start poses)")
    p.add_argument("--threshold", type=real(above=0), default=0.1, help="potential under which a frame counts (0.1)")
    p.add_argument("--hold", type=FRAMES, default=50, help="consecutive frames under the threshold to reach a pose (50)")
    p.add_argument("--max-frames", type=FRAMES, default=300, help="frames per pose before moving on (300)")
    p.add_argument("--potential", default="euclidean", help="euclidean (thesis code, default) or sum-abs (thesis text)")
    p.add_argument("--pose-set", default="test", help="test (default), train, a .npz pose file, or a named pose of the agent (pepper: hurray)")
    p.add_argument("--targets", default="ground-truth",
                   help="ground-truth (default) or understand: the target state is the understanding network's guess")
    p.add_argument("--understanding", default=None,
                   help="understanding checkpoint for --targets understand (default: data/ENV-understanding/best.pt)")
    p.add_argument("--stochastic", action="store_true", help="sample actions instead of taking the mean")
    p.add_argument("--trace", help="write the potential of every frame to this CSV")
    p.add_argument("--plot", help="write a potential plot (PNG) like the thesis's Figure 25")
    p.add_argument("--json", action="store_true", help="print a JSON object")
    p.add_argument("--moving", type=whole(1, "frames per target pose"), default=None, metavar="N",
                   help="moving targets instead of the pose protocol: follow sequences of connected poses, a new "
                        "pose every N frames (1: every frame), and report the tracking metrics")
    p.add_argument("--sequences", type=whole(1, "sequences"), default=None, metavar="K",
                   help="with --moving: the first K sequences of the sequence set (100)")
    p.add_argument("--sequence-set", default=None,
                   help="with --moving: test (default, never trained on), train, or a .npz sequence file")
    p.add_argument("--lead", type=real(least=0), default=None, metavar="K",
                   help="with --moving: a tracking policy acts on its target led K frames along the target's "
                        "velocity (g + K v; mirrorlab.evaluation.lead)")


def run(a) -> int:
    check(a)
    summary = evaluate_checkpoint(a.checkpoint, poses=a.poses, seed=a.seed, threshold=a.threshold, hold=a.hold,
                                  max_frames=a.max_frames, potential=a.potential, pose_set=a.pose_set,
                                  targets=a.targets, understanding=a.understanding, stochastic=a.stochastic,
                                  moving=a.moving, sequences=a.sequences, sequence_set=a.sequence_set, lead=a.lead,
                                  trace=a.trace, plot=a.plot, progress=not a.json)
    if a.json:
        print(json.dumps(summary, indent=2))
    else:
        width = max(len(k) for k in summary)
        for k, v in summary.items():
            print(f"{k:<{width}}  {v}")
    return 0


def check(a) -> None:
    """The evaluate flags, checked on the checkpoint's metadata before its policy (and any env) is made."""
    if a.hold > a.max_frames:
        raise MirrorlabError(f"--hold: {a.hold} frames can never fit in --max-frames {a.max_frames}: "
                             f"give --hold at most --max-frames")
    choose("--potential", a.potential, POTENTIALS)
    choose("--targets", a.targets, TARGET_SOURCES, "target source")
    if a.understanding is not None and a.targets != "understand":
        raise MirrorlabError("--understanding: read only with --targets understand: add that, or leave it out")
    if a.trace:
        writable("--trace", a.trace)
    if a.plot:
        writable("--plot", a.plot, suffixes=tuple(f".{s}" for s in Figure().canvas.get_supported_filetypes()),
                 fix="give an image file name, e.g. potential.png (.pdf, .svg: any type matplotlib writes)")
    ckpt = load_checkpoint(a.checkpoint)
    agent = get_agent(ckpt["env"])
    _check_moving(a, agent)
    check_lead(a.lead, ckpt, a.checkpoint)
    if a.pose_set.endswith(".npz"):
        with flag("--pose-set"):
            PoseSet.load(a.pose_set, agent)
    else:  # FILE.npz only names the choice: a path ending in .npz is read above
        choose("--pose-set", a.pose_set, (*POOL_SEEDS, *agent.named_poses, "FILE.npz"), "pose set")
    if a.targets == "understand":
        with flag("--targets"):
            path = understanding_checkpoint(ckpt["env"], a.understanding)
        with flag("--understanding"):
            load_understanding(path, env=ckpt["env"], image_size=ckpt["env_kwargs"].get("image_size", 40))


def _check_moving(a, agent) -> None:
    """--moving's flags: the pose protocol's flags refused with it, its own refused without it."""
    if a.moving is None:
        for name, value in (("--sequences", a.sequences), ("--sequence-set", a.sequence_set), ("--lead", a.lead)):
            if value is not None:
                raise MirrorlabError(f"{name}: read only with --moving N: add --moving, or leave {name} out")
        return
    static = {"--poses": a.poses != 100, "--hold": a.hold != 50, "--max-frames": a.max_frames != 300,
              "--pose-set": a.pose_set != "test"}
    for name, given in static.items():
        if given:
            raise MirrorlabError(f"{name}: the pose protocol's, not read with --moving (each sequence runs to its "
                                 f"end): leave {name} out, or use --sequences K")
    a.sequence_set = a.sequence_set or "test"
    if not a.sequence_set.endswith(".npz"):  # FILE.npz only names the choice: a path ending in .npz is read below
        choose("--sequence-set", a.sequence_set, (*SEQUENCE_SEEDS, "FILE.npz"), "sequence set")
    with flag("--sequence-set"):
        pool = SequenceSet.load(a.sequence_set, agent) if a.sequence_set.endswith(".npz") else sequence_pool(
            agent, a.sequence_set)
    a.sequences = a.sequences or min(100, len(pool))
    if a.sequences > len(pool):
        raise MirrorlabError(f"--sequences: {a.sequences} sequences, but {a.sequence_set} holds {len(pool)}: "
                             f"give at most {len(pool)}")
