"""Name -> component registries, so YAML can say `type: three_finger` and stay stable across refactors."""

from __future__ import annotations

import importlib
import pkgutil
from collections.abc import Callable, Mapping, Sequence
from typing import Any

from graspexp.core.errors import ConfigError
from graspexp.core.settings import Lookup, check_section, declared_fields, plain


class Registry:
    """Maps short names to classes or factories for one config group.

    The `locations` are imported on first lookup, a package with every module in it, so every component of the group
    is registered before a name is resolved, whoever asks first: a new type is a module of its own in its package.
    """

    def __init__(self, group: str, locations: Sequence[str], runtime: Sequence[str] = (), key: str | None = None) -> None:
        self.group = group
        self.key = key or f"{group}.type"  # the config key that names an entry
        # What the code knows at build time and offers every component (a seed, the object's rest): each factory
        # receives those of these names it declares, and no config key may set them. Every option has a `name` key
        # (its type's name by default) that runs, tags and datasets use, so two options of one type are told apart:
        # a factory that declares `name` receives it, as a runtime argument.
        self.runtime = ("name", *runtime)
        self._locations = tuple(locations)
        self._entries: dict[str, Callable[..., Any]] = {}

    def register(self, name: str) -> Callable[[Callable[..., Any]], Callable[..., Any]]:
        def decorator(entry: Callable[..., Any]) -> Callable[..., Any]:
            if name in self._entries:
                raise ValueError(f"{self.group} '{name}' is already registered")
            self._entries[name] = entry
            return entry

        return decorator

    def names(self) -> list[str]:
        return sorted(self.in_order())

    def in_order(self) -> list[str]:
        """The registered names in the order they were registered (their modules', as `locations` lists them)."""
        for location in self._locations:
            module = importlib.import_module(location)
            for found in pkgutil.iter_modules(getattr(module, "__path__", [])):
                importlib.import_module(f"{location}.{found.name}")
        return list(self._entries)

    def get(self, name: str) -> Callable[..., Any]:
        if name not in self.names():
            raise ConfigError(self.key, name, f"one of {', '.join(self.names())}")
        return self._entries[name]

    def check(self, cfg: Mapping[str, Any], lookup: Lookup | None = None) -> Callable[..., Any]:
        """The factory `cfg['type']` names, once every other key is one of its parameters with a value its
        type and Spec allow (`lookup` resolves bounds that name other settings; without it, only this
        component's own)."""
        params = self._parameters(cfg)
        if "type" not in params:
            raise ConfigError(self.key, None, f"one of {', '.join(self.names())}")
        factory = self.get(params.pop("type"))
        own = f"{self.group}."
        check_section(self.group, factory, params, lookup or (lambda key: params.get(key.removeprefix(own))
                                                               if key.startswith(own) else None), self.runtime)
        return factory

    def build(self, cfg: Mapping[str, Any], **runtime: Any) -> Any:
        """Build from a config with a `type` key; the other keys and `runtime` become keyword arguments.

        The keys are checked against the factory's declared parameters first, so a key it does not take,
        one it needs or a value out of bounds is a config mistake; whatever the factory raises is its own.
        """
        factory = self.check(cfg)
        offered = {"name": cfg.get("name") or cfg["type"], **runtime}
        wanted = {key: value for key, value in offered.items() if key in declared_fields(factory)}
        return factory(**{key: value for key, value in self._parameters(cfg).items() if key != "type"}, **wanted)

    def _parameters(self, cfg: Mapping[str, Any]) -> dict[str, Any]:
        params = dict(plain(cfg))
        params.pop("name", None)
        return params

    def __repr__(self) -> str:
        return f"Registry({self.group}: {', '.join(self.names())})"

