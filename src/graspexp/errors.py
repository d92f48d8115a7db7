"""The one error type for user mistakes: run.py prints it as a single line, without a traceback."""

from __future__ import annotations

from typing import Any


def _one_line(text: str) -> str:
    """Messages quoted from libraries (XML parsers, skops, OS errors) may span lines; the user gets one."""
    return " ".join(str(text).split())


class ConfigError(Exception):
    """A config key holds a value the framework cannot use: the key, the bad value, what is allowed."""

    def __init__(self, key: str, value: Any, allowed: str, hint: str | None = None) -> None:
        self.key, self.value, self.allowed = key, value, _one_line(allowed)
        self.hint = _one_line(hint) if hint else None
        message = f"{key}={value!r} is not valid: expected {self.allowed}"
        super().__init__(message if self.hint is None else f"{message}\n  hint: {self.hint}")
