"""Every command README.md and docs/getting-started.md show runs as shown. The commands are read from the pages'
fenced blocks, so a new one is tested without being listed here; each runs from the repository root in a
subprocess, with its own overrides and, appended, ones that send its outputs to the test's tmp dir and keep it
small (real PyBullet, Hydra and a SQLite MLflow store)."""

from __future__ import annotations

import ast
import glob
import os
import re
import shlex
import shutil
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path

import mlflow
import pytest

from conftest import ROOT

pytestmark = pytest.mark.slow  # processes of their own: run.py jobs, sweeps, servers, docs generated

PAGES = ("README.md", "docs/getting-started.md")
# What a test cannot run, by how the command starts, and why.
NOT_RUN = {
    ("pip", "install"): "installs into the environment the suite itself runs in",
    ("python", "-m", "pytest"): "the suite itself",
    ("python", "tests/netns.py"): "the suite itself, in a network namespace of its own",
}
# Servers run until stopped: with --help they still find the executable and check the command's own options.
SERVERS = {("mlflow", "ui"), ("mkdocs", "serve")}
# Appended unless the command sets the key itself: a run of seconds (16 grasps still give debug=small's 2 folds both
# labels), with no pictures.
SMALL = ["debug=small", "sampler=hemisphere_wide", "collect.num_grasps=16", "evaluate.num_grasps=4",
         "render.enabled=false"]
FENCE = re.compile(r"^```(?P<lang>\w+)\n(?P<body>.*?)^```", re.MULTILINE | re.DOTALL)


@dataclass(frozen=True)
class Block:
    """A fenced block of a page: its commands (each an argv) run in order, later ones may use earlier ones' files."""

    page: str
    lang: str
    body: str

    def commands(self) -> list[list[str]]:
        """Its shell commands, each as an argv (`a && b` is two), comments left out."""
        found = []
        for line in self.body.replace("\\\n", " ").splitlines():
            words = shlex.split(line, comments=True)
            while words:
                end = words.index("&&") if "&&" in words else len(words)
                found.append(words[:end])
                words = words[end + 1:]
        return found


def blocks(lang: str) -> list[Block]:
    return [Block(page, found["lang"], found["body"]) for page in PAGES
            for found in FENCE.finditer((ROOT / page).read_text()) if found["lang"] == lang]


def _key(override: str) -> str:
    return override.split("=", 1)[0].lstrip("+~")


def with_small(own: list[str], *extra: str) -> list[str]:
    """A command's own overrides, then each of ours whose key it does not set itself."""
    keys = {_key(arg) for arg in own if "=" in arg}
    return [*own, *(arg for arg in (*SMALL, *extra) if _key(arg) not in keys)]


def is_run_py(argv: list[str]) -> bool:
    return argv[:2] == ["python", "run.py"]


def skipped(argv: list[str] | tuple[str, ...]) -> str | None:
    return next((why for start, why in NOT_RUN.items() if tuple(argv[:len(start)]) == start), None)


def as_run(argv: list[str]) -> list[str]:
    """What the test runs for a command shown (outputs not yet moved): run.py made small, a server asked for --help."""
    if is_run_py(argv):
        return ["python", "run.py", *with_small(argv[2:])]
    return [*argv, "--help"] if tuple(argv[:2]) in SERVERS else argv


def runs_by_block() -> list[tuple[Block, list[list[str]]]]:
    """Each bash block with the commands it is the first to show (as run): a command both pages show runs once."""
    seen: set[tuple[str, ...]] = set()
    found = []
    for block in blocks("bash"):
        new = []
        for argv in (as_run(argv) for argv in block.commands() if not skipped(argv)):
            if tuple(argv) not in seen:
                seen.add(tuple(argv))
                new.append(argv)
        if new:
            found.append((block, new))
    return found


RUNS = runs_by_block()


def finished_runs(tmp_path: Path) -> int:
    client = mlflow.MlflowClient(f"sqlite:///{tmp_path}/outputs/mlflow.db")
    experiment = client.get_experiment_by_name("graspexp")
    return 0 if experiment is None else len(client.search_runs([experiment.experiment_id],
                                                               "attributes.status = 'FINISHED'"))


