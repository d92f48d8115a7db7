"""Ctrl-C held back over work that must not be broken off halfway."""

from __future__ import annotations

import signal
import threading
from collections.abc import Iterator
from contextlib import contextmanager

HELD = (signal.SIGINT, signal.SIGTERM)  # Ctrl-C, and a scheduler's stop, which run.py answers the same way


@contextmanager
def held_interrupts() -> Iterator[None]:
    """Ctrl-C or SIGTERM during the block takes effect as it ends: each is raised again then, for the handler that
    was there before (run.py's, Python's KeyboardInterrupt, or the default). An MLflow store's migrations broken off
    halfway leave a store that no later run can open. Only the main thread receives signals; elsewhere this does
    nothing."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    caught: list[int] = []
    previous = {number: signal.signal(number, lambda received, frame: caught.append(received)) for number in HELD}
    try:
        yield
    finally:
        for number, handler in previous.items():
            signal.signal(number, handler)
        for number in dict.fromkeys(caught):
            signal.raise_signal(number)
