"""Atomic file writes: a result file is either written whole or not at all.

``atomic_write`` runs the writer on a temporary file in the destination's folder, flushes and syncs it,
then ``os.replace``-s it onto the destination, so that an interrupted or failing write never leaves
half a file behind and never destroys the previous version.
"""

from __future__ import annotations

import contextlib
import os
import uuid
from collections.abc import Callable
from pathlib import Path
from typing import BinaryIO

from kinesynth.errors import KinesynthError, TrajectoryFileError


def atomic_write(
    path: Path | str,
    write: Callable[[BinaryIO], object] | bytes,
    error: type[KinesynthError] = TrajectoryFileError,
) -> None:
    """Write ``path`` atomically: ``write`` is bytes or a function given the open binary file.

    Failures are raised as ``error`` naming the file; the temporary file is removed.
    """
    path = Path(path)
    writer = (lambda fh: fh.write(write)) if isinstance(write, bytes) else write
    tmp = path.parent / f".{path.name}.{uuid.uuid4().hex}.tmp"
    flags = os.O_WRONLY | os.O_CREAT | os.O_EXCL | getattr(os, "O_BINARY", 0)
    try:
        fd = os.open(tmp, flags, 0o666)
    except OSError as err:
        raise error(f"{path}: cannot create a temporary file in {path.parent}: {err.strerror}") from err
    try:
        with os.fdopen(fd, "wb") as fh:
            writer(fh)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    except BaseException as err:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        if isinstance(err, OSError):
            raise error(f"{path}: write failed: {err.strerror or err}") from err
        raise
