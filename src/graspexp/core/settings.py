"""Typed settings: config sections as dataclasses (and components as constructors) whose fields carry
their own bounds, checked once where the composed config enters the code.

A field is declared `name: Annotated[float, Spec(unit="m", gt=0)] = 0.15`. The checks here read the
type and the Spec of every field and answer a bad value in one line that names the key, the value and
what is allowed; the config reference in the docs is generated from the same declarations.
"""

from __future__ import annotations

import dataclasses
import difflib
import inspect
import operator
import os
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from types import UnionType
from typing import Annotated, Any, Literal, TypeVar, Union, get_args, get_origin, get_type_hints

from graspexp.core.errors import ConfigError

T = TypeVar("T")
Bound = float | str | Callable[[], float] | None  # a number, the dotted key of the setting whose value bounds
# this one, or a function of the machine (the cores this process may use)
Lookup = Callable[[str], Any]  # a dotted key -> its value in the whole config


@dataclass(frozen=True)
class Spec:
    """What a setting means and accepts beyond its type: `doc` and `unit` for the reference; bounds;
    `choices`; `allowed`, which replaces the generated description where a range alone says too little."""

    doc: str = ""
    unit: str = ""
    gt: Bound = None
    ge: Bound = None
    lt: Bound = None
    le: Bound = None
    choices: tuple[Any, ...] = ()
    allowed: str | None = None


NO_SPEC = Spec()
_COMPARE = {"gt": (operator.gt, ">"), "ge": (operator.ge, ">="), "lt": (operator.lt, "<"), "le": (operator.le, "<=")}


@dataclass(frozen=True)
class Field:
    """One declared setting: its name, type (without the annotation), Spec and default (`inspect.Parameter.empty`
    when it has none)."""

    name: str
    kind: Any
    spec: Spec
    default: Any


def plain(node: Any) -> Any:
    """A resolved, plain Python copy of a config node (dicts and lists stay dicts and lists)."""
    from omegaconf import DictConfig, OmegaConf  # here: simulation workers import this module, not Hydra's config

    if isinstance(node, DictConfig) or OmegaConf.is_list(node):
        return OmegaConf.to_container(node, resolve=True)
    return node


def parsed_overrides(overrides: Sequence[str]) -> list[Any]:
    """Command-line overrides as Hydra's parser reads them (`key=value`, `group=a,b`, `+key=...`)."""
    from hydra.core.override_parser.overrides_parser import OverridesParser

    return OverridesParser.create().parse_overrides(list(overrides))


def as_config(value: Any) -> Any:
    """A declared value as plain config data: a dataclass as a mapping, a tuple as a list (what a YAML holds)."""
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        return {f.name: as_config(getattr(value, f.name)) for f in dataclasses.fields(value)}
    if isinstance(value, (tuple, list)):
        return [as_config(item) for item in value]
    if isinstance(value, Mapping):
        return {key: as_config(item) for key, item in value.items()}
    return value


def cores() -> int:
    """The cores this process may run on (its CPU affinity: a SLURM job's or a cpuset's share, not the
    whole machine's; a CPU quota such as docker --cpus is not seen)."""
    return len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count() or 1


_jobs_at_once = 1  # the jobs of a sweep that run side by side on this machine, this process's among them


def share_cores(jobs: int) -> None:
    """This process runs one of `jobs` sweep jobs side by side on this machine's cores (a parallel launcher's):
    `auto` process counts take their share from now on, so the jobs together use each core once."""
    global _jobs_at_once
    _jobs_at_once = max(1, min(jobs, cores()))


