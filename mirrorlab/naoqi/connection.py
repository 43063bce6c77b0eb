"""How mirrorlab reaches NAOqi: the default URL, and ``qi`` imported quietly.

``qi`` (LibQi's Python bindings, pinned in ``environment.txt``) is imported
only by :func:`import_qi`, called when a session opens or a server starts, so
that importing :mod:`mirrorlab.naoqi` (which registers the naoqi backend) does
not need it.
"""
from __future__ import annotations

from mirrorlab.core.errors import MirrorlabError

DEFAULT_URL = "tcp://127.0.0.1:9559"
"""where NAOqi 2.5 listens on a robot (its IP instead of 127.0.0.1), and where ``serve-pepper`` listens by default"""


def import_qi():
    """``qi`` with its logging silenced (it writes to file descriptor 2, which notebooks capture).

    A missing ``qi`` becomes a one-line error.
    """
    try:
        import qi
        import qi.logging
    except ImportError as e:  # pragma: no cover - qi is pinned in environment.txt
        raise MirrorlabError(f"the naoqi backend needs the qi package ({e}): pip install qi==3.1.5") from None
    qi.logging.setLevel(qi.logging.SILENT)
    return qi
