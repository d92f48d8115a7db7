"""The one error type for user mistakes: run.py prints it as a single line, without a traceback."""

from __future__ import annotations

from typing import Any


class ConfigError(Exception):
    """A config key holds a value the framework cannot use."""

    def __init__(self, key: str, value: Any, allowed: str, hint: str | None = None) -> None:
        self.key, self.value, self.allowed, self.hint = key, value, allowed, hint
        message = f"{key}={value!r} is not valid: expected {allowed}"
        super().__init__(message if hint is None else f"{message}\n  hint: {hint}")
