"""The learning components' registries: YAML names a `type` from one of these."""

from __future__ import annotations

from graspexp.core.registry import Registry

FEATURES = Registry("features", ["graspexp.learn.features", "graspexp.learn.geometry"], runtime=("rest_rpy", "hand"))
CLASSIFIERS = Registry("classifier", ["graspexp.learn.classifiers"], runtime=("features", "seed"))
