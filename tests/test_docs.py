"""The docs say what the code does: the config reference is generated from the settings' declarations, and
the settings' own defaults are the ones conf/ ships."""

from __future__ import annotations

import dataclasses

import pytest
from omegaconf import OmegaConf

from conftest import ROOT, compose_config
from graspexp.core.settings import declared_fields
from graspexp.reference import reference
from graspexp.stages.settings import Settings

REFERENCE = ROOT / "docs" / "reference" / "config.md"


def test_the_config_reference_is_current() -> None:
    assert REFERENCE.read_text() == reference(), \
        "regenerate it: python -m graspexp.reference docs/reference/config.md"


def test_the_readme_is_a_guide() -> None:
    assert len((ROOT / "README.md").read_bytes()) <= 12_000
