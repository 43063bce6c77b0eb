"""``serve-pepper``: the simulated Pepper served as NAOqi services (ALMotion, ALRobotPosture, ALVideoDevice)."""
from __future__ import annotations

import os
import sys

from mirrorlab.cli.validate import naoqi_url
from mirrorlab.naoqi.server import serve


def add_parser(sub) -> None:
    p = sub.add_parser("serve-pepper", help="serve the simulated Pepper as NAOqi services")
    p.add_argument("--listen", default="tcp://127.0.0.1:9559",
                   help="URL to listen at (default tcp://127.0.0.1:9559, loopback; port 0 picks a free one)")
    p.add_argument("--gui", action="store_true", help="show the robot in pybullet's window")
    p.add_argument("--lockstep", action="store_true",
                   help="time moves only when a client waits (MirrorlabSimulation.sleepUntil, blocking motions): "
                        "deterministic evaluations, as fast as the CPU allows")


def run(a) -> int:
    naoqi_url("--listen", a.listen)
    serve(a.listen, gui=a.gui, lockstep=a.lockstep, announce=lambda line: print(line, flush=True))
    # the session is closed and nothing is left to write: leave without the interpreter's teardown, in which
    # qi's C++ runtime, its threads still winding down, now and then aborts (measured: 1 exit in 4 under load)
    sys.stdout.flush()
    sys.stderr.flush()
    os._exit(0)
