"""``dance``: a trained humanoid or Pepper policy follows a motion-capture clip: joint, elbow and wrist errors,
lag, the one-frame-behind baseline (--video: the human, the agent and its target side by side)."""
from __future__ import annotations

import json

from mirrorlab.cli.validate import SEED, check_lead, choose, flag, real, whole, writable
from mirrorlab.core.checkpoint import load_checkpoint
from mirrorlab.core.errors import MirrorlabError
from mirrorlab.dance.perform import follow, human_understanding
from mirrorlab.dance.report import clips_table, follow_every_clip
from mirrorlab.evaluation.still import TARGET_SOURCES
from mirrorlab.human.arms import GEOMETRY
from mirrorlab.human import clips
from mirrorlab.human.motion import PATHS
from mirrorlab.learning.loaders import load_policy


def add_parser(sub) -> None:
    p = sub.add_parser("dance", help="a trained policy follows a motion-capture clip retargeted onto its agent")
    p.add_argument("checkpoint", help="a humanoid or Pepper policy (best.pt or last.pt)")
    p.add_argument("--clip", default="dance_a", help="a clip's name (dance_a, dance_b, walk, ...; see the clip "
                                                     "command), or all: every clip in the folder, one row each")
    p.add_argument("--speed", type=real(above=0), default=1.0, help="speed factor (1: the clip's own; 0.5: half speed)")
    p.add_argument("--cycles", type=whole(1, "cycles"), default=2, help="times the clip is played (2)")
    p.add_argument("--targets", default="ground-truth",
                   help="ground-truth (default): the retargeted joint angles; understand: read from pictures")
    p.add_argument("--understanding", help="with --targets understand: the understanding network to read with")
    p.add_argument("--seed", type=SEED, default=1, help="the agent's start pose")
    p.add_argument("--lead", type=real(least=0), default=None, metavar="K",
                   help="a tracking policy acts on its target led K frames along the target's velocity")
    p.add_argument("--path", default="frame-by-frame",
                   help="the torso's targets: frame-by-frame (default: each frame's pose by the formulas), whole-clip "
                        "(chosen for the whole clip: continuous, within the body's speed, no arm in the body) or "
                        "nearest (each frame's nearest pose to the human on its own)")
    p.add_argument("--video", help="write the human, the agent and its target side by side: OUT.mp4 or OUT.gif")
    p.add_argument("--json", action="store_true", help="print a JSON object")


def run(a) -> int:
    names = clips.clip_names() if a.clip == "all" else [a.clip]
    check(a, names)
    policy, ckpt = load_policy(a.checkpoint)
    if len(names) > 1:  # a row each: a Markdown table, or a JSON list
        rows = follow_every_clip(policy, ckpt, names, speed=a.speed, cycles=a.cycles, seed=a.seed,
                                 targets=a.targets, understanding=a.understanding, lead=a.lead, progress=not a.json,
                                 path=a.path)
        print(json.dumps(rows, indent=2) if a.json else clips_table(rows))
        return 0
    summary = follow(policy, ckpt, a.clip, speed=a.speed, cycles=a.cycles, seed=a.seed, targets=a.targets,
                     understanding=a.understanding, video=a.video, lead=a.lead, path=a.path)
    if a.json:
        print(json.dumps(summary, indent=2))
    else:
        for key, value in summary.items():
            if isinstance(value, dict):
                value = ", ".join(f"{k} {v}" for k, v in value.items())
            print(f"{key:<20}  {value}")
    return 0


def check(a, names: list[str]) -> None:
    """The dance flags, checked on the first clip and the checkpoint's metadata before any env is made."""
    with flag("--clip"):
        clips.load_clip(names[0])
    choose("--targets", a.targets, TARGET_SOURCES, "target source")
    choose("--path", a.path, PATHS, "target path")
    if a.video and len(names) > 1:
        raise MirrorlabError("--video writes one clip: give --clip NAME with it, not --clip all")
    if a.video:
        writable("--video", a.video, suffixes=(".mp4", ".gif"))
    ckpt = load_checkpoint(a.checkpoint)
    if ckpt["env"] not in GEOMETRY:
        raise MirrorlabError(f"checkpoint {a.checkpoint} is a {ckpt['env']} policy: a clip's arms go onto humanoid or "
                             f"pepper; give one of their policies")
    if a.understanding and a.targets != "understand":
        raise MirrorlabError("--understanding: read only with --targets understand: add that, or leave it out")
    if a.targets == "understand":
        with flag("--understanding"):
            human_understanding(ckpt["env"], a.understanding)
    check_lead(a.lead, ckpt, a.checkpoint)
