"""The machine record of a benchmark: the source revision a result names its code by."""

from __future__ import annotations

import shutil
import subprocess
from pathlib import Path

import pytest

from ompl_taskspace.benchmark.machine import machine_info, source_revision

pytestmark = pytest.mark.skipif(shutil.which("git") is None, reason="needs git")


def _git(where: Path, *args: str) -> str:
    done = subprocess.run(["git", "-C", str(where), *args], capture_output=True, text=True, check=True)
    return done.stdout.strip()


def test_revision_of_a_checkout_and_its_changes(tmp_path: Path) -> None:
    """The short commit of the folder's checkout; '+ changes' once a tracked file differs, not for a new file."""
    repo = tmp_path / "repo"
    (repo / "pkg").mkdir(parents=True)
    (repo / "pkg" / "mod.py").write_text("x = 1\n")
    _git(repo, "init", "-q")
    _git(repo, "add", ".")
    _git(repo, "-c", "user.name=t", "-c", "user.email=t@t", "commit", "-q", "-m", "one")
    head = _git(repo, "rev-parse", "--short=12", "HEAD")
    assert source_revision(repo / "pkg") == head
    (repo / "pkg" / "new.py").write_text("y = 2\n")  # untracked: not a change of the committed code
    assert source_revision(repo / "pkg") == head
    (repo / "pkg" / "mod.py").write_text("x = 2\n")
    assert source_revision(repo / "pkg") == f"{head} + changes"


def test_not_a_checkout(tmp_path: Path) -> None:
    assert source_revision(tmp_path) == "not a git checkout"


def test_machine_info_names_the_source() -> None:
    info = machine_info()
    assert info["source"] and isinstance(info["source"], str)
