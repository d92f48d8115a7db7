"""Work a later stage needs, started in a thread while an earlier stage runs: the evaluation's fresh grasps are
simulated by the executor's worker processes while this process trains, which leaves the other cores idle."""

from __future__ import annotations

import logging
import threading
from collections.abc import Callable
from typing import Generic, TypeVar

T = TypeVar("T")

log = logging.getLogger("graspexp")


class Background(Generic[T]):
    """`work(stop)` in a daemon thread, from now on. `result()` waits for it and returns what it returned, or raises
    what it raised, in the caller's thread; `cancel()` sets `stop` and waits for the work to notice (it checks the
    event between its steps; no signal reaches a thread)."""

    def __init__(self, work: Callable[[threading.Event], T], name: str) -> None:
        self.name = name
        self._stop = threading.Event()
        self._value: T | None = None
        self._error: BaseException | None = None
        self._thread = threading.Thread(target=self._run, args=(work,), name=name, daemon=True)
        self._thread.start()

    def _run(self, work: Callable[[threading.Event], T]) -> None:
        try:
            self._value = work(self._stop)
        except BaseException as error:  # noqa: BLE001 - handed to the thread that asks for the result
            self._error = error

    @property
    def running(self) -> bool:
        return self._thread.is_alive()

    def result(self) -> T:
        self._thread.join()
        if self._error is not None:
            raise self._error
        return self._value  # type: ignore[return-value]

    def cancel(self) -> None:
        """Stop the work and wait for it; its own error, if any, is only logged (the run is ending for another
        reason, which is the one to report)."""
        self._stop.set()
        self._thread.join()
        if self._error is not None:
            log.debug("%s stopped: %r", self.name, self._error)
