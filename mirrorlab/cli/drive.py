"""``drive``: a trained Pepper policy run on whatever answers NAOqi at a URL (serve-pepper or a robot)."""
from __future__ import annotations

import json
import os

from mirrorlab.cli.validate import choose, existing, flag, naoqi_url, real, whole
from mirrorlab.core.checkpoint import load_checkpoint
from mirrorlab.core.errors import MirrorlabError
from mirrorlab.envs import get_agent
from mirrorlab.human.clips import load_clip
from mirrorlab.naoqi.drive import drive, emergency_rest


def add_parser(sub) -> None:
    p = sub.add_parser("drive", help="run a trained Pepper policy on a NAOqi robot or serve-pepper")
    p.add_argument("checkpoint", nargs="?", help="a Pepper policy's best.pt (not needed with --rest)")
    p.add_argument("--url", default="tcp://127.0.0.1:9559",
                   help="the robot's NAOqi URL: tcp://IP:9559 (NAOqi 2.5), tcps://IP:9503 (2.9, with --user)")
    what = p.add_mutually_exclusive_group()
    what.add_argument("--pose", default="hurray", help="target pose: hurray (default)")
    what.add_argument("--clip", help="a dance clip to follow, retargeted onto Pepper (dance_a, ...; see the clip command)")
    p.add_argument("--speed", type=real(above=0), default=0.5, help="with --clip: the clip's speed (0.5: half speed)")
    p.add_argument("--frames", type=whole(1, "frames"), default=300, help="frames of 0.05 s (300)")
    p.add_argument("--camera", help="picture of the robot for pixel policies: a device index, a stream URL or a video file")
    p.add_argument("--crop", type=whole(0, "pixels"), nargs=4, metavar=("X", "Y", "W", "H"), help="the robot's box in the camera picture")
    p.add_argument("--timeout", type=real(above=0), default=5.0, help="seconds before a silent robot counts as hung (5)")
    p.add_argument("--user", help="NAOqi 2.9 login (nao); the password comes from $NAOQI_PASSWORD")
    p.add_argument("--rest", action="store_true", help="only rest the robot at --url now (emergency rest)")
    p.add_argument("--json", action="store_true", help="print the summary as JSON")


def run(a) -> int:
    check(a)
    password = os.environ.get("NAOQI_PASSWORD") if a.user else None
    if a.rest:
        emergency_rest(a.url, timeout=a.timeout, user=a.user, password=password)
        print(f"rested the robot at {a.url}")
        return 0
    if not a.checkpoint:
        raise MirrorlabError("drive needs a checkpoint (a Pepper policy's best.pt), or --rest")
    summary = drive(a.checkpoint, a.url, pose=a.pose, clip=a.clip, speed=a.speed, frames=a.frames, camera=a.camera,
                    crop=a.crop, timeout=a.timeout, user=a.user, password=password,
                    report=(lambda line: None) if a.json else (lambda line: print(line, flush=True)))
    if a.json:
        print(json.dumps(summary, indent=2))
    else:
        print(", ".join(f"{k} {v}" for k, v in summary.items()))
    return 0


def check(a) -> None:
    """The drive flags, checked before any connection: the URL, the login, the clip, the camera, and that the
    checkpoint is a Pepper policy that knows the pose."""
    naoqi_url("--url", a.url)
    if a.user is not None and not a.user.strip():
        raise MirrorlabError("--user: an empty login: give the robot's login (nao on NAOqi 2.9), or leave it out")
    if a.clip:
        with flag("--clip"):
            load_clip(a.clip)
    if a.camera and not a.camera.isdigit() and "://" not in a.camera:
        existing("--camera", a.camera, "file", "give a device index (0), a stream URL or an existing video file")
    if a.checkpoint and not a.rest:
        existing("checkpoint", a.checkpoint, "file", "give a Pepper policy's best.pt")
        with flag("checkpoint"):
            ckpt = load_checkpoint(a.checkpoint)
        if ckpt.get("env") != "pepper" or ckpt.get("kind", "policy") != "policy":
            raise MirrorlabError(f"checkpoint: {a.checkpoint} is not a Pepper policy ({ckpt.get('env')}): give a "
                                 f"Pepper run's best.pt, e.g. data/pepper-random/best.pt")
        choose("--pose", a.pose, get_agent("pepper").named_poses, "pose")
