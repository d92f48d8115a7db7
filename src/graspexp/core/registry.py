"""Name -> component registries, so YAML can say `type: three_finger` and stay stable across refactors."""

from __future__ import annotations

import hashlib
import importlib
import importlib.util
import pkgutil
import sys
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any

from graspexp.core.errors import ConfigError
from graspexp.core.settings import Lookup, check_section, declared_fields, plain

_plugins: dict[str, str] = {}  # each plugin imported in this process -> the module it became


def import_plugins(entries: Sequence[str], key: str = "plugins") -> None:
    """Import a researcher's own modules, so the types and stages they register are found like graspexp's own: a
    dotted module name importable here, a `.py` file, or a folder of them (`~` expanded, relative to the working
    directory). Each is imported once per process; one that does not import is a ConfigError naming it."""
    for entry in entries:
        if str(entry) in _plugins:
            continue
        path = Path(str(entry)).expanduser()
        files = sorted(path.glob("*.py")) if path.is_dir() else [path] if path.suffix == ".py" else []
        if path.suffix == ".py" and not path.is_file():
            raise ConfigError(key, str(entry), "a module name, or an existing .py file or folder of them", "not found")
        try:
            if not files:
                _plugins[str(entry)] = importlib.import_module(str(entry)).__name__
            for file in files:
                _plugins[str(entry)] = _import_file(file.resolve())
        except ConfigError:
            raise
        except Exception as error:  # noqa: BLE001 - whatever the researcher's module raises: named, in one line
            raise ConfigError(key, str(entry), "a module of one's own that imports",
                              f"{type(error).__name__}: {error}") from error


def _import_file(path: Path) -> str:
    """A .py file imported as a module named after its path, the same name in every process (a worker's too)."""
    name = f"graspexp_plugin_{path.stem}_{hashlib.sha256(str(path).encode()).hexdigest()[:8]}"
    if name not in sys.modules:
        spec = importlib.util.spec_from_file_location(name, path)
        module = importlib.util.module_from_spec(spec)
        sys.modules[name] = module
        try:
            spec.loader.exec_module(module)
        except BaseException:
            del sys.modules[name]
            raise
    return name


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
        self._home = sys._getframe(1).f_globals.get("__name__", "")  # the module that made it: its entries come first
        self._origins: dict[str, str] = {}  # name -> the module that registered it

    def register(self, name: str) -> Callable[[Callable[..., Any]], Callable[..., Any]]:
        origin = sys._getframe(1).f_globals.get("__name__", "")

        def decorator(entry: Callable[..., Any]) -> Callable[..., Any]:
            if name in self._entries:
                raise ValueError(f"{self.group} '{name}' is already registered")
            self._entries[name] = entry
            self._origins[name] = origin
            return entry

        return decorator

    def names(self) -> list[str]:
        return sorted(self.in_order())

    def in_order(self) -> list[str]:
        """The registered names module by module, as `locations` lists them (the registry's own module first, a
        plugin's last), each module's in the order it registers them: the same order whoever imported what first."""
        modules = [self._home]
        for location in self._locations:
            module = importlib.import_module(location)
            modules.append(location)
            for found in pkgutil.iter_modules(getattr(module, "__path__", [])):
                modules.append(f"{location}.{found.name}")
                importlib.import_module(modules[-1])
        rank: dict[str, int] = {}
        for module in modules:
            rank.setdefault(module, len(rank))
        return sorted(self._entries, key=lambda name: rank.get(self._origins[name], len(rank)))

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

