"""`make demo` installs only the runtime; `make test` (also after `make demo`) installs the dev extras."""

from __future__ import annotations

import shutil
import subprocess
from pathlib import Path

import pytest

ROOT = Path(__file__).parents[1]
DEV_INSTALL = "-e '.[dev,ray,sb3]'"
RUNTIME_INSTALL = "-c constraints.txt -e .\n"

pytestmark = pytest.mark.skipif(shutil.which("make") is None, reason="needs make")


def dry_run(target: str, venv: Path) -> str:
    """The commands `make TARGET` would run with its virtual environment at `venv` (none are run)."""
    done = subprocess.run(
        ["make", "-n", "-C", str(ROOT), target, f"VENV={venv}"], capture_output=True, text=True, check=True
    )
    return done.stdout


def test_demo_installs_only_the_runtime(tmp_path: Path) -> None:
    commands = dry_run("demo", tmp_path / "venv")
    assert RUNTIME_INSTALL in commands and DEV_INSTALL not in commands
    assert "bt-nav run trees/encinitas_low.yaml" in commands


def test_test_after_demo_installs_the_dev_extras_and_demo_after_test_installs_nothing(tmp_path: Path) -> None:
    venv = tmp_path / "venv"
    (venv / "bin").mkdir(parents=True)
    (venv / "bin" / "python").touch()
    (venv / ".installed-runtime").touch()  # what `make demo` leaves
    assert DEV_INSTALL in dry_run("test", venv)
    (venv / ".installed-dev").touch()  # what `make test` leaves
    assert "pip install" not in dry_run("demo", venv) and "pip install" not in dry_run("test", venv)
