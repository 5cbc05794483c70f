"""The verb file format: one NPZ archive of plain arrays and a JSON header, no pickle.

Arrays (``ARRAYS``): ``meta`` (the JSON header, a 0-d string), ``grid`` (K,) the keytime grid indices
of eq. (1), ``center`` (A,) and ``scale`` (A,) the adverb scaling, ``points`` (E, A) the kept
examples' scaled adverbs, ``widths`` (E,) their kernel parameters, ``coefficients`` (1 + A + E, C)
the rows ``[x; r]`` of eq. (15) for the C = NumPoints * NumDOF + K - 1 outputs, ``aligned``
(E, NumPoints, NumDOF) the kept examples on the keytime grid, ``adverbs`` (N, A) every example's.

Header (``HEADER_FIELDS``): format tag and version, the verb's name, joint names, fitting mode,
kernel, smoothing, alignment, robot name, centroid chain, segmentation settings and fit report.

:func:`read_verb_file` checks everything a reader relies on before anything is built from it: the
archive (truncated, corrupted, not a zip, pickled or oversized members), the header's fields and types,
and every array's dtype, finiteness and shape against the others. Every failure is a
:class:`VerbFileError` naming the file and what is wrong.
"""

from __future__ import annotations

import json
import math
import os
import zipfile
import zlib
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from kinesynth.errors import InvalidInputError, KinesynthError
from kinesynth.io import atomic_write
from kinesynth.trajectory import FloatArray, PathLike
from kinesynth.validation import check_names, describe

__all__ = [
    "ARRAYS",
    "FILE_FORMAT",
    "FILE_VERSION",
    "HEADER_FIELDS",
    "VerbFileError",
    "read_verb_file",
    "write_verb_file",
]

FILE_FORMAT = "kinesynth.verb"
FILE_VERSION = 1
ARRAYS = ("meta", "grid", "center", "scale", "points", "widths", "coefficients", "aligned", "adverbs")
HEADER_FIELDS = (
    "format",
    "version",
    "name",
    "joint_names",
    "mode",
    "kernel",
    "smoothing",
    "robot",
    "chain",
    "segmentation",
    "report",
)
#: largest uncompressed size a verb file may declare (bytes): a verb of 1000 examples x 10^5 points x
#: 30 joints stays under it; larger declarations are refused before anything is allocated
MAX_UNCOMPRESSED_BYTES = 4 * 1024**3
_ZIP_MAGIC = (b"PK\x03\x04", b"PK\x05\x06")
#: The zip compression methods zipfile reads.
ZIP_METHODS = frozenset({zipfile.ZIP_STORED, zipfile.ZIP_DEFLATED, zipfile.ZIP_BZIP2, zipfile.ZIP_LZMA})


class VerbFileError(KinesynthError):
    """A verb file could not be read or written."""


def check_path(path: object) -> Path:
    """``path`` as a ``Path`` (a ``str`` or ``os.PathLike``, not empty)."""
    if isinstance(path, bytes) or not isinstance(path, str | os.PathLike) or not str(path):
        raise InvalidInputError(f"path must be a file path (str or os.PathLike), got {describe(path)}")
    return Path(path)


def write_verb_file(path: PathLike, header: dict[str, Any], arrays: dict[str, np.ndarray]) -> None:
    """Write ``header`` (JSON-serialisable) and ``arrays`` to one NPZ file, atomically."""
    content = {"meta": np.array(json.dumps(header)), **arrays}
    atomic_write(check_path(path), lambda fh: np.savez(fh, **content))


def read_verb_file(path: PathLike) -> tuple[dict[str, Any], dict[str, np.ndarray]]:
    """The header and arrays of a verb file, checked (see the module notes); ``VerbFileError`` otherwise."""
    file = check_path(path)
    if not file.is_file():
        raise VerbFileError(f"{file}: no such file")
    arrays = _read_archive(file)
    missing = [key for key in ARRAYS if key not in arrays]
    if missing:
        raise VerbFileError(
            f"{file}: not a verb file: missing array(s) {missing} (a verb file has {list(ARRAYS)})"
        )
    header = _read_header(file, arrays.pop("meta"))
    try:
        _check_arrays(header, arrays)
    except InvalidInputError as err:
        raise VerbFileError(f"{file}: invalid verb file: {err}") from None
    return header, arrays


