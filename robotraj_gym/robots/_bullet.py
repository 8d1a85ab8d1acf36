"""Opening a PyBullet client without its start-up chatter.

:class:`pybullet_utils.bullet_client.BulletClient` always passes
``options=""`` to ``pybullet.connect``, and PyBullet then echoes the parsed
(empty) argument list, ``argv[0]=``, from C straight to file descriptor 1.
In a terminal that is noise; in a notebook it lands in the cell's output, and
the graded notebooks would carry it into students' feedback. Connecting
without ``options`` prints nothing, so that is all the client here changes.
"""

from __future__ import annotations

import os

import pybullet
from pybullet_utils.bullet_client import BulletClient

__all__ = ["connect_quietly"]


def connect_quietly(connection_mode: int = pybullet.DIRECT) -> BulletClient:
    """A :class:`BulletClient` in ``connection_mode`` that prints nothing on connecting.

    It holds the same state BulletClient's own constructor sets (so its
    methods, ``__del__`` included, work unchanged); only ``connect`` is
    called without ``options``.
    """
    client = BulletClient.__new__(BulletClient)
    client._shapes = {}
    client._pid = os.getpid()
    client._client = pybullet.connect(connection_mode)
    return client
