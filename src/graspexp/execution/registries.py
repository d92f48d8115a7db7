"""The executors' registry: YAML names a `type` from it (executor=local, processes, ray)."""

from __future__ import annotations

from graspexp.core.registry import Registry

EXECUTORS = Registry("executor", ["graspexp.execution.executors", "graspexp.execution.ray_cluster"])
