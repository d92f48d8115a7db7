"""Wall and CPU seconds of a piece of work, its worker processes included: what each stage of a run cost.

CPU time counts this process, the children it has waited for, and the live processes under it (pools that
outlive a call, such as joblib's, are never waited for), read from Linux's /proc; elsewhere, the first two.
"""

from __future__ import annotations

import os
import resource
import time
from pathlib import Path
from types import TracebackType

_TICKS = os.sysconf("SC_CLK_TCK") if hasattr(os, "sysconf") else 100


def _descendants() -> tuple[dict[int, float], set[int]]:
    """CPU seconds of every live process under this one, by pid, and which of them are its own children (the
    ones it waits for); none where /proc cannot be read."""
    children: dict[int, list[int]] = {}
    cpu: dict[int, float] = {}
    try:
        entries = [entry for entry in Path("/proc").iterdir() if entry.name.isdigit()]
    except OSError:
        return cpu, set()
    for entry in entries:
        try:
            fields = (entry / "stat").read_text().rsplit(")", 1)[1].split()
        except (OSError, IndexError):  # the process ended while being read
            continue
        children.setdefault(int(fields[1]), []).append(int(entry.name))
        cpu[int(entry.name)] = (int(fields[11]) + int(fields[12])) / _TICKS
    found, todo = {}, [os.getpid()]
    while todo:
        for child in children.get(todo.pop(), []):
            found[child] = cpu[child]
            todo.append(child)
    return found, set(children.get(os.getpid(), []))


def _tree() -> tuple[dict[int | str, float], set[int]]:
    usages = map(resource.getrusage, (resource.RUSAGE_SELF, resource.RUSAGE_CHILDREN))
    descendants, children = _descendants()
    return {"own": sum(u.ru_utime + u.ru_stime for u in usages), **descendants}, children


def tree_cpu() -> dict[int | str, float]:
    """CPU seconds so far: this process with its waited-for children (`own`), and each live descendant."""
    return _tree()[0]


class Clock:
    """`with Clock() as clock:` (or `clock = Clock().start()` ... `clock.stop()`, for work that does not nest) then
    `clock.wall` and `clock.cpu` (s). A worker that ended in between is in `own` at the end, less what it had used
    at the start (a pool that outlives a stage: the fresh grasps simulated during training); one started in between
    counts whole."""

    wall: float = 0.0
    cpu: float = 0.0

    def start(self) -> Clock:
        (self._cpu, self._children), self._wall = _tree(), time.perf_counter()
        return self

    def __enter__(self) -> Clock:
        return self.start()

    def __exit__(self, kind: type[BaseException] | None, error: BaseException | None,
                 trace: TracebackType | None) -> None:
        self.stop()

    def stop(self) -> Clock:
        self.wall = time.perf_counter() - self._wall
        now = tree_cpu()
        # A child live at the start and waited for since is in `own` whole: its CPU before the start is not ours.
        before_start = sum(self._cpu[pid] for pid in self._children if pid not in now)
        self.cpu = sum(value - self._cpu.get(key, 0.0) for key, value in now.items()) - before_start
        return self

    def metrics(self, name: str) -> dict[str, float]:
        """`<name>_wall_s` and `<name>_cpu_s`: the names every timed piece logs under `time/`."""
        return {f"{name}_wall_s": self.wall, f"{name}_cpu_s": self.cpu}
