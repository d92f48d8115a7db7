"""The chunk store a collection writes, resumes and retries from: finished chunks of grasp rows, each written whole
as it finishes (a temp file, then a rename) and recorded in its folder's index, so an interrupted collection loses at
most the chunks in flight and a re-run in the same folder reads the index rather than every chunk file."""

from __future__ import annotations

import dataclasses
import hashlib
import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import pandas as pd

from graspexp.core.errors import ConfigError, DiskFault
from graspexp.core.files import atomic_write
from graspexp.dataset import GraspOutcome
from graspexp.sim.simulator import SceneSpec

INDEX = "index.jsonl"  # one line per chunk file: its grasp ids and whether they are `failed` rows


def fingerprint(spec: SceneSpec, task: str) -> str:
    """Identifies what a chunk folder holds: the scene, the seed and the task; any change makes a new one (but
    where generated files go, and a camera whose view the trials do not read: the same trials)."""
    scene = {key: value for key, value in dataclasses.asdict(spec).items()
             if key not in ("assets", "plugins") and (key != "camera" or spec.sees)}
    text = json.dumps({"spec": scene, "task": task}, sort_keys=True, default=str)
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def _manifest_fingerprint(folder: Path) -> str | None:
    """The fingerprint a chunk folder's manifest records; None without a manifest."""
    manifest = folder / "manifest.json"
    return json.loads(manifest.read_text()).get("fingerprint") if manifest.exists() else None


@dataclass(frozen=True)
class _Entry:
    """What a chunk file holds, as its folder's index records it."""

    ids: frozenset[int]
    failed: bool

    @classmethod
    def of(cls, frame: pd.DataFrame) -> _Entry:
        """A chunk's entry from its rows: `failed` when every one is (such a chunk holds nothing else)."""
        failed = "outcome" in frame and bool((frame["outcome"] == GraspOutcome.FAILED.value).all())
        return cls(frozenset(frame["grasp_id"].astype(int)), failed)

    def line(self, name: str) -> str:
        return json.dumps({"file": name, "ids": sorted(self.ids), "failed": self.failed}) + "\n"


def _entries(folder: Path) -> tuple[dict[str, _Entry], bool]:
    """Each chunk file's entry, from the index, and whether the index must be rewritten: a file it does not list
    (written by a run that died between the file and its line, or by a version without an index) is read once, a
    torn or stale line dropped."""
    entries: dict[str, _Entry] = {}
    stale = False
    index = folder / INDEX
    for text in index.read_text().splitlines() if index.exists() else []:
        try:
            record = json.loads(text)
            entries[record["file"]] = _Entry(frozenset(record["ids"]), bool(record["failed"]))
        except (ValueError, KeyError, TypeError):
            stale = True
    present = {path.name for path in folder.glob("chunk_*.parquet")}
    for name in set(entries) - present:
        del entries[name]
        stale = True
    for name in sorted(present - set(entries)):
        entries[name] = _Entry.of(pd.read_parquet(folder / name))
        stale = True
    return entries, stale


class ChunkStore:
    """Finished chunks of one collection: `chunk_<first id>.parquet` files, the index of their ids and a manifest
    naming the config they came from."""

    def __init__(self, folder: Path, fingerprint: str) -> None:
        self.folder = folder
        self.fingerprint = fingerprint
        try:
            folder.mkdir(parents=True, exist_ok=True)
            found = _manifest_fingerprint(folder)
            if found is None:
                record = json.dumps({"fingerprint": fingerprint})
                atomic_write(folder / "manifest.json", lambda tmp: tmp.write_text(record))
            elif found != fingerprint:
                raise ConfigError("hydra.run.dir", str(folder.parent.parent),
                                  "a fresh run directory, or one whose chunks came from this same config",
                                  "these chunks were collected with another config; choose another directory")
        except OSError as error:
            raise DiskFault(f"cannot write chunks into {folder} ({error.strerror})") from error
        self._index, stale = _entries(folder)
        if stale:
            self._rewrite()

    def files(self) -> list[Path]:
        return sorted(self.folder.glob("chunk_*.parquet"))

    def forget_failed(self) -> int:
        """Remove the chunks recorded `failed` (a worker died on them twice: nothing was measured), so they
        are run again; returns how many grasps they held. Such a chunk holds nothing else."""
        failed = {name: entry for name, entry in self._index.items() if entry.failed}
        for name in failed:
            (self.folder / name).unlink()
            del self._index[name]
        if failed:
            self._rewrite()
        return sum(len(entry.ids) for entry in failed.values())

    def done_ids(self) -> set[int]:
        return {i for entry in self._index.values() for i in entry.ids}

    def write(self, rows: list[dict[str, Any]]) -> None:
        frame = pd.DataFrame(rows)
        name = f"chunk_{int(frame['grasp_id'].min()):07d}.parquet"
        atomic_write(self.folder / name, lambda tmp: frame.to_parquet(tmp, index=False))
        self._record(name, _Entry.of(frame))

    def frame(self) -> pd.DataFrame:
        return pd.concat([pd.read_parquet(path) for path in self.files()], ignore_index=True).sort_values(
            "grasp_id", ignore_index=True)

    def adopt(self, other: Path) -> int:
        """Copy finished chunks from an earlier run's folder with the same fingerprint; returns how many."""
        if _manifest_fingerprint(other) not in (None, self.fingerprint):
            raise ConfigError("collect.resume", str(other.parent.parent), "the run directory of an earlier "
                              "collection with this config", "its chunks were collected with another config")
        copied, done = 0, self.done_ids()
        for name, entry in sorted(_entries(other)[0].items()):
            if entry.ids & done:  # chunks of active rounds hold scattered ids: never hold an id twice
                continue
            atomic_write(self.folder / name, lambda tmp, source=other / name: tmp.write_bytes(source.read_bytes()))
            self._record(name, entry)
            copied, done = copied + 1, done | entry.ids
        return copied

    def _record(self, name: str, entry: _Entry) -> None:
        """One index line after its file is in place: a crash between the two leaves a file the next load reads."""
        self._index[name] = entry
        try:
            with (self.folder / INDEX).open("a") as index:
                index.write(entry.line(name))
        except OSError as error:
            raise DiskFault(f"cannot write the chunk index of {self.folder} ({error.strerror})") from error

    def _rewrite(self) -> None:
        text = "".join(entry.line(name) for name, entry in sorted(self._index.items()))
        atomic_write(self.folder / INDEX, lambda tmp: tmp.write_text(text))


def find_resumable(roots: list[Path], store: ChunkStore) -> Path | None:
    """The most recent other chunk folder under `roots` collected with the same fingerprint."""
    matches = []
    for root in roots:
        for manifest in root.glob(f"**/chunks/{store.folder.name}/manifest.json"):
            if _manifest_fingerprint(manifest.parent) == store.fingerprint and \
                    manifest.parent.resolve() != store.folder.resolve():
                matches.append(manifest.parent)
    return max(matches, key=lambda path: path.stat().st_mtime, default=None)
