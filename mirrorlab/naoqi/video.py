"""ALVideoDevice's conventions as ``serve-pepper`` serves them and the naoqi backend asks for them.

Plain values, no ``qi``: the backend reads them without starting a server.
"""
from __future__ import annotations

RESOLUTIONS = {0: (160, 120), 1: (320, 240), 2: (640, 480), 7: (80, 60), 8: (40, 30)}
"""ALVideoDevice resolution index -> (width, height): kQQVGA, kQVGA, kVGA, kQQQVGA, kQQQQVGA"""
COLOR_SPACES = {11: "RGB", 13: "BGR"}
"""ALVideoDevice colour spaces served: kRGBColorSpace, kBGRColorSpace"""
MIRROR_CAMERA = 0
"""the one camera index served: the mirror's view of the robot (the head cameras are not modelled)"""
IMAGE_TYPE = "(iiiiiiriffff)"
"""qi type of ALVideoDevice's image: width, height, layers, colour space, s, us, raw pixels, camera, 4 angles (rad);
typed so that the pixels travel as raw bytes (in a list of Dynamic values qi would send their repr)"""
