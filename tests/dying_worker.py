"""A collection task whose worker process dies on every chunk, as one the kernel's OOM killer ends.

A module of its own: the pool's spawned workers import it by name (tests/ is on the path they inherit).
"""

from __future__ import annotations

import os
import signal
from typing import Any


def die(simulator: Any, ids: list[int]) -> list[dict[str, Any]]:
    os.kill(os.getpid(), signal.SIGKILL)
    return []
