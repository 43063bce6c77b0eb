"""Pepper over NAOqi: the simulated Pepper served as NAOqi services, and a backend that drives any NAOqi robot.

The thesis moved Pepper through NAOqi, the robot's own API (Choregraphe's
virtual robot, over ``qi``). This package closes that loop both ways:

| module | what it is |
|---|---|
| ``joints`` | Pepper's joints as NAOqi names them (chains, limits, postures) and ALMotion's argument conventions |
| ``server`` | ``serve-pepper``: the pybullet Pepper behind ALMotion, ALRobotPosture and ALVideoDevice on a qi session |
| ``backend`` | :class:`~mirrorlab.naoqi.backend.NaoqiWorld`, the world of ``Pepper-v0(backend="naoqi", url=...)`` |
| ``camera`` | the mirror's picture from an opencv source (device index, stream URL, video file), cropped and resized |
| ``drive`` | ``drive``: a trained Pepper policy run on whatever answers at a URL |

``qi`` (LibQi's Python bindings, pinned in ``environment.txt``) is imported
only here and in the modules above, so the rest of mirrorlab never needs it.
"""
from __future__ import annotations

DEFAULT_URL = "tcp://127.0.0.1:9559"
"""where NAOqi 2.5 listens on a robot (its IP instead of 127.0.0.1), and where ``serve-pepper`` listens by default"""


def import_qi():
    """``qi`` with its logging silenced (it writes to file descriptor 2, which notebooks capture).

    A missing ``qi`` becomes a one-line error.
    """
    from mirrorlab.core.errors import MirrorlabError

    try:
        import qi
        import qi.logging
    except ImportError as e:  # pragma: no cover - qi is pinned in environment.txt
        raise MirrorlabError(f"the naoqi backend needs the qi package ({e}): pip install qi==3.1.5") from None
    qi.logging.setLevel(qi.logging.SILENT)
    return qi