def process_count(value: int | str) -> int:
    """A number of processes from config: a count, or `auto` for one per core (a job's share of them when
    sweep jobs run side by side)."""
    return max(1, cores() // _jobs_at_once) if value == "auto" else int(value)


# Worker processes each run flat out: more of them than cores only time-slice the same cores.
PROCESSES = f"an integer from 1 to {cores()} (this machine's cores) or 'auto'"


def declared_fields(target: Any) -> dict[str, Field]:
    """The settings a dataclass declares, or the keyword parameters a component takes: the fields of its `Parameters`
    dataclass (so a component type inherits a family's parameters, declared once, and adds its own), and those its
    constructor or factory names itself (the runtime ones the code passes)."""
    parameters = getattr(target, "Parameters", None)
    if callable(target) and not dataclasses.is_dataclass(target) and dataclasses.is_dataclass(parameters):
        return {**declared_fields(parameters), **_signature_fields(target)}
    if dataclasses.is_dataclass(target):
        hints = get_type_hints(target, include_extras=True)
        return {f.name: _field(f.name, hints[f.name], f.default if f.default is not dataclasses.MISSING else
                               f.default_factory() if f.default_factory is not dataclasses.MISSING else
                               inspect.Parameter.empty) for f in dataclasses.fields(target)}
    return _signature_fields(target)


def _signature_fields(target: Any) -> dict[str, Field]:
    function = target.__init__ if isinstance(target, type) else target
    hints = get_type_hints(function, include_extras=True)
    signature = inspect.signature(target)
    return {name: _field(name, hints.get(name, Any), parameter.default)
            for name, parameter in signature.parameters.items()
            if parameter.kind in (inspect.Parameter.POSITIONAL_OR_KEYWORD, inspect.Parameter.KEYWORD_ONLY)}


def _field(name: str, hint: Any, default: Any) -> Field:
    if get_origin(hint) is Annotated:
        spec = next((item for item in hint.__metadata__ if isinstance(item, Spec)), NO_SPEC)
        return Field(name, get_args(hint)[0], spec, default)
    return Field(name, hint, NO_SPEC, default)


def check_section(section: str, target: Any, values: Mapping[str, Any], lookup: Lookup,
                  runtime: Sequence[str] = ()) -> None:
    """Every key of `values` is a field of `target` and holds a value its type and Spec allow, and every
    field without a default has one. `runtime`: parameters the code passes itself, which no key may set."""
    fields = {name: field for name, field in declared_fields(target).items() if name not in runtime}
    for name, value in values.items():
        if name not in fields:
            close = difflib.get_close_matches(name, sorted(fields), n=1, cutoff=0.6)
            raise ConfigError(f"{section}.{name}", value, f"one of the keys {', '.join(sorted(fields))}"
                              + (f" (did you mean {close[0]}?)" if close else ""))
        check_value(f"{section}.{name}", value, fields[name].kind, fields[name].spec, lookup)
    for name, field in fields.items():
        if field.default is inspect.Parameter.empty and name not in values:
            raise ConfigError(f"{section}.{name}", None, f"a value ({describe(field.kind)}): it has no default")


def settings_from(cls: type[T], values: Mapping[str, Any] | None, section: str, lookup: Lookup) -> T:
    """The dataclass `cls` built from config section `section`, every value checked first; fields that are
    dataclasses themselves (or tuples of them) are built from their mappings the same way."""
    values = dict(values or {})
    check_section(section, cls, values, lookup)
    fields = declared_fields(cls)
    return cls(**{name: _built(f"{section}.{name}", value, fields[name].kind, lookup) for name, value in values.items()})


def _built(key: str, value: Any, kind: Any, lookup: Lookup) -> Any:
    if dataclasses.is_dataclass(kind) and isinstance(value, Mapping):
        return settings_from(kind, value, key, lookup)
    args = get_args(kind)
    if get_origin(kind) is tuple and len(args) == 2 and args[1] is Ellipsis and dataclasses.is_dataclass(args[0]):
        return tuple(_built(f"{key}.{index}", item, args[0], lookup) for index, item in enumerate(value))
    return value


def check_value(key: str, value: Any, kind: Any, spec: Spec, lookup: Lookup) -> None:
    """A ConfigError naming `key`, `value` and what is allowed, unless the value fits its type and Spec."""
    if not conforms(value, kind):
        raise ConfigError(key, value, spec.allowed or _choices(spec) or describe(kind))
    if spec.choices and value not in spec.choices:
        raise ConfigError(key, value, spec.allowed or _choices(spec))
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        return  # a non-number that passed the type check, such as workers=auto
    bounds = [(name, getattr(spec, name)) for name in _COMPARE if getattr(spec, name) is not None]
    limits = [(name, _limit(bound, lookup)) for name, bound in bounds]
    if all(limit is None or not isinstance(limit, (int, float)) or _COMPARE[name][0](value, limit)
           for name, limit in limits):
        return
    texts = [f"{_COMPARE[name][1]} {bound} ({lookup(bound)})" if isinstance(bound, str) else
             f"{_COMPARE[name][1]} {_limit(bound, lookup)}" for name, bound in bounds]
    noun = "an integer" if kind is int else "a number"
    raise ConfigError(key, value, spec.allowed or f"{noun} {' and '.join(texts)}")


def _limit(bound: Bound, lookup: Lookup) -> Any:
    return bound() if callable(bound) else lookup(bound) if isinstance(bound, str) else bound


def allowed_text(spec: Spec) -> str:
    """What a Spec allows, in words that hold on any machine (for the reference)."""
    if spec.choices:
        return _choices(spec)
    bounds = [(name, getattr(spec, name)) for name in _COMPARE if getattr(spec, name) is not None]
    texts = [f"{_COMPARE[name][1]} {bound.__name__ if callable(bound) else bound}" for name, bound in bounds]
    return " and ".join(texts) or (spec.allowed or "")


def conforms(value: Any, kind: Any) -> bool:
    """Whether a plain config value fits a type hint; hints this does not know are left to the code."""
    origin, args = get_origin(kind), get_args(kind)
    if kind is Any:
        return True
    if origin is Annotated:
        return conforms(value, args[0])
    if origin in (Union, UnionType):
        return any(conforms(value, arg) for arg in args)
    if origin is Literal:
        return value in args
    if kind is float:
        return isinstance(value, (int, float)) and not isinstance(value, bool)
    if kind is int:
        return isinstance(value, int) and not isinstance(value, bool)
    if origin is tuple and args and args[-1] is not Ellipsis:
        return isinstance(value, (list, tuple)) and len(value) == len(args) and all(map(conforms, value, args))
    if origin in (tuple, list, Sequence):
        return isinstance(value, (list, tuple)) and all(conforms(item, args[0]) for item in value if args)
    if origin in (dict, Mapping):
        return isinstance(value, Mapping) and all(conforms(v, args[1]) for v in value.values() if args)
    if dataclasses.is_dataclass(kind):
        return isinstance(value, (Mapping, kind))
    return isinstance(value, kind) if isinstance(kind, type) else True


def describe(kind: Any) -> str:
    """A type hint in words, for messages and the reference."""
    origin, args = get_origin(kind), get_args(kind)
    if origin is Annotated:
        return describe(args[0])
    if origin in (Union, UnionType):
        return " or ".join(describe(arg) for arg in args)
    if origin is Literal:
        return " or ".join(map(repr, args))
    if origin is tuple and args and args[-1] is not Ellipsis:
        return f"a list of {len(args)} {'numbers' if all(arg in (int, float) for arg in args) else 'values'}"
    if origin in (tuple, list, Sequence):
        return "a list"
    if origin in (dict, Mapping):
        return f"a mapping to {describe(args[1])}" if args and args[1] is not Any else "a mapping"
    names = {bool: "true or false", int: "an integer", float: "a number", str: "a string", type(None): "null"}
    return names.get(kind, getattr(kind, "__name__", str(kind)))


def _choices(spec: Spec) -> str:
    return f"one of {', '.join(map(str, spec.choices))}" if spec.choices else ""
