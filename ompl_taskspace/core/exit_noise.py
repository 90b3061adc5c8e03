"""Drop nanobind's leak report from stderr at interpreter exit, and nothing else.

At interpreter exit nanobind (the binding library of OMPL's Python modules) lists on stderr the
objects it considers leaked: ``nanobind: leaked 4 instances!``, indented ``- leaked ...`` lines,
``nanobind: this is likely caused by ...`` and a closing ``See https://nanobind.readthedocs.io/...``
line. The objects are OMPL wrappers still alive while the interpreter shuts down (a state space
holding a Python projection, a Python goal); the operating system reclaims them, so the report
is cosmetic, but it buries a command's one-line error message.

Why a filter and not a switch: nanobind's own switch, the C++ ``nb::set_leak_warnings(false)``,
is not exposed by the ompl 2.0.1 bindings (their Python modules have nothing about leaks), and
nanobind prints the report from a C handler registered with ``Py_AtExit``, which runs after the
interpreter has been finalised, when no Python code (not even a thread) runs any more.

So :func:`silence_exit_noise` filters the file descriptor: at exit (after the ``atexit`` handlers
registered after it, i.e. after the tool's own output) it starts a small filter process (this
module run as a script, :func:`filter_leak_report`), points fd 2 at a pipe into it, and the
filter forwards every line to the original stderr except the lines of the leak report. Anything
else written later (``atexit`` handlers registered before it, exceptions during finalisation)
still reaches stderr. The filter ends when the process has exited (end of the pipe); it may write
its last lines just after the process is gone. Where no process can be started, stderr stays as
it is (the report then shows).
"""

from __future__ import annotations

import atexit
import os
import sys
from collections.abc import Iterable, Iterator

__all__ = ["filter_leak_report", "silence_exit_noise"]

#: the first line of the report (one per kind: instances, keep_alive records, types, functions)
_REPORT_START = b"nanobind: leaked "
#: the lines that continue it: the listed objects, "... skipped remainder", the closing hint
_REPORT_CONTINUATION = (b" - ", b"nanobind: ", b"See https://nanobind.readthedocs.io/")


def filter_leak_report(lines: Iterable[bytes]) -> Iterator[bytes]:
    """Every line of ``lines`` except those of nanobind's leak report.

    The report starts at a line beginning ``nanobind: leaked`` and goes on while lines begin with
    ``" - "``, ``"nanobind: "`` or nanobind's documentation address; the first other line ends it
    and is kept.
    """
    in_report = False
    for line in lines:
        if line.startswith(_REPORT_START) or (in_report and line.startswith(_REPORT_CONTINUATION)):
            in_report = True
            continue
        in_report = False
        yield line


def _forward(src: int, dst: int) -> None:
    """Copy ``src`` to ``dst`` line by line, without the leak report (the filter process's work)."""
    with os.fdopen(src, "rb") as inp, os.fdopen(dst, "wb") as out:
        try:
            for line in filter_leak_report(inp):
                out.write(line)
                out.flush()
        except BrokenPipeError:  # nobody reads stderr any more: nothing left to forward
            pass


def _start_filter() -> None:
    """Point fd 2 at a pipe into a filter process writing to the original stderr (no-op where impossible)."""
    try:
        sys.stdout.flush()
        sys.stderr.flush()
    except (OSError, ValueError, AttributeError):  # closed or missing streams
        pass
    spawn = getattr(os, "posix_spawn", None)
    if spawn is None or not sys.executable:
        return
    try:
        r, w = os.pipe()  # both close on exec: the filter keeps only its stdin and stdout
    except OSError:
        return
    try:
        spawn(
            sys.executable,
            [sys.executable, "-S", "-I", os.path.abspath(__file__)],
            os.environ,
            file_actions=[(os.POSIX_SPAWN_DUP2, r, 0), (os.POSIX_SPAWN_DUP2, 2, 1)],
        )
        os.dup2(w, 2)
    except OSError:  # no process, or stderr is closed: leave stderr as it is
        pass
    finally:
        os.close(r)
        os.close(w)


def silence_exit_noise() -> None:
    """Filter nanobind's leak report out of stderr at interpreter exit (registered once per process)."""
    if not getattr(silence_exit_noise, "_registered", False):
        atexit.register(_start_filter)
        silence_exit_noise._registered = True  # type: ignore[attr-defined]


if __name__ == "__main__":  # the filter process
    _forward(0, 1)
