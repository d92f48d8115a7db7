"""The docs say what the code does: the config reference and the guides' options and registries tables are generated
from conf/ and the declarations, what the pages say debug=small and the held-out estimate do is what they do, and
extend.md's YAML examples are options as conf/ writes them."""

from __future__ import annotations

import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
from omegaconf import OmegaConf

from conftest import CONF, ROOT, compose_config, train_settings
from graspexp.config import compose
from graspexp.dataset import load_dataset, usable_rows
from graspexp.learn.registries import CLASSIFIERS, FEATURES
from graspexp.learn.training import TrainSettings, train_classifier
from graspexp.reference import BLOCK, PAGES, reference, rewrite, summary
from graspexp.stages.settings import COMPONENTS

pytestmark = pytest.mark.slow  # processes of their own: run.py jobs, sweeps, servers, docs generated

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


def test_the_reference_command_answers_help_and_writes_no_file_of_an_option(tmp_path: Path) -> None:
    command = [sys.executable, "-m", "graspexp.reference"]
    helped = subprocess.run([*command, "--help"], cwd=tmp_path, capture_output=True, text=True, timeout=120)
    assert helped.returncode == 0 and helped.stdout.startswith("usage: python -m graspexp.reference")
    assert "--pages" in helped.stdout
    wrong = subprocess.run([*command, "--pgs"], cwd=tmp_path, capture_output=True, text=True, timeout=120)
    assert wrong.returncode == 2 and "unrecognized arguments: --pgs" in wrong.stderr
    assert not list(tmp_path.iterdir())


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


def yaml_examples(page: Path) -> list[tuple[str, str, str]]:
    """A page's YAML examples as (group, option, text): each is the new file the last `conf/<group>/<option>.yaml`
    before it names that conf/ does not have yet."""
    text = page.read_text()
    found = []
    for block in re.finditer(r"^```yaml\n(.*?)^```", text, re.MULTILINE | re.DOTALL):
        named = [(group, option) for group, option in re.findall(r"`conf/(\w+)/(\w+)\.yaml`", text[:block.start()])
                 if not (CONF / group / f"{option}.yaml").exists()]
        found.append((*named[-1], block[1]))
    return found


def test_extend_yaml_examples_compose_pass_their_checks_and_set_only_what_differs(tmp_path: Path) -> None:
    """An example of an existing type, put into a copy of conf/, composes over its schema (or the option it starts
    from), passes its registry's checks, and sets no key to the value it would have anyway; one of a new type
    names that type's schema. Before the schemas, the examples said `type:` and repeated every default."""
    conf = tmp_path / "conf"
    shutil.copytree(CONF, conf)
    examples = yaml_examples(ROOT / "docs" / "how-to" / "extend.md")
    assert {group for group, _, _ in examples} >= {"gripper", "object", "sampler"}
    for group, option, text in examples:
        values = OmegaConf.create(text)
        assert "type" not in values and "defaults" in values, f"{option}: name the schema in the defaults list"
        schema = re.search(rf"/schema/{group}/(\w+)@_here_", text)
        if schema and schema[1] not in COMPONENTS[group].names():
            continue  # a new type: its schema is stored once it is registered
        (conf / group / f"{option}.yaml").write_text(text)
        (conf / group / "base_of_example.yaml").write_text(OmegaConf.to_yaml({"defaults": values.defaults}))
        composed = compose([f"{group}={option}"], conf)[group]
        COMPONENTS[group].check(composed)
        base = OmegaConf.to_container(compose([f"{group}=base_of_example"], conf)[group], resolve=False)
        same = [key for key in values if key != "defaults" and base.get(key) == OmegaConf.to_container(values)[key]]
        assert not same, f"{group}={option} sets {same} to their defaults"
