"""graspexp entry point: `python run.py gripper=three object=duck` (see README)."""

from pathlib import Path

if __name__ == "__main__":
    from graspexp.cli import entry

    entry(Path(__file__).resolve().parent / "conf")
