"""Name -> component registries, so YAML can say `type: three_finger` and stay stable across refactors."""

from __future__ import annotations

import importlib
from collections.abc import Callable, Mapping
from typing import Any

from graspexp.errors import ConfigError


class Registry:
    """Maps short names to classes or factories for one config group.

    `module` is imported on first lookup, so every component of the group is registered before a name
    is resolved, whoever asks first.
    """

    def __init__(self, group: str, module: str) -> None:
        self.group = group
        self._module = module
        self._entries: dict[str, Callable[..., Any]] = {}

    def register(self, name: str) -> Callable[[Callable[..., Any]], Callable[..., Any]]:
        def decorator(entry: Callable[..., Any]) -> Callable[..., Any]:
            if name in self._entries:
                raise ValueError(f"{self.group} '{name}' is already registered")
            self._entries[name] = entry
            return entry

        return decorator

    def names(self) -> list[str]:
        importlib.import_module(self._module)
        return sorted(self._entries)

    def get(self, name: str) -> Callable[..., Any]:
        if name not in self.names():
            raise ConfigError(f"{self.group}.type", name, f"one of {', '.join(self.names())}")
        return self._entries[name]

    def build(self, cfg: Mapping[str, Any], **runtime: Any) -> Any:
        """Build from a config with a `type` key; the other keys and `runtime` become keyword arguments."""
        params = dict(cfg)
        if "type" not in params:
            raise ConfigError(f"{self.group}.type", None, f"one of {', '.join(self.names())}")
        factory = self.get(params.pop("type"))
        try:
            return factory(**params, **runtime)
        except TypeError as error:
            raise ConfigError(self.group, dict(cfg), f"parameters accepted by '{cfg['type']}' ({error})") from error

    def __repr__(self) -> str:
        return f"Registry({self.group}: {', '.join(self.names())})"


GRIPPERS = Registry("gripper", "graspexp.grippers")
OBJECTS = Registry("object", "graspexp.objects")
SAMPLERS = Registry("sampler", "graspexp.samplers")
CLASSIFIERS = Registry("classifier", "graspexp.classifiers")
FEATURES = Registry("features", "graspexp.features")
