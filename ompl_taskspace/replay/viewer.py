"""Opening a replay file in the Rerun viewer, where a window can open.

:func:`open_viewer` starts the viewer shipped with the ``rerun-sdk`` wheel in the background and
never waits for it; where no window can open (no display), it says where the file is and the
command that opens it instead.
"""

from __future__ import annotations

import os
import shlex
import shutil
import subprocess
import sys
from pathlib import Path

from ompl_taskspace.core.exceptions import InvalidValueError


def _viewer_command() -> list[str]:
    """The command that starts the Rerun viewer shipped with the ``rerun-sdk`` wheel."""
    exe = "rerun.exe" if sys.platform == "win32" else "rerun"
    beside = Path(sys.executable).parent / exe
    if beside.is_file():
        return [str(beside)]
    found = shutil.which("rerun")
    if found:
        return [found]
    return [sys.executable, "-m", "rerun_cli"]


def _no_display_reason() -> str | None:
    """Why no viewer window can open here, or None when a display seems available."""
    if sys.platform in ("win32", "darwin"):
        return None
    if os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"):
        return None
    return "no display (neither DISPLAY nor WAYLAND_DISPLAY is set)"


def open_viewer(path: str | Path, *, wait: float = 1.0) -> str:
    """Open the Rerun viewer on a replay file, or say where the file is and how to open it.

    The viewer is started in the background (``rerun FILE.rrd``) only where a window can open (on
    Linux: ``DISPLAY`` or ``WAYLAND_DISPLAY`` is set); this function never waits for it to close
    and never raises because no viewer can start.

    Args:
        path: The ``.rrd`` file.
        wait: Seconds to watch the viewer for an immediate failure [s].

    Returns:
        One line for the user: that the viewer was opened, or where the file is and the
        command that opens it.

    Raises:
        InvalidValueError: ``path`` is not an existing ``.rrd`` file, or the file is empty or not a Rerun
            recording.
    """
    p = Path(path).expanduser()
    if not p.is_file():
        raise InvalidValueError(
            "replay file",
            str(p),
            "an existing .rrd file (write one with ompl_taskspace.replay.write_rrd or `ompl-taskspace plan ... --rrd FILE`)",
        )
    if p.suffix.lower() != ".rrd":
        raise InvalidValueError(
            "replay file", str(p), "a Rerun recording (.rrd), not a " + (p.suffix or "file without suffix")
        )
    with open(p, "rb") as f:  # a Rerun recording starts with its file magic, "RRF" and a version digit
        head = f.read(4)
    if not head.startswith(b"RRF"):
        raise InvalidValueError(
            "replay file",
            str(p),
            "a Rerun recording (.rrd); this file " + ("is empty" if not head else "does not start like one"),
        )
    p = p.resolve()
    how = f"open it with: rerun {shlex.quote(str(p))}"
    reason = _no_display_reason()
    if reason is not None:
        return f"replay file: {p}; the viewer was not started: {reason}; {how}"
    command = [*_viewer_command(), str(p)]
    try:
        proc = subprocess.Popen(
            command,
            stdin=subprocess.DEVNULL,
            stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL,
            start_new_session=True,
        )
    except OSError as exc:
        return f"replay file: {p}; the viewer could not start ({exc}); {how}"
    try:
        code = proc.wait(timeout=wait)
    except subprocess.TimeoutExpired:
        return f"opened the Rerun viewer on {p} (process {proc.pid})"
    if code != 0:
        return f"replay file: {p}; the viewer exited at once with code {code}; {how}"
    return f"handed {p} to the Rerun viewer"
