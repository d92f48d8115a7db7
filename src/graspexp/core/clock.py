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


def _live_descendants_cpu() -> dict[int, float]:
    """CPU seconds of every live process under this one, by pid; none where /proc cannot be read."""
    children: dict[int, list[int]] = {}
    cpu: dict[int, float] = {}
    try:
        entries = [entry for entry in Path("/proc").iterdir() if entry.name.isdigit()]
    except OSError:
        return cpu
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
    return found


def tree_cpu() -> dict[int | str, float]:
    """CPU seconds so far: this process with its waited-for children (`own`), and each live descendant."""
    usages = map(resource.getrusage, (resource.RUSAGE_SELF, resource.RUSAGE_CHILDREN))
    return {"own": sum(u.ru_utime + u.ru_stime for u in usages), **_live_descendants_cpu()}


class Clock:
    """`with Clock() as clock:` then `clock.wall` and `clock.cpu` (s). A worker that ended in between is in
    `own` at the end; one started in between counts whole."""

    wall: float = 0.0
    cpu: float = 0.0

    def __enter__(self) -> Clock:
        self._cpu, self._wall = tree_cpu(), time.perf_counter()
        return self

    def __exit__(self, kind: type[BaseException] | None, error: BaseException | None,
                 trace: TracebackType | None) -> None:
        self.wall = time.perf_counter() - self._wall
        self.cpu = sum(value - self._cpu.get(key, 0.0) for key, value in tree_cpu().items())

    def metrics(self, name: str) -> dict[str, float]:
        """`<name>_wall_s` and `<name>_cpu_s`: the names every timed piece logs under `time/`."""
        return {f"{name}_wall_s": self.wall, f"{name}_cpu_s": self.cpu}