# ----------------------------------------------------------------------------------------------------
# Archive
# ----------------------------------------------------------------------------------------------------
def _read_archive(file: Path) -> dict[str, np.ndarray]:
    with file.open("rb") as fh:
        magic = fh.read(4)
    if magic not in _ZIP_MAGIC:
        raise VerbFileError(
            f"{file}: not a verb file: a verb file is an NPZ (zip) archive, this file starts with {magic!r}"
        )
    # what zipfile raises on a damaged archive (RuntimeError: an encrypted member)
    damaged = (zipfile.BadZipFile, zlib.error, EOFError, OSError, KeyError, RuntimeError)
    try:
        with zipfile.ZipFile(file) as archive:
            check_compression(file, archive)
            declared = sum(info.file_size for info in archive.infolist())
            if declared > MAX_UNCOMPRESSED_BYTES:
                raise VerbFileError(
                    f"{file}: declares {declared:,} bytes of arrays, more than the {MAX_UNCOMPRESSED_BYTES:,} "
                    "a verb file may hold"
                )
            bad = archive.testzip()  # reads every member and checks its CRC-32
            if bad is not None:
                raise VerbFileError(f"{file}: damaged archive: member {bad!r} fails its CRC-32 check")
        with np.load(file, allow_pickle=False) as data:
            return {key: data[key] for key in data.files}
    except damaged as err:
        raise VerbFileError(f"{file}: not a verb file: damaged or truncated NPZ archive ({err})") from None
    except ValueError as err:  # object (pickled) arrays, or a member that is not a .npy array
        raise VerbFileError(
            f"{file}: not a verb file: a member is not a plain numeric array ({err})"
        ) from None


def check_compression(file: Path, archive: zipfile.ZipFile) -> None:
    """Every member is stored or compressed with a method zipfile reads (checked before reading)."""
    for info in archive.infolist():
        if info.compress_type not in ZIP_METHODS:
            raise VerbFileError(
                f"{file}: not a verb file: member {info.filename!r} uses zip compression method "
                f"{info.compress_type}; readable methods are {sorted(ZIP_METHODS)} (stored, deflated, bzip2, lzma)"
            )


# ----------------------------------------------------------------------------------------------------
# Header
# ----------------------------------------------------------------------------------------------------
def _read_header(file: Path, meta: np.ndarray) -> dict[str, Any]:
    if meta.ndim != 0 or meta.dtype.kind != "U":
        raise VerbFileError(
            f"{file}: header 'meta' must be one JSON string, got an array {meta.dtype} {meta.shape}"
        )
    try:
        header = json.loads(str(meta))
    except json.JSONDecodeError as err:
        raise VerbFileError(f"{file}: header is not valid JSON: {err}") from None
    if (
        not isinstance(header, dict)
        or header.get("format") != FILE_FORMAT
        or header.get("version") != FILE_VERSION
    ):
        raise VerbFileError(f"{file}: not a {FILE_FORMAT} version {FILE_VERSION} file")
    missing = [key for key in HEADER_FIELDS if key not in header]
    if missing:
        raise VerbFileError(f"{file}: header lacks field(s) {missing}")
    try:
        _check_header(header)
    except InvalidInputError as err:
        raise VerbFileError(f"{file}: invalid header: {err}") from None
    return header


def _expect(value: object, kind: type | tuple[type, ...], field: str, valid: str) -> None:
    if isinstance(value, bool) and bool not in (kind if isinstance(kind, tuple) else (kind,)):
        raise InvalidInputError(f"{field} must be {valid}, got {value!r}")
    if not isinstance(value, kind):
        raise InvalidInputError(f"{field} must be {valid}, got {type(value).__name__} {value!r}")


