"""Turning composed Hydra config nodes into the plain values and dataclasses the code works with."""

from __future__ import annotations

import dataclasses
import os
from typing import Any, TypeVar

from omegaconf import DictConfig, OmegaConf

from graspexp.errors import ConfigError

T = TypeVar("T")


def plain(node: Any) -> Any:
    """A resolved, plain Python copy of a config node (dicts and lists stay dicts and lists)."""
    if isinstance(node, DictConfig) or OmegaConf.is_list(node):
        return OmegaConf.to_container(node, resolve=True)
    return node


def cores() -> int:
    """The cores this process may run on (its CPU affinity: a SLURM job's or a cpuset's share, not the
    whole machine's; a CPU quota such as docker --cpus is not seen)."""
    return len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count() or 1


def process_count(value: int | str) -> int:
    """A number of processes from config: a count, or `auto` for one per core."""
    return cores() if value == "auto" else int(value)


def dataclass_from(cls: type[T], node: Any, key: str) -> T:
    """Build dataclass `cls` from config group `key`, naming any key it does not know."""
    values = plain(node) or {}
    known = {field.name: field for field in dataclasses.fields(cls)}
    for name, value in values.items():
        if name not in known:
            raise ConfigError(f"{key}.{name}", value, f"one of the keys {', '.join(sorted(known))}")
    return cls(**values)
