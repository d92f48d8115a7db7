"""The docs say what the code does: the config reference and the guides' options and registries tables are generated
from conf/ and the declarations, and what the pages say debug=small and the held-out estimate do is what they do."""

from __future__ import annotations

import re

import pytest

from conftest import CONF, ROOT, compose_config, train_settings
from graspexp.dataset import load_dataset, usable_rows
from graspexp.learn.registries import CLASSIFIERS, FEATURES
from graspexp.learn.training import TrainSettings, train_classifier
from graspexp.reference import BLOCK, PAGES, reference, rewrite, summary

REFERENCE = ROOT / "docs" / "reference" / "config.md"
GRASPS = ROOT / "tests" / "data" / "model_before_layout_rows.csv"  # 40 collected grasps, 17 held


def test_the_config_reference_is_current() -> None:
    assert REFERENCE.read_text() == reference(), \
        "regenerate it: python -m graspexp.reference docs/reference/config.md"


@pytest.mark.parametrize("page", PAGES)
def test_the_guides_generated_tables_are_current(page: str) -> None:
    """Each guide has a generated block and it is what conf/ and the registries give now (a new option file or
    registered type changes it)."""
    text = (ROOT / page).read_text()
    assert BLOCK.search(text), f"{page} has no generated block"
    assert rewrite(text) == text, "regenerate them: python -m graspexp.reference --pages"


def test_the_readme_is_a_guide() -> None:
    assert len((ROOT / "README.md").read_bytes()) <= 12_000


def test_debug_small_is_small_under_the_default_scheme_and_says_so() -> None:
    """debug=small holds out 2 folds once under the default repeated_kfold (not its 5 x 3), training a dataset fits
    one pass that holds every row out once, and the sentence the guides' tables show gives the same counts."""
    cfg = compose_config(["debug=small"])
    settings = train_settings(cfg)
    assert settings.scheme == TrainSettings().scheme == "repeated_kfold"
    assert (settings.outer_folds, settings.repeats, settings.cv_folds) == (2, 1, 2)

    dataset = usable_rows(load_dataset(GRASPS))
    tunable = CLASSIFIERS.build(cfg.classifier, features=FEATURES.build(cfg.features, rest_rpy=(0.0, 0.0, 0.0)), seed=0)
    result = train_classifier(dataset, tunable, settings, seed=0)
    assert result.metrics["passes"] == settings.repeats
    assert sorted(result.held_out["grasp_id"]) == sorted(dataset["grasp_id"])

    said = summary(CONF / "debug" / "small.yaml")
    assert f"{settings.outer_folds} folds x {settings.repeats} repeat" in said
    assert f"{cfg.collect.num_grasps} grasps" in said and f"{cfg.evaluate.num_grasps} fresh" in said


def test_no_page_says_train_splits_counts_under_repeated_kfold() -> None:
    """`train.splits` is read by `train.scheme=splits` only, so a paragraph naming it names that scheme too."""
    pages = [ROOT / "README.md", *sorted((ROOT / "docs").rglob("*.md"))]
    for page in pages:
        if page == REFERENCE:
            continue
        for paragraph in re.split(r"\n\s*\n", page.read_text()):
            if "train.splits" in paragraph:
                assert "scheme=splits" in paragraph, f"{page.relative_to(ROOT)}: {paragraph[:200]}"