def _check_header(header: dict[str, Any]) -> None:
    _expect(header["name"], str, "name", "a string")
    check_names(header["joint_names"], "joint_names", allow_empty=False)
    for field in ("mode", "kernel"):
        _expect(header[field], str, field, "a string")
    _expect(header["smoothing"], (int, float), "smoothing", "a number >= 0")
    if not (math.isfinite(header["smoothing"]) and header["smoothing"] >= 0):
        raise InvalidInputError(f"smoothing must be a finite number >= 0, got {header['smoothing']!r}")
    if header["robot"] is not None:
        _expect(header["robot"], str, "robot", "a robot name or null")
    if header["chain"] is not None:
        check_names(header["chain"], "chain", allow_empty=False)
    _expect(header["segmentation"], dict, "segmentation", "an object")
    _expect(header["report"], dict, "report", "an object")


# ----------------------------------------------------------------------------------------------------
# Arrays
# ----------------------------------------------------------------------------------------------------
def _real(arrays: dict[str, np.ndarray], key: str, ndim: int, integer: bool = False) -> FloatArray:
    values = arrays[key]
    kinds = "iu" if integer else "iuf"
    if values.dtype.kind not in kinds or values.ndim != ndim:
        wanted = "integer" if integer else "real"
        raise InvalidInputError(
            f"array {key!r} must be a {ndim}-D {wanted} array, got {values.dtype} of shape {values.shape}"
        )
    if not np.all(np.isfinite(values)):
        index = tuple(int(i) for i in np.argwhere(~np.isfinite(values))[0])
        raise InvalidInputError(
            f"array {key!r} has {float(values[index])!r} at {list(index)}; every entry must be finite"
        )
    return values


def _shape(key: str, values: np.ndarray, expected: tuple[int, ...]) -> None:
    if values.shape != expected:
        raise InvalidInputError(
            f"array {key!r} has shape {values.shape}, expected {expected} from the others"
        )


def _positive(key: str, values: np.ndarray) -> None:
    if not np.all(values > 0):
        k = int(np.argmin(values))
        raise InvalidInputError(
            f"array {key!r} has {float(values.flat[k])!r} at [{k}]; every entry must be > 0"
        )


def _check_arrays(header: dict[str, Any], arrays: dict[str, np.ndarray]) -> None:
    grid = _real(arrays, "grid", 1, integer=True)
    if grid.size < 2 or grid[0] != 0 or not np.all(np.diff(grid) > 0):
        raise InvalidInputError(
            f"array 'grid' must start at 0 and increase strictly (>= 2 entries), got {grid.tolist()}"
        )
    points = _real(arrays, "points", 2)
    count, dims = points.shape
    if count < 1 or dims < 1:
        raise InvalidInputError(
            f"array 'points' must have at least one row and one column, got shape {points.shape}"
        )
    joints, num_points = len(header["joint_names"]), int(grid[-1]) + 1
    checks: list[tuple[str, int, tuple[int, ...], Callable[[str, np.ndarray], None] | None]] = [
        ("center", 1, (dims,), None),
        ("scale", 1, (dims,), _positive),
        ("widths", 1, (count,), _positive),
        ("coefficients", 2, (1 + dims + count, num_points * joints + grid.size - 1), None),
        ("aligned", 3, (count, num_points, joints), None),
    ]
    for key, ndim, expected, extra in checks:
        values = _real(arrays, key, ndim)
        _shape(key, values, expected)
        if extra is not None:
            extra(key, values)
    adverbs = _real(arrays, "adverbs", 2)
    if adverbs.shape[1] != dims or adverbs.shape[0] < count:
        raise InvalidInputError(
            f"array 'adverbs' has shape {adverbs.shape}; expected (N >= {count}, {dims}) from 'points'"
        )
