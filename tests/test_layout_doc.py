"""The package layout page is generated from the modules' docstrings, so it lists every module as the code has it."""

from __future__ import annotations

import importlib.util

from conftest import ROOT

PAGE = ROOT / "docs" / "reference" / "layout.md"
TOOL = ROOT / "docs" / "tooling" / "layout.py"


def test_the_layout_page_is_current() -> None:
    spec = importlib.util.spec_from_file_location("layout_tool", TOOL)
    assert spec is not None and spec.loader is not None
    tool = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(tool)
    assert PAGE.read_text() == tool.layout(), "regenerate it: python docs/tooling/layout.py docs/reference/layout.md"
