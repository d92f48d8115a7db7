"""The package layout page (docs/reference/layout.md), generated from the first paragraph of every module's
docstring, so the page names each module as it is and says what the module says of itself. Tooling for the docs,
not part of graspexp; tests/test_layout_doc.py checks that the committed page is current.

    python docs/tooling/layout.py docs/reference/layout.md     # write the page; no argument: print it

The docstrings are read with `ast`, never by importing, so the page can be made without the package's
dependencies. The layers come in the order of LAYERS, bottom first; a top-level module or package missing from
LAYERS comes last, so the page still lists every module.
"""

from __future__ import annotations

import argparse
import ast
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
PACKAGE = ROOT / "src" / "graspexp"
LAYERS = ("core", "dataset", "sim", "execution", "learn", "tracking", "stages", "config", "reference", "cli")
# the repository's other top-level entries: path -> a file whose docstring describes it, or the description itself
OUTSIDE = {
    "run.py": ROOT / "run.py",
    "conf/": "The config groups, one YAML file per option, and config.yaml, the defaults list.",
    "assets/": "graspexp's own gripper URDFs (assets/grippers/).",
    "tests/": "The test suite: `python -m pytest -q`.",
    "benchmarks/": ROOT / "benchmarks" / "__init__.py",
    "studies/": ROOT / "studies" / "__init__.py",
    "docs/": "These pages (mkdocs.yml at the repository root); docs/tooling/ makes some of them.",
    "outputs/": "Run products: runs, sweeps, the local MLflow store (git-ignored).",
}
GENERATED = ("<!-- generated from the modules' docstrings by docs/tooling/layout.py, do not edit: "
             "python docs/tooling/layout.py docs/reference/layout.md -->")
INTRO = """\
`src/graspexp/`, layer by layer from the bottom: a layer imports only layers listed before it, never one after
it (`tests/test_layers.py` holds which), and only `graspexp.sim` loads PyBullet, so loading a model or a
dataset never does."""


def summary(path: Path) -> str:
    """The first paragraph of a module's docstring on one line, its pipes escaped for a Markdown table."""
    docstring = ast.get_docstring(ast.parse(path.read_text(), filename=str(path)))
    if not docstring:
        return "(no docstring)"
    return " ".join(docstring.split("\n\n")[0].split()).replace("|", "\\|")


def dotted(path: Path) -> str:
    parts = path.relative_to(PACKAGE.parent).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def modules(package: Path) -> list[Path]:
    """The modules of a package below its `__init__`, by name, each subpackage's `__init__` before its own."""
    found = []
    for path in sorted(package.iterdir()):
        if path.is_dir() and (path / "__init__.py").is_file():
            found += [path / "__init__.py", *modules(path)]
        elif path.suffix == ".py" and path.name != "__init__.py":
            found.append(path)
    return found


def layer_section(path: Path) -> list[str]:
    """A layer's heading, what its module or package says it is, and a package's modules as a table."""
    if path.is_file():
        return [f"## `{dotted(path)}`", "", summary(path), ""]
    lines = [f"## `{dotted(path)}`", "", summary(path / "__init__.py"), "", "| module | what it is |", "|---|---|"]
    lines += [f"| `{dotted(module)}` | {summary(module)} |" for module in modules(path)]
    return [*lines, ""]


def layers(package: Path) -> list[Path]:
    """The package's top-level modules and subpackages in LAYERS order; those LAYERS does not name, last."""
    tops = {path.stem: path for path in package.iterdir()
            if (path.suffix == ".py" and path.name != "__init__.py") or (path / "__init__.py").is_file()}
    return [tops[name] for name in LAYERS if name in tops] + [tops[name] for name in sorted(set(tops) - set(LAYERS))]


def layout(package: Path = PACKAGE) -> str:
    """The whole page."""
    lines = ["# Package layout", "", GENERATED, "", summary(package / "__init__.py"), "", INTRO, ""]
    for path in layers(package):
        lines += layer_section(path)
    lines += ["## Outside the package", "", "| path | what it is |", "|---|---|"]
    lines += [f"| `{name}` | {summary(about) if isinstance(about, Path) else about} |" for name, about in OUTSIDE.items()]
    return "\n".join(lines) + "\n"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("out", nargs="?", type=Path, help="the page to write (default: print it)")
    args = parser.parse_args()
    if args.out:
        args.out.write_text(layout())
    else:
        print(layout(), end="")


if __name__ == "__main__":
    main()
