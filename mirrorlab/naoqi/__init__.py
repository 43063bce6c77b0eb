"""Pepper over NAOqi: the simulated Pepper served as NAOqi services, and a backend that drives any NAOqi robot.

The thesis moved Pepper through NAOqi, the robot's own API (Choregraphe's
virtual robot, over ``qi``). This package closes that loop both ways:

| module | what it is |
|---|---|
| ``connection`` | the default URL, and ``qi`` imported with its logging silenced |
| ``joints`` | Pepper's joints as NAOqi names them (chains, limits, postures) and ALMotion's argument conventions |
| ``simulated`` | the robot ``serve-pepper`` serves: pybullet's Pepper, its servos, timed motions and clock |
| ``services`` | ALMotion, ALRobotPosture, ALVideoDevice and MirrorlabSimulation answering for it |
| ``video`` | ALVideoDevice's conventions (resolutions, colour spaces, the camera), shared with the backend |
| ``server`` | ``serve-pepper``: those services on a qi session, listening until stopped |
| ``backend`` | :class:`~mirrorlab.naoqi.backend.NaoqiWorld`, the world of ``Pepper-v0(backend="naoqi", url=...)`` |
| ``camera`` | the mirror's picture from an opencv source (device index, stream URL, video file), cropped and resized |
| ``drive`` | ``drive``: a trained Pepper policy run on whatever answers at a URL |

Importing this package registers the naoqi backend with the environments
(:func:`mirrorlab.envs.world.register_world`): the environments sit below the
robot and never import it, so ``make("pepper", backend="naoqi", url=...)``
needs ``import mirrorlab.naoqi`` (or any of its modules) first.

``qi`` (LibQi's Python bindings, pinned in ``environment.txt``) is imported
only by :func:`~mirrorlab.naoqi.connection.import_qi`, when a session opens or
a server starts, so the rest of mirrorlab never needs it.
"""
from __future__ import annotations

from mirrorlab.envs.world import register_world
from mirrorlab.naoqi.backend import env_world
from mirrorlab.naoqi.connection import DEFAULT_URL, import_qi  # noqa: F401  (the package's own names, read from here)

register_world("naoqi", env_world)
