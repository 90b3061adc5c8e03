"""The quiet exit drops nanobind's leak report from stderr and keeps everything else written there."""

from __future__ import annotations

import subprocess
import sys
import textwrap

from ompl_taskspace.core.exit_noise import filter_leak_report

# an OMPL state space holding a Python projection that refers back to it: alive at shutdown, so
# nanobind reports it (and its types and functions) as leaked
_LEAK = """
from ompl import base as ob

space = ob.RealVectorStateSpace(2)


class Projection(ob.ProjectionEvaluator):
    def __init__(self, space):
        super().__init__(space)
        self.space = space

    def getDimension(self):
        return 1

    def project(self, state, out):
        out[0] = 0.0


space.registerDefaultProjection(Projection(space))
print("stdout line")
"""

_SCRIPT = """
import atexit
import sys


def earlier():  # registered before the silencer, so it runs after it, during the exit
    print("line of an earlier handler", file=sys.stderr)


atexit.register(earlier)
from ompl_taskspace.core.exit_noise import silence_exit_noise

silence_exit_noise()
atexit.register(lambda: print("line of a later handler", file=sys.stderr))


def fails():
    raise RuntimeError("a late error")


atexit.register(fails)
"""


def _run(code: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-c", textwrap.dedent(code)], capture_output=True, text=True, timeout=120, check=False
    )


def test_the_bindings_print_a_leak_report_at_exit() -> None:
    """Why the filter exists: without it the report is on stderr."""
    proc = _run(_LEAK)
    assert proc.returncode == 0 and proc.stdout == "stdout line\n"
    assert "nanobind: leaked" in proc.stderr and " - leaked " in proc.stderr


def test_only_the_leak_report_is_dropped() -> None:
    proc = _run(_SCRIPT + _LEAK)
    assert proc.returncode == 0 and proc.stdout == "stdout line\n"
    err = proc.stderr
    assert "line of a later handler" in err
    assert "line of an earlier handler" in err  # written after the filter started
    assert "RuntimeError: a late error" in err and "Exception ignored in atexit callback" in err
    assert "nanobind" not in err and "leaked" not in err


def test_filter_drops_exactly_the_report_lines() -> None:
    text = [
        b"an error before\n",
        b"nanobind: leaked 2 instances!\n",
        b' - leaked instance 0x1 of type "ompl._ompl.base.RealVectorStateSpace"\n',
        b"nanobind: leaked 3 types!\n",
        b' - leaked type "ompl._ompl.base.StateSpace"\n',
        b" - ... skipped remainder\n",
        b"nanobind: this is likely caused by a reference counting issue in the binding code.\n",
        b"See https://nanobind.readthedocs.io/en/latest/refleaks.html\n",
        b"an error after\n",
        b" - a list item of something else\n",
        b"nanobind: leaked 1 functions!\n",
        b"See https://nanobind.readthedocs.io/en/latest/refleaks.html",  # the last line has no newline
    ]
    assert list(filter_leak_report(text)) == [
        b"an error before\n",
        b"an error after\n",
        b" - a list item of something else\n",
    ]