def in_tmp(arg: str, tmp_path: Path) -> str:
    """An argument with the outputs/ it names moved into the tmp dir, `<run>` the newest run there with that file."""
    arg = re.sub(r"\boutputs/", f"{tmp_path}/outputs/", arg)
    if "<run>" in arg:
        prefix, path = arg.split("=", 1)
        matches = sorted(glob.glob(path.replace("<run>", "*")), key=os.path.getmtime)
        assert matches, f"no earlier command of the block wrote {path}"
        arg = f"{prefix}={matches[-1]}"
    assert not re.search(r"<[a-z ]+>", arg), f"a placeholder the test cannot fill: {arg}"
    return arg


def executable(name: str) -> str:
    if name == "python":
        return sys.executable
    found = shutil.which(name, path=f"{Path(sys.executable).parent}{os.pathsep}{os.environ.get('PATH', '')}")
    assert found, f"{name} is not installed"
    return found


@pytest.mark.parametrize("argv", sorted({tuple(argv) for block in blocks("bash") for argv in block.commands()
                                         if skipped(argv)}), ids=shlex.join)
def test_a_command_not_run_says_why(argv: tuple[str, ...]) -> None:
    pytest.skip(skipped(argv))


def test_every_command_not_run_is_still_shown() -> None:
    """The lists of commands left out match commands the pages show, so none outlives its command."""
    shown = [tuple(argv) for block in blocks("bash") for argv in block.commands()]
    for start in [*NOT_RUN, *SERVERS]:
        assert any(argv[:len(start)] == start for argv in shown), f"no page shows {' '.join(start)} any more"


@pytest.mark.parametrize(("block", "commands"), RUNS,
                         ids=[f"{block.page}:{' / '.join(' '.join(argv[:3]) for argv in commands)}"
                              for block, commands in RUNS])
def test_a_pages_commands_run(block: Block, commands: list[list[str]], tmp_path: Path) -> None:
    """Each command exits 0 without a traceback; each run.py command logs a FINISHED MLflow run (a sweep one per job
    and its parent) to the store its paths.outputs names, and a server's --help prints its usage."""
    for argv in commands:
        extra = [f"paths.outputs={tmp_path}/outputs"] if is_run_py(argv) else []
        command = [executable(argv[0]), *(in_tmp(arg, tmp_path) for arg in argv[1:]), *extra]
        before = finished_runs(tmp_path)
        done = subprocess.run(command, cwd=ROOT, capture_output=True, text=True, timeout=300)
        assert done.returncode == 0 and "Traceback" not in done.stderr, f"{shlex.join(command)}\n{done.stderr}"
        if is_run_py(argv):
            assert finished_runs(tmp_path) > before, shlex.join(command)
        elif argv[-1] == "--help":
            assert done.stdout.startswith("Usage:")


def small_python(code: str) -> str:
    """A Python block with our overrides appended to the list each of its `compose([...])` calls passes (one a line)."""
    lines = code.splitlines(keepends=True)
    for node in ast.walk(ast.parse(code)):
        if isinstance(node, ast.Call) and getattr(node.func, "id", None) == "compose" and node.args \
                and isinstance(node.args[0], ast.List):
            listed, line = node.args[0], lines[node.args[0].lineno - 1]
            small = repr(with_small([item.value for item in listed.elts]))
            lines[listed.lineno - 1] = line[:listed.col_offset] + small + line[listed.end_col_offset:]
    return "".join(lines)


@pytest.mark.parametrize("block", blocks("python"), ids=lambda block: block.page)
def test_a_pages_python_runs(block: Block, tmp_path: Path) -> None:
    """A Python block runs as in a notebook started in an empty folder, where its relative paths land (the tmp dir),
    and every job it runs logs a FINISHED MLflow run to the default store there."""
    code = small_python(block.body)
    done = subprocess.run([sys.executable, "-c", code], cwd=tmp_path, capture_output=True, text=True, timeout=300)
    assert done.returncode == 0 and "Traceback" not in done.stderr, f"{code}\n{done.stderr}"
    assert finished_runs(tmp_path) == code.count("run(compose(")
