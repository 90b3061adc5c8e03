"""Quiet interpreter exit for command-line tools and scripts.

At interpreter exit nanobind lists the OMPL objects it considers "leaked" on stderr (a cosmetic
report about Python wrappers still alive during finalisation; docs/ompl_bindings.md, "The leak report
at interpreter exit"). Tools call
:func:`silence_exit_noise` once: after every ``atexit`` handler registered before it (and the
tool's own output) has run, stderr is pointed at the null device.
"""

from __future__ import annotations

import atexit
import os
import sys

__all__ = ["silence_exit_noise"]


def _redirect_stderr() -> None:
    try:
        sys.stdout.flush()
        sys.stderr.flush()
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, 2)
    except (OSError, ValueError):  # closed or missing streams: nothing to silence
        pass


def silence_exit_noise() -> None:
    """Send stderr to the null device at interpreter exit (registered once per process)."""
    if not getattr(silence_exit_noise, "_registered", False):
        atexit.register(_redirect_stderr)
        silence_exit_noise._registered = True  # type: ignore[attr-defined]
