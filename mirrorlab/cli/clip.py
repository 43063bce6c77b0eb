"""``clip``: a motion-capture clip's arms retargeted onto an agent: its demands and the one-frame-behind
baseline (--out: the target sequence as .npz)."""
from __future__ import annotations

import json

from mirrorlab.cli.validate import flag, real, writable
from mirrorlab.core.errors import MirrorlabError
from mirrorlab.dance.report import clip_report
from mirrorlab.envs import get_agent
from mirrorlab.human.arms import GEOMETRY
from mirrorlab.human.clips import load_clip


def add_parser(sub) -> None:
    p = sub.add_parser("clip", help="retarget a motion-capture clip onto an agent; its baselines")
    p.add_argument("clip", help="a clip's name (dance_a, dance_b, walk, ...) or a DeepMimic clip file")
    p.add_argument("--env", default="humanoid", help="agent: humanoid (default) or pepper")
    p.add_argument("--speed", type=real(above=0), default=1.0,
                   help="speed factor (1: the clip's own; 0.5: half speed, twice as long)")
    p.add_argument("--hz", type=real(above=0), default=None,
                   help="frames per second of the sequence (default: the agent's own, 60.6 humanoid, 20 Pepper)")
    p.add_argument("--out", help="write the target sequence to this .npz (q, raw, driven, key_points, body, times)")
    p.add_argument("--json", action="store_true", help="print a JSON object")


def run(a) -> int:
    with flag("clip"):
        clip = load_clip(a.clip)
    with flag("--env"):
        agent = get_agent(a.env)
        if agent.name not in GEOMETRY:
            raise MirrorlabError(f"{a.env} has no arms to take a clip's: use humanoid or pepper")
    if a.out:
        writable("--out", a.out, suffixes=(".npz",))
    summary = clip_report(clip, agent, speed=a.speed, hz=a.hz, out=a.out)
    if a.json:
        print(json.dumps(summary, indent=2))
    else:
        for k, v in summary.items():
            if k != "joints":
                print(f"{k:<38}  {v}")
        for j, v in summary["joints"].items():
            print(f"  {j:<22} outside limits {v['outside_limits']:.3f}, step p95 {v['step_p95_rad']:.3f} rad, "
                  f"max {v['step_max_rad']:.3f} rad")
    return 0
