"""The machine a benchmark ran on, for ``RESULTS.md``: cores, CPU model, memory, versions, source revision."""

from __future__ import annotations

import os
import platform
import socket
import subprocess
import sys
from importlib import metadata
from pathlib import Path


def _cpu_model() -> str:
    try:
        with open("/proc/cpuinfo") as f:
            for line in f:
                if line.lower().startswith("model name"):
                    return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()


def _memory_gb() -> float | None:
    try:
        with open("/proc/meminfo") as f:
            for line in f:
                if line.startswith("MemTotal:"):
                    return int(line.split()[1]) / 2**20
    except OSError:
        pass
    return None


def _version(dist: str) -> str:
    try:
        return metadata.version(dist)
    except metadata.PackageNotFoundError:
        return "not installed"


def source_revision(package_dir: Path | None = None) -> str:
    """The git revision the running ``ompl_taskspace`` was imported from, for a result to name its code.

    A version number does not change between commits of a checkout, so a benchmark run from a git
    checkout (an editable install, or ``PYTHONPATH`` pointing at one) records the commit of the
    package's own folder, with ``+ changes`` when tracked files differ from it; anything else (an
    installed wheel, no ``git`` on the machine) reads ``not a git checkout``.

    Args:
        package_dir: The folder to ask about; default: the imported package's folder.
    """
    where = package_dir or Path(__file__).resolve().parent.parent

    def git(*args: str) -> subprocess.CompletedProcess[str]:
        return subprocess.run(["git", "-C", str(where), *args], capture_output=True, text=True, timeout=30)

    try:
        head = git("rev-parse", "--short=12", "HEAD")
        if head.returncode != 0:
            return "not a git checkout"
        changed = git("status", "--porcelain", "--untracked-files=no", "--", ".")
    except (OSError, subprocess.SubprocessError):
        return "not a git checkout"
    return head.stdout.strip() + (" + changes" if changed.stdout.strip() else "")


def machine_info() -> dict[str, str]:
    """Host, cores, CPU model, memory, OS, the versions of the packages that matter and the source revision."""
    usable = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count()
    mem = _memory_gb()
    return {
        "host": socket.gethostname(),
        "cores": f"{os.cpu_count()} ({usable} usable)",
        "cpu": _cpu_model(),
        "memory": f"{mem:.1f} GB" if mem else "unknown",
        "os": f"{platform.system()} {platform.release()}",
        "python": sys.version.split()[0],
        "ompl": _version("ompl"),
        "ompl-taskspace": _version("ompl-taskspace"),
        "numpy": _version("numpy"),
        "pin": _version("pin"),
        "coal": _version("coal"),
        "source": source_revision(),
    }
