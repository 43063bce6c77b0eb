"""``serve-pepper``: the simulated Pepper served as NAOqi services on a qi session.

Any NAOqi program can then drive mirrorlab's Pepper as it would drive a robot:
``qi.Session().connect("tcp://127.0.0.1:9559").service("ALMotion")``. The robot,
its clock and its two modes (real time, lockstep) are :mod:`mirrorlab.naoqi.simulated`;
the services that answer for it (ALMotion, ALRobotPosture, ALVideoDevice,
MirrorlabSimulation) :mod:`mirrorlab.naoqi.services`. Here: the process that
listens, registers them and closes them cleanly.
"""
from __future__ import annotations

import atexit
import signal
import time
import weakref

from mirrorlab.core.errors import MirrorlabError
from mirrorlab.naoqi.connection import DEFAULT_URL, import_qi
from mirrorlab.naoqi.services import ALMotion, ALRobotPosture, ALVideoDevice, MirrorlabSimulation
from mirrorlab.naoqi.simulated import SimulatedPepper

qi = import_qi()  # qi is an optional dependency: a server is a qi session, so this module needs it

LOOPBACK = ("127.0.0.1", "localhost", "[::1]")
"""hosts that only this machine reaches: a server at any other is announced as reachable from the network"""
_OPEN: "weakref.WeakSet[PepperServer]" = weakref.WeakSet()
"""servers still listening: closed at exit (a qi session open when the interpreter finalizes aborts it)"""


@atexit.register
def _close_open_servers() -> None:
    if _OPEN:
        for server in list(_OPEN):
            server.close()
        time.sleep(0.2)  # qi's threads let go of the services' Python objects while the interpreter still runs


class PepperServer:
    """The simulated Pepper behind NAOqi services, listening at ``listen``.

    ``url`` is where it listens (with the real port when ``listen`` asked for
    port 0). Use as a context manager, or call ``close()``.
    """

    def __init__(self, listen: str = DEFAULT_URL, gui: bool = False, lockstep: bool = False):
        if not listen.startswith(("tcp://", "tcps://")):
            raise MirrorlabError(f"--listen {listen!r}: give a URL like {DEFAULT_URL}")
        self.robot = SimulatedPepper(gui=gui, lockstep=lockstep)
        self.session = qi.Session()
        try:
            self.session.listenStandalone(listen)
        except RuntimeError as e:
            self.robot.close()
            raise MirrorlabError(f"cannot listen at {listen} ({str(e).splitlines()[0]}): is NAOqi or another "
                                 f"serve-pepper there already? choose another port") from None
        self.services = {"ALMotion": ALMotion(self.robot), "ALRobotPosture": ALRobotPosture(self.robot),
                         "ALVideoDevice": ALVideoDevice(self.robot), "MirrorlabSimulation": MirrorlabSimulation(self.robot)}
        for name, obj in self.services.items():
            self.session.registerService(name, obj)
        host = listen.split("://", 1)[1].rsplit(":", 1)[0]
        ends = [e for e in self.session.endpoints() if host in e] or self.session.endpoints()
        self.url = ends[0]
        _OPEN.add(self)

    def close(self) -> None:
        if self.session is not None:
            self.session.close()
            self.session = None
        _OPEN.discard(self)
        self.robot.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


def serve(listen: str = DEFAULT_URL, gui: bool = False, lockstep: bool = False, announce=print) -> None:
    """Serve until interrupted (Ctrl-C or SIGTERM), then close the session cleanly."""

    def stop(signum, frame):
        raise KeyboardInterrupt

    signal.signal(signal.SIGTERM, stop)
    server = PepperServer(listen, gui=gui, lockstep=lockstep)
    try:
        mode = "lockstep (time moves when a client waits)" if lockstep else "real time"
        where = "" if any(h in server.url for h in LOOPBACK) else " (not loopback: reachable from the network)"
        announce(f"serving Pepper at {server.url}{where}: ALMotion, ALRobotPosture, ALVideoDevice, "
                 f"MirrorlabSimulation; {mode}; Ctrl-C stops")
        while True:
            time.sleep(3600)
    except KeyboardInterrupt:
        pass
    finally:
        server.close()
