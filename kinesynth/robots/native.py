"""Output of native libraries: what Pinocchio's URDF and SRDF parsers (urdfdom, console_bridge) print.

Those parsers write their diagnostics straight to the process's file descriptors 1 and 2, below
Python's ``sys.stdout``/``sys.stderr``. kinesynth prints nothing, so :func:`captured_output` redirects
both descriptors to a temporary file around a native call and hands back the text, which the caller
turns into an error message or a ``KinesynthWarning``.
"""

from __future__ import annotations

import os
import re
import sys
import tempfile
import warnings
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from typing import Any

from kinesynth.errors import KinesynthWarning, RobotLoadError

#: console_bridge's source-location lines ("at line 110 in .../model.cpp") say nothing to a user.
SOURCE_LOCATION = re.compile(r"^\s*at line \d+ in \S+\s*$")
#: console_bridge's level tags ("Error:   ", "Warning: ") in front of a message.
LEVEL = re.compile(r"^(Error|Warning|Info|Debug):\s*")


@dataclass
class Captured:
    """What the native code printed inside a :func:`captured_output` block (filled when it ends)."""

    text: str = ""

    @property
    def message(self) -> str:
        """The printed lines on one line, without source locations, ``"; "``-joined."""
        lines = [line.strip() for line in self.text.splitlines()]
        kept = [
            re.sub(r"\s+", " ", LEVEL.sub("", line))
            for line in lines
            if line and not SOURCE_LOCATION.match(line)
        ]
        return "; ".join(kept)


@contextmanager
def captured_output() -> Iterator[Captured]:
    """Redirect file descriptors 1 and 2 to a temporary file for the block; the text is in the result."""
    captured = Captured()
    for stream in (sys.stdout, sys.stderr):
        stream.flush()
    saved = [os.dup(1), os.dup(2)]
    with tempfile.TemporaryFile() as sink:
        try:
            os.dup2(sink.fileno(), 1)
            os.dup2(sink.fileno(), 2)
            yield captured
        finally:
            for stream in (sys.stdout, sys.stderr):
                stream.flush()
            os.dup2(saved[0], 1)
            os.dup2(saved[1], 2)
            for fd in saved:
                os.close(fd)
            sink.seek(0)
            captured.text = sink.read().decode("utf-8", errors="replace")


def native_call(what: str, call: Callable[[], Any]) -> Any:
    """``call()`` with the native parsers' printed diagnostics captured.

    A failure raises ``RobotLoadError`` with ``what`` (the file), the parser's printed diagnostics and its
    exception; diagnostics printed by a call that succeeds become one ``KinesynthWarning``.
    """
    failure: Exception | None = None
    with captured_output() as printed:
        try:
            result = call()
        except (RuntimeError, ValueError, OSError, IndexError) as error:
            failure = error
    if failure is not None:
        said = "; ".join(part for part in (printed.message, str(failure).strip()) if part)
        raise RobotLoadError(f"{what} could not be loaded: {said or type(failure).__name__}")
    if printed.message:
        warnings.warn(f"{what}: {printed.message}", KinesynthWarning, stacklevel=4)
    return result
