"""Errors by kind. Each one the user can act on is printed as one line, with its own exit status; anything
else is a bug in graspexp or a component and keeps its traceback."""

from __future__ import annotations

from typing import Any


def one_line(text: object) -> str:
    """Messages quoted from libraries (XML parsers, skops, OS errors) may span lines; the user gets one."""
    return " ".join(str(text).split())


class GraspexpError(Exception):
    """An error the user can act on: run.py prints it without a traceback and exits with `exit_status`."""

    exit_status = 1


class ConfigError(GraspexpError):
    """A config key holds a value the framework cannot use: the key, the bad value, what is allowed."""

    exit_status = 2

    def __init__(self, key: str, value: Any, allowed: str, hint: str | None = None) -> None:
        self.key, self.value, self.allowed = key, value, one_line(allowed)
        self.hint = one_line(hint) if hint else None
        message = f"{key}={value!r} is not valid: expected {self.allowed}"
        super().__init__(message if self.hint is None else f"{message}\n  hint: {self.hint}")

    def __reduce__(self) -> tuple[Any, ...]:  # raised in a worker process, read in the driver's: pickled with its args
        return type(self), (self.key, self.value, self.allowed, self.hint)

    def moved(self, prefix: str, to: str) -> ConfigError:
        """The same error for a key the user set as `to...`, where the code checked it as `prefix...` (the object
        keys evaluate.objects changes are checked as object keys)."""
        if not self.key.startswith(prefix):
            return self
        return ConfigError(to + self.key.removeprefix(prefix), self.value, self.allowed, self.hint)


class RunFault(GraspexpError):
    """The run could not go on for a reason outside its config (the disk, the tracking server, the
    machine). `resumable`: the finished grasps are on disk and a rerun with collect.resume=true picks up."""

    exit_status = 1
    resumable = True

    def __init__(self, message: str) -> None:
        super().__init__(one_line(message))


class DiskFault(RunFault):
    """A file could not be written: a full disk, a lost mount, no permission. sysexits' EX_IOERR."""

    exit_status = 74


class TrackingFault(RunFault):
    """The tracking server stopped answering. sysexits' EX_UNAVAILABLE."""

    exit_status = 69


class WorkerFault(RunFault):
    """Collection workers could not start or kept dying, so most grasps could not be run. sysexits' EX_OSERR."""

    exit_status = 71


class ReplayMismatch(GraspexpError):
    """A stored grasp, executed again, ended otherwise than its row says: the trial did not reproduce (the row
    came from other code or another pybullet, or determinism is broken). sysexits' EX_SOFTWARE."""

    exit_status = 70
