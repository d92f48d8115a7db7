"""PyBullet loaded and connected without its console noise.

PyBullet's C code prints `pybullet build time: ...` when it is imported and `argv[0]=` lines on each connect,
straight to file descriptors 2 and 1, past Python's streams, which breaks graspexp's log lines and progress
bars. The package's `__init__` imports this module first, so whichever module of the layer loads first, PyBullet
loads quietly; every client is made by `connect`. Only those spans are silenced, and a connect's stderr stays as
it is: a GUI that cannot open says why.
"""

from __future__ import annotations

import ctypes
import os
import sys
from collections.abc import Iterator
from contextlib import contextmanager
from typing import TypeVar

# C's stdio, whose buffer holds what PyBullet printed until it is flushed (at exit, when stdout is a pipe).
_LIBC = ctypes.CDLL(None) if os.name == "posix" else None


def _flush_c() -> None:
    if _LIBC is not None:
        _LIBC.fflush(None)


@contextmanager
def silenced(*fds: int) -> Iterator[None]:
    """The file descriptors `fds` write to the null device inside the block and where they wrote after it. Python's
    streams and C's are flushed before, so nothing written earlier is lost, and C's again inside, so nothing
    written in the block comes out later."""
    for stream in (sys.stdout, sys.stderr):
        if stream is not None:
            stream.flush()
    _flush_c()
    saved = {}
    for fd in fds:
        try:
            saved[fd] = os.dup(fd)
        except OSError:  # not open: nothing to silence
            continue
    null = os.open(os.devnull, os.O_WRONLY)
    try:
        for fd in saved:
            os.dup2(null, fd)
        yield
    finally:
        _flush_c()
        for fd, copy in saved.items():
            os.dup2(copy, fd)
            os.close(copy)
        os.close(null)


with silenced(1, 2):  # the build time
    import pybullet as pb
    from pybullet_utils.bullet_client import BulletClient

Client = TypeVar("Client", bound=BulletClient)


def connect(client_type: type[Client] = BulletClient, gui: bool = False) -> Client:
    """A new client of `client_type`, in DIRECT mode or with PyBullet's GUI, its connect's stdout silenced."""
    with silenced(1):
        return client_type(connection_mode=pb.GUI if gui else pb.DIRECT)
