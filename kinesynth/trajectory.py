"""Joint trajectories: sampled postures over time, their interpolation and their files.

A :class:`Trajectory` holds ``times`` (T,) in seconds, ``positions`` (T, n) in radians (or metres for
prismatic joints) and ``joint_names`` (n). It is validated on construction and immutable afterwards.
Interpolation is piecewise linear or a SciPy ``CubicSpline`` with not-a-knot end conditions (SciPy's
default, so no end velocity is imposed on recorded data). Files: CSV, JSON and NPZ, chosen by suffix,
written atomically (temporary file in the same directory, then ``os.replace``).

The validation helpers below (``validate_times``, ``validate_joint_names``, ``validate_positions``,
``check_query_times``, ``uniform_times``, ``linear_interpolate``) are shared with
:mod:`kinesynth.synthesis.keyframes`.
"""

from __future__ import annotations

import csv
import io
import json
import math
import os
import re
import zipfile
from collections.abc import Callable, Iterable, Sequence
from pathlib import Path
from typing import BinaryIO

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.interpolate import CubicSpline

from kinesynth.errors import InvalidInputError, TrajectoryFileError
from kinesynth.io import atomic_write
from kinesynth.validation import (
    as_float_array,
    check_choice,
    check_finite,
    check_nonnegative,
    check_positive,
    describe,
)

__all__ = ["INTERPOLATION_KINDS", "Trajectory", "uniform_times"]

FloatArray = NDArray[np.float64]
PathLike = str | os.PathLike[str]

INTERPOLATION_KINDS = ("linear", "cubic")
DERIVATIVE_METHODS = ("auto", "exact", "finite_differences")
#: What ``format="joint_trajectory"`` writes as velocities and accelerations (``derivatives=``).
EXPORT_DERIVATIVES = ("exact", "finite_differences", "none")
MAX_SAMPLES = 10_000_000  # guard against a mistyped rate allocating gigabytes
JSON_FORMAT_TAG = "kinesynth.trajectory"
JSON_VERSION = 1


# ----------------------------------------------------------------------------------------------------
# Validation helpers
# ----------------------------------------------------------------------------------------------------
def _num(value: float) -> str:
    """Format a number for an error message (``repr`` of the Python float)."""
    return repr(float(value))


def _float_array(value: ArrayLike, field: str) -> FloatArray:
    """A float64 copy of ``value``; reject ragged, non-numeric and boolean input."""
    return as_float_array(value, field)


def validate_times(
    values: ArrayLike, *, field: str = "times", item: str = "sample", min_samples: int = 1
) -> FloatArray:
    """Check a 1-D, finite, strictly increasing time array; return a float64 copy."""
    t = _float_array(values, field)
    if t.ndim != 1:
        raise InvalidInputError(f"{field} must be 1-D (one time per {item}), got shape {t.shape}")
    if t.size < min_samples:
        raise InvalidInputError(f"{field} must hold at least {min_samples} {item}s, got {t.size}")
    bad = np.flatnonzero(~np.isfinite(t))
    if bad.size:
        i = int(bad[0])
        raise InvalidInputError(f"{field}[{i}] ({item} {i}) is {_num(t[i])}; times must be finite")
    bad = np.flatnonzero(np.diff(t) <= 0)
    if bad.size:
        i = int(bad[0]) + 1
        raise InvalidInputError(
            f"{field} must be strictly increasing: {field}[{i}]={_num(t[i])} ({item} {i}) is not greater "
            f"than {field}[{i - 1}]={_num(t[i - 1])}"
        )
    return t


def validate_joint_names(names: Iterable[str], *, field: str = "joint_names") -> tuple[str, ...]:
    """Check a non-empty sequence of unique, non-empty strings; return it as a tuple."""
    if isinstance(names, str | bytes) or not isinstance(names, Iterable):
        raise InvalidInputError(f"{field} must be a list of strings, got {type(names).__name__} {names!r}")
    names = list(names)
    if not names:
        raise InvalidInputError(f"{field} must name at least one joint, got an empty list")
    seen: dict[str, int] = {}
    for i, name in enumerate(names):
        if not isinstance(name, str):
            raise InvalidInputError(f"{field}[{i}] must be a string, got {type(name).__name__} {name!r}")
        if not name.strip():
            raise InvalidInputError(f"{field}[{i}] is {name!r}; joint names must be non-empty strings")
        if name in seen:
            raise InvalidInputError(
                f"{field} must be unique: {name!r} appears at {field}[{seen[name]}] and {field}[{i}]"
            )
        seen[name] = i
    return tuple(str(name) for name in names)


def validate_positions(
    values: ArrayLike,
    times: FloatArray,
    names: Sequence[str],
    *,
    field: str = "positions",
    item: str = "sample",
) -> FloatArray:
    """Check a finite (T, n) array matching ``times`` (T,) and ``names`` (n); return a float64 copy."""
    p = _float_array(values, field)
    expected = (times.size, len(names))
    if p.shape != expected:
        raise InvalidInputError(
            f"{field} must have shape {expected} (one row per {item}, one column per joint) to match "
            f"times of shape {times.shape} and {len(names)} joint_names, got shape {p.shape}"
        )
    check_finite(
        p,
        field,
        context=lambda index: f"{item} {index[0]} at t={_num(times[index[0]])}, joint {names[index[1]]!r}",
    )
    return p


def check_kind(kind: str, valid: Sequence[str], field: str = "kind") -> str:
    """Return ``kind`` if it is one of ``valid``, else raise naming the valid ones."""
    return check_choice(kind, field, valid)


def check_query_times(t: ArrayLike, start: float, end: float, field: str = "t") -> FloatArray:
    """Check query times lie in [start, end] (up to rounding); return them as a float64 array."""
    q = _float_array(t, field)
    bad = ~np.isfinite(q)
    if bad.any():
        raise InvalidInputError(f"{field} must be finite, got {_num(q[bad].flat[0])}")
    tol = 1e-12 * max(1.0, abs(start), abs(end))
    outside = (q < start - tol) | (q > end + tol)
    if outside.any():
        raise InvalidInputError(
            f"{field}={_num(q[outside].flat[0])} is outside the time span [{_num(start)}, {_num(end)}] s "
            f"({int(outside.sum())} of {q.size} query times); query times must lie within it"
        )
    return np.asarray(np.clip(q, start, end))


def check_rate(rate_hz: float) -> float:
    """Return ``rate_hz`` as a float if it is a finite number > 0."""
    return check_positive(rate_hz, "rate_hz", unit="(Hz)")


def uniform_times(start: float, end: float, rate_hz: float) -> FloatArray:
    """Times ``start + k / rate_hz`` up to ``end``, with the last sample exactly at ``end``.

    If the span is not a whole number of periods the last interval is shorter than ``1 / rate_hz``; a
    remainder below 1e-6 of a period is absorbed into the last sample instead of adding a sliver.
    """
    rate = check_rate(rate_hz)
    periods = (end - start) * rate
    count = math.floor(periods + 1e-6) + 1
    if count > MAX_SAMPLES:
        raise InvalidInputError(
            f"rate_hz={rate!r} over {_num(end - start)} s gives {count} samples, more than the "
            f"{MAX_SAMPLES} allowed; use a lower rate"
        )
    grid = start + np.arange(count) / rate
    if count > 1 and abs(end - grid[-1]) <= 1e-6 / rate:
        grid[-1] = end
    else:
        grid = np.append(grid, end)
    return grid


def segment_index(times: FloatArray, q: FloatArray) -> tuple[NDArray[np.intp], FloatArray]:
    """Segment ``i`` with ``times[i] <= q <= times[i + 1]`` and the phase ``tau`` in [0, 1]."""
    idx = np.clip(np.searchsorted(times, q, side="right") - 1, 0, times.size - 2)
    tau = (q - times[idx]) / (times[idx + 1] - times[idx])
    return idx, np.asarray(tau)


def linear_interpolate(times: FloatArray, values: FloatArray, q: FloatArray) -> FloatArray:
    """Piecewise-linear interpolation of rows of ``values``; exact at the knots."""
    idx, tau = segment_index(times, q)
    w = tau[..., None]
    return (1.0 - w) * values[idx] + w * values[idx + 1]


# ----------------------------------------------------------------------------------------------------
# Trajectory
# ----------------------------------------------------------------------------------------------------
class JointTimeline:
    """What a trajectory and a keyframe motion share: strictly increasing times (s) over named joints,
    and the counts and spans that follow from them (``_times`` and ``_names`` are set by the class)."""

    __slots__ = ()
    _times: FloatArray
    _names: tuple[str, ...]

    @property
    def times(self) -> FloatArray:
        """The times in seconds, read-only: a trajectory's samples (T,), a motion's keyframes (K,)."""
        return self._times

    @property
    def joint_names(self) -> list[str]:
        """Joint names (n), a fresh list."""
        return list(self._names)

    @property
    def n_joints(self) -> int:
        return len(self._names)

    @property
    def start_time(self) -> float:
        return float(self._times[0])

    @property
    def end_time(self) -> float:
        return float(self._times[-1])

    @property
    def duration(self) -> float:
        return self.end_time - self.start_time


class Trajectory(JointTimeline):
    """Joint positions sampled at strictly increasing times; immutable (arrays are read-only).

    A timed trajectory (``time_parameterize``) also carries its timing law's exact ``velocities`` and
    ``accelerations`` (T, n), given together or not at all; :attr:`has_derivatives` says which.
    """

    __slots__ = ("_accelerations", "_names", "_positions", "_spline", "_times", "_velocities")

    def __init__(
        self,
        times: ArrayLike,
        positions: ArrayLike,
        joint_names: Sequence[str],
        velocities: ArrayLike | None = None,
        accelerations: ArrayLike | None = None,
    ) -> None:
        t = validate_times(times)
        names = validate_joint_names(joint_names)
        p = validate_positions(positions, t, names)
        if (velocities is None) != (accelerations is None):
            raise InvalidInputError(
                "velocities and accelerations must be given together (a timing law's derivatives) or not at "
                f"all; got velocities={describe(velocities, 30)} and accelerations={describe(accelerations, 30)}"
            )
        v = a = None
        if velocities is not None and accelerations is not None:
            v = validate_positions(velocities, t, names, field="velocities")
            a = validate_positions(accelerations, t, names, field="accelerations")
        for array in (t, p, v, a):
            if array is not None:
                array.setflags(write=False)
        self._times = t
        self._positions = p
        self._names = names
        self._velocities = v
        self._accelerations = a
        self._spline: CubicSpline | None = None

    # --- properties ---------------------------------------------------------------------------------
    @property
    def positions(self) -> FloatArray:
        """Joint positions (T, n), read-only."""
        return self._positions

    @property
    def n_samples(self) -> int:
        return int(self._times.size)

    def __repr__(self) -> str:
        shown = ", ".join(map(repr, self._names[:3])) + (", ..." if self.n_joints > 3 else "")
        return (
            f"Trajectory(n_samples={self.n_samples}, n_joints={self.n_joints}, "
            f"t=[{self.start_time:g}, {self.end_time:g}] s, joints=[{shown}])"
        )

    # --- interpolation ------------------------------------------------------------------------------
    def _require_two(self, what: str) -> None:
        if self.n_samples < 2:
            raise InvalidInputError(
                f"{what} needs a trajectory with at least 2 samples; this one has 1 (t={self.start_time!r})"
            )

    def _cubic(self) -> CubicSpline:
        if self._spline is None:
            self._spline = CubicSpline(self._times, self._positions, axis=0, bc_type="not-a-knot")
        return self._spline

    def at(self, t: ArrayLike, kind: str = "linear") -> FloatArray:
        """Positions at time(s) ``t``: shape (n,) for a scalar, ``t.shape + (n,)`` otherwise."""
        check_kind(kind, INTERPOLATION_KINDS)
        self._require_two("interpolation")
        q = check_query_times(t, self.start_time, self.end_time)
        if kind == "linear":
            return linear_interpolate(self._times, self._positions, q)
        return np.asarray(self._cubic()(q), dtype=np.float64)

    def resample(self, times: ArrayLike, kind: str = "linear") -> Trajectory:
        """A new trajectory at ``times`` (strictly increasing, within [start_time, end_time]).

        Positions only: interpolated samples are not on the timing law, so exact derivatives are dropped."""
        new_times = validate_times(times)
        return Trajectory(new_times, self.at(new_times, kind), self._names)

    def sample(self, rate_hz: float, kind: str = "linear") -> Trajectory:
        """Resample on a uniform grid at ``rate_hz`` from start to end, the end time included."""
        check_kind(kind, INTERPOLATION_KINDS)
        self._require_two("sample")
        return self.resample(uniform_times(self.start_time, self.end_time, rate_hz), kind)

    # --- derivatives --------------------------------------------------------------------------------
    @property
    def has_derivatives(self) -> bool:
        """True if the trajectory carries its timing law's exact velocities and accelerations."""
        return self._velocities is not None

    def velocities(self, method: str = "auto") -> FloatArray:
        """Velocities (T, n). ``method``: ``"exact"`` (the carried derivatives of the timing law; an error
        if there are none), ``"finite_differences"`` (``np.gradient`` over the non-uniform times) or
        ``"auto"`` (exact when carried, else finite differences)."""
        if self._use_exact(method):
            return self._velocities  # type: ignore[return-value]
        if self.n_samples < 2:
            return np.zeros_like(self._positions)
        return np.gradient(self._positions, self._times, axis=0)

    def accelerations(self, method: str = "auto") -> FloatArray:
        """Accelerations (T, n); ``method`` as for :meth:`velocities` (finite differences: ``np.gradient``
        applied to the finite-difference velocities)."""
        if self._use_exact(method):
            return self._accelerations  # type: ignore[return-value]
        if self.n_samples < 2:
            return np.zeros_like(self._positions)
        return np.gradient(self.velocities("finite_differences"), self._times, axis=0)

    def _use_exact(self, method: str) -> bool:
        check_choice(method, "method", DERIVATIVE_METHODS)
        if method == "exact" and not self.has_derivatives:
            raise InvalidInputError(
                "method='exact' needs a trajectory that carries its timing law's derivatives (the output of "
                "time_parameterize); this one has none: use method='finite_differences'"
            )
        return method != "finite_differences" and self.has_derivatives

    # --- comparison ---------------------------------------------------------------------------------
    def select(self, joint_names: Sequence[str]) -> Trajectory:
        """The sub-trajectory of ``joint_names``, columns in the given order."""
        names = validate_joint_names(joint_names)
        unknown = [name for name in names if name not in self._names]
        if unknown:
            raise InvalidInputError(f"unknown joint name(s) {unknown}; available: {list(self._names)}")
        columns = [self._names.index(name) for name in names]
        if self._velocities is None or self._accelerations is None:
            return Trajectory(self._times, self._positions[:, columns], names)
        return Trajectory(
            self._times,
            self._positions[:, columns],
            names,
            self._velocities[:, columns],
            self._accelerations[:, columns],
        )

    def _matching(self, other: Trajectory) -> Trajectory:
        """``other`` with its columns in self's joint order; raise if the name sets differ."""
        if not isinstance(other, Trajectory):
            raise InvalidInputError(f"other must be a Trajectory, got {type(other).__name__}")
        if set(other._names) != set(self._names):
            only_self = [n for n in self._names if n not in other._names]
            only_other = [n for n in other._names if n not in self._names]
            raise InvalidInputError(
                f"joint names differ: only in self {only_self}, only in other {only_other}; "
                "both trajectories must have the same joints"
            )
        return other if other._names == self._names else other.select(self._names)

    def rms(self, other: Trajectory) -> FloatArray:
        """Per-joint RMS difference (n,) from ``other``, on self's times within the common time span.

        ``other`` is interpolated linearly onto self's times unless both time grids are identical.
        """
        other = self._matching(other)
        if np.array_equal(self._times, other._times):
            return np.sqrt(np.mean((self._positions - other._positions) ** 2, axis=0))
        lo, hi = max(self.start_time, other.start_time), min(self.end_time, other.end_time)
        mask = (self._times >= lo) & (self._times <= hi)
        if not mask.any():
            raise InvalidInputError(
                f"time spans do not overlap: self [{self.start_time!r}, {self.end_time!r}] s, other "
                f"[{other.start_time!r}, {other.end_time!r}] s; rms needs at least one common sample time"
            )
        diff = self._positions[mask] - other.at(self._times[mask])
        return np.sqrt(np.mean(diff**2, axis=0))

    def allclose(self, other: Trajectory, atol: float = 1e-12) -> bool:
        """True if joint names match in order and times and positions agree within ``atol``."""
        return (
            isinstance(other, Trajectory)
            and other._names == self._names
            and other._times.shape == self._times.shape
            and bool(np.allclose(other._times, self._times, rtol=0.0, atol=atol))
            and bool(np.allclose(other._positions, self._positions, rtol=0.0, atol=atol))
        )

    # --- files --------------------------------------------------------------------------------------
    def save(
        self,
        path: PathLike,
        format: str | None = None,
        *,
        derivatives: str | None = None,
        stamp: float | None = None,
    ) -> None:
        """Write to ``path`` atomically; ``format`` defaults to the suffix (.csv, .json, .npz).

        What each format stores: CSV the times and positions only; JSON and NPZ also the exact
        velocities and accelerations when the trajectory carries them (fields/arrays ``velocities`` and
        ``accelerations``, absent otherwise). ``format="joint_trajectory"`` (ROS 2 JSON) only:
        ``derivatives`` chooses the points' velocities and accelerations: ``"exact"`` (the default for a
        timed trajectory; an error for one without derivatives), ``"finite_differences"`` (by request:
        ``np.gradient`` of the samples) or ``"none"`` (empty lists); ``stamp`` (s, >= 0) is the
        ``header.stamp``, zero ("start now") unless given. ``time_from_start`` counts from the first sample.
        """
        fmt = _resolve_format(path, format, _WRITERS)
        if fmt != "joint_trajectory" and (derivatives is not None or stamp is not None):
            raise InvalidInputError(
                f"derivatives= and stamp= apply to format 'joint_trajectory' only, not {fmt!r}"
            )
        if fmt == "joint_trajectory":
            choice = check_choice(
                "exact" if derivatives is None else derivatives, "derivatives", EXPORT_DERIVATIVES
            )
            if choice == "exact" and not self.has_derivatives:
                raise InvalidInputError(
                    "this trajectory has no timing-law velocities and accelerations (it is untimed, or was "
                    "resampled); time it with time_parameterize, or pass derivatives='finite_differences' "
                    "(estimates from the samples) or derivatives='none' (positions only)"
                )
            start = 0 if stamp is None else round(check_nonnegative(stamp, "stamp", unit="s") * 1e9)
            ros_start = _ros_time(start, "stamp")
            atomic_write(Path(path), lambda fh: _write_joint_trajectory(self, fh, choice, ros_start))
            return
        writer = _WRITERS[fmt]
        atomic_write(Path(path), lambda fh: writer(self, fh))

    @classmethod
    def load(cls, path: PathLike, format: str | None = None) -> Trajectory:
        """Read a trajectory written by :meth:`save`; errors raise ``TrajectoryFileError`` naming the file."""
        reader = _READERS[_resolve_format(path, format, _READERS)]
        file = Path(path)
        if not file.exists():
            raise TrajectoryFileError(f"{file}: no such file")
        if file.is_dir():
            raise TrajectoryFileError(f"{file}: is a directory, expected a trajectory file")
        try:
            return cls(*reader(file))
        except InvalidInputError as err:
            raise TrajectoryFileError(f"{file}: invalid trajectory: {err}") from err
        except UnicodeDecodeError as err:
            raise TrajectoryFileError(f"{file}: not UTF-8 text (byte {err.start}): {err.reason}") from err
        except OSError as err:
            raise TrajectoryFileError(f"{file}: cannot read: {err.strerror or err}") from err


# ----------------------------------------------------------------------------------------------------
# File formats. A writer gets the trajectory and a binary file; a reader gets the path and returns
# (times, positions, joint_names, velocities, accelerations). To add ROS 2 JSON, register format "joint_trajectory" in both
# tables; it has no suffix of its own (.json is ours), so it is chosen only by ``format=``.
# ----------------------------------------------------------------------------------------------------
Writer = Callable[[Trajectory, BinaryIO], None]
#: A reader's result: times, positions, joint names, then velocities and accelerations (or None, None).
Contents = tuple[ArrayLike, ArrayLike, list[str], ArrayLike | None, ArrayLike | None]
Reader = Callable[[Path], Contents]


def _file_error(path: Path, message: str) -> TrajectoryFileError:
    return TrajectoryFileError(f"{path}: {message}")


def _write_csv(traj: Trajectory, fh: BinaryIO) -> None:
    """Header ``time,<joint names...>``, then one row per sample, values as ``%.17g`` (exact)."""
    text = io.TextIOWrapper(fh, encoding="utf-8", newline="")
    writer = csv.writer(text, lineterminator="\n")
    writer.writerow(["time", *traj.joint_names])
    for row in np.column_stack([traj.times, traj.positions]):
        writer.writerow([f"{value:.17g}" for value in row])
    text.flush()
    text.detach()


#: A CSV cell as ``save`` writes it (``%.17g``): no digit separators, no hexadecimal, no spaces inside.
_CSV_NUMBER = re.compile(
    r"\s*[+-]?(?:(?:\d+\.?\d*|\.\d+)(?:[eE][+-]?\d+)?|nan|inf|infinity)\s*", re.IGNORECASE | re.ASCII
)


def _csv_header(path: Path, header: list[str] | None) -> list[str]:
    if header is None:
        raise _file_error(path, "empty file; expected a header row 'time,<joint names...>'")
    if not header or header[0].strip() != "time":
        first = header[0] if header else ""
        raise _file_error(path, f"line 1: first header column must be 'time', got {first!r}")
    names = list(header[1:])  # as written: a name's own spaces are part of it
    if not names:
        raise _file_error(path, "line 1: header has no joint columns; expected 'time,<joint names...>'")
    try:
        validate_joint_names(names, field="header joint names")
    except InvalidInputError as err:
        raise _file_error(path, f"line 1: {err}") from None
    return names


def _csv_row(path: Path, line: int, row: list[str], columns: list[str]) -> list[float]:
    if len(row) != len(columns):
        raise _file_error(
            path, f"line {line}: expected {len(columns)} columns (time + joints), found {len(row)}"
        )
    values = []
    for col, (cell, name) in enumerate(zip(row, columns, strict=True), start=1):
        if not _CSV_NUMBER.fullmatch(cell):
            raise _file_error(
                path,
                f"line {line}, column {col} ({name!r}): {cell!r} is not a number (decimal digits with an "
                "optional sign, point and exponent, as written by save)",
            )
        value = float(cell)
        if not math.isfinite(value):
            raise _file_error(path, f"line {line}, column {col} ({name!r}): {cell!r} is not finite")
        values.append(value)
    return values


def _read_csv(path: Path) -> Contents:
    _check_complete(path)
    with open(path, encoding="utf-8-sig", newline="") as fh:
        reader = csv.reader(fh, strict=True)
        try:
            names = _csv_header(path, next(reader, None))
            columns = ["time", *names]
            rows = [
                _csv_row(path, reader.line_num, row, columns)
                for row in reader
                if row and not (len(row) == 1 and not row[0].strip())
            ]
        except csv.Error as err:
            raise _file_error(path, f"line {reader.line_num}: malformed CSV: {err}") from None
    if not rows:
        raise _file_error(path, "no data rows after the header")
    data = np.array(rows, dtype=np.float64)
    return data[:, 0], data[:, 1:], names, None, None


def _check_complete(path: Path) -> None:
    """Refuse a CSV file whose last row is not ended by a line break: ``save`` ends every row with one,
    so a file without it was cut short (its last number may be truncated, unnoticeably)."""
    with open(path, "rb") as fh:
        size = fh.seek(0, os.SEEK_END)
        if size == 0:
            return
        fh.seek(size - 1)
        last = fh.read(1)
    if last not in (b"\n", b"\r"):
        raise _file_error(
            path,
            "the last row does not end with a line break: the file looks truncated (save ends every row "
            "with one); re-export it, or end the last row with a line break if it is complete",
        )


def _write_json(traj: Trajectory, fh: BinaryIO) -> None:
    """Fields ``joint_names``, ``times``, ``positions``, and ``velocities``/``accelerations`` (rows like
    ``positions``) when the trajectory carries its timing law's derivatives."""
    doc: dict[str, object] = {
        "joint_names": traj.joint_names,
        "times": traj.times.tolist(),
        "positions": traj.positions.tolist(),
        "format": JSON_FORMAT_TAG,
        "version": JSON_VERSION,
    }
    if traj.has_derivatives:
        doc["velocities"] = traj.velocities("exact").tolist()
        doc["accelerations"] = traj.accelerations("exact").tolist()
    fh.write((json.dumps(doc, allow_nan=False) + "\n").encode("utf-8"))


def _is_number(value: object) -> bool:
    return isinstance(value, int | float) and not isinstance(value, bool)


def _json_vector(path: Path, field: str, values: object) -> list[float]:
    if not isinstance(values, list):
        raise _file_error(path, f"field {field!r} must be a list of numbers, got {type(values).__name__}")
    for i, value in enumerate(values):
        if not _is_number(value):
            raise _file_error(path, f"field '{field}[{i}]' must be a number, got {value!r}")
    return values


def _json_matrix(path: Path, values: object, width: int, field: str = "positions") -> list[list[float]]:
    if not isinstance(values, list):
        raise _file_error(path, f"field {field!r} must be a list of rows, got {type(values).__name__}")
    for i, row in enumerate(values):
        _json_vector(path, f"{field}[{i}]", row)
        if len(row) != width:
            raise _file_error(path, f"field '{field}[{i}]' has {len(row)} values, expected {width}")
    return values


def _json_derivatives(path: Path, doc: dict, width: int) -> tuple[list | None, list | None]:
    """The optional ``velocities`` and ``accelerations`` fields (both or neither)."""
    present = [key for key in ("velocities", "accelerations") if key in doc]
    if not present:
        return None, None
    if len(present) == 1:
        raise _file_error(
            path, f"field {present[0]!r} needs its companion: velocities and accelerations go together"
        )
    return (
        _json_matrix(path, doc["velocities"], width, "velocities"),
        _json_matrix(path, doc["accelerations"], width, "accelerations"),
    )


def _json_object(path: Path, what: str) -> dict:
    """The JSON object in ``path``; errors name the line and column, or what the top level should be."""
    with open(path, encoding="utf-8") as fh:
        try:
            doc = json.load(fh)
        except json.JSONDecodeError as err:
            raise _file_error(
                path, f"line {err.lineno}, column {err.colno}: invalid JSON: {err.msg}"
            ) from None
    if not isinstance(doc, dict):
        raise _file_error(path, f"top level must be {what}, got {type(doc).__name__}")
    return doc


def _read_json(path: Path) -> Contents:
    doc = _json_object(path, "a JSON object")
    if doc.get("format") != JSON_FORMAT_TAG:
        raise _file_error(path, f"field 'format' must be {JSON_FORMAT_TAG!r}, got {doc.get('format')!r}")
    if doc.get("version") != JSON_VERSION or isinstance(doc.get("version"), bool):
        raise _file_error(path, f"field 'version' must be {JSON_VERSION}, got {doc.get('version')!r}")
    missing = [key for key in ("joint_names", "times", "positions") if key not in doc]
    if missing:
        raise _file_error(path, f"missing field(s) {missing}")
    names = doc["joint_names"]
    if not isinstance(names, list):
        raise _file_error(path, f"field 'joint_names' must be a list of strings, got {type(names).__name__}")
    times = _json_vector(path, "times", doc["times"])
    positions = _json_matrix(path, doc["positions"], len(names))
    return (times, positions, names, *_json_derivatives(path, doc, len(names)))


def _write_npz(traj: Trajectory, fh: BinaryIO) -> None:
    """Arrays ``times``, ``positions``, ``joint_names``, and ``velocities``/``accelerations`` when carried."""
    names = np.array(traj.joint_names, dtype=np.str_)
    extra = {}
    if traj.has_derivatives:
        extra = {"velocities": traj.velocities("exact"), "accelerations": traj.accelerations("exact")}
    np.savez(fh, times=traj.times, positions=traj.positions, joint_names=names, **extra)


def _read_npz(path: Path) -> Contents:
    keys = ("times", "positions", "joint_names")
    try:
        data = np.load(path, allow_pickle=False)
    except (ValueError, EOFError, zipfile.BadZipFile) as err:
        raise _file_error(path, f"not a valid NPZ archive: {err}") from None
    if not isinstance(data, np.lib.npyio.NpzFile):
        raise _file_error(path, f"holds a single array, expected an NPZ archive with arrays {list(keys)}")
    with data:
        missing = [key for key in keys if key not in data.files]
        if missing:
            raise _file_error(path, f"missing array(s) {missing}; found {data.files}")
        optional = [key for key in ("velocities", "accelerations") if key in data.files]
        if len(optional) == 1:
            raise _file_error(
                path, f"array {optional[0]!r} needs its companion: velocities and accelerations go together"
            )
        try:
            arrays = {key: data[key] for key in (*keys, *optional)}
        except (ValueError, OSError, EOFError, zipfile.BadZipFile) as err:
            raise _file_error(path, f"cannot read array: {err}") from None
    names = arrays["joint_names"]
    if names.dtype.kind != "U" or names.ndim != 1:
        raise _file_error(
            path, f"array 'joint_names' must be 1-D unicode strings, got {names.dtype} {names.shape}"
        )
    return (
        arrays["times"],
        arrays["positions"],
        names.tolist(),
        arrays.get("velocities"),
        arrays.get("accelerations"),
    )


# --- format "joint_trajectory": a ROS 2 trajectory_msgs/JointTrajectory message as JSON ---------------
# {"header": {"stamp": {"sec", "nanosec"}, "frame_id": ""}, "joint_names": [...], "points": [{"positions",
# "velocities", "accelerations", "effort": [], "time_from_start": {"sec", "nanosec"}}, ...]}. The stamp is
# zero ("start now", as ROS 2 controllers read it) unless ``save(stamp=...)`` gives one; time_from_start
# counts from the first sample; both as whole nanoseconds (ROS 2 builtin_interfaces: int32 sec, uint32
# nanosec in [0, 1e9)). Velocities and accelerations are the timing law's exact ones (a timed trajectory:
# zero at a rest-to-rest start and end, as controllers that refuse a non-zero final velocity require), or
# by request finite differences of the samples, or empty. Reading gives back the positions exactly (JSON
# floats are written as their shortest repr), the times (stamp + time_from_start) to 1 ns and, when
# every point has them, the velocities and accelerations. Only ``format="joint_trajectory"`` selects it.
_NS_PER_S = 1_000_000_000
_INT32_MAX = 2**31 - 1


def _ros_time(nanoseconds: int, field: str) -> dict[str, int]:
    sec, nanosec = divmod(nanoseconds, _NS_PER_S)
    if not -_INT32_MAX - 1 <= sec <= _INT32_MAX:
        raise InvalidInputError(f"{field} of {nanoseconds / 1e9!r} s does not fit a ROS 2 int32 sec field")
    return {"sec": sec, "nanosec": nanosec}


def _write_joint_trajectory(traj: Trajectory, fh: BinaryIO, derivatives: str, stamp: dict[str, int]) -> None:
    stamps = [round(float(t) * 1e9) for t in traj.times]  # absolute whole nanoseconds, then offsets
    start_ns = stamps[0]
    offsets = [stamp - start_ns for stamp in stamps]
    for i in range(1, len(offsets)):
        if offsets[i] <= offsets[i - 1]:
            raise InvalidInputError(
                f"times[{i - 1}]={traj.times[i - 1]!r} and times[{i}]={traj.times[i]!r} are less than 1 ns apart; "
                "format 'joint_trajectory' stores times as whole nanoseconds"
            )
    if derivatives == "none":
        velocities = accelerations = np.zeros((traj.n_samples, 0))
    else:
        method = "exact" if derivatives == "exact" else "finite_differences"
        velocities, accelerations = traj.velocities(method), traj.accelerations(method)
    points = [
        {
            "positions": traj.positions[i].tolist(),
            "velocities": velocities[i].tolist(),
            "accelerations": accelerations[i].tolist(),
            "effort": [],
            "time_from_start": _ros_time(offset, f"time_from_start of sample {i}"),
        }
        for i, offset in enumerate(offsets)
    ]
    doc = {
        "header": {"stamp": stamp, "frame_id": ""},
        "joint_names": traj.joint_names,
        "points": points,
    }
    fh.write((json.dumps(doc, allow_nan=False) + "\n").encode("utf-8"))


def _ros_nanoseconds(path: Path, field: str, value: object) -> int:
    if not isinstance(value, dict):
        raise _file_error(
            path, f"field {field!r} must be an object {{'sec': int, 'nanosec': int}}, got {value!r}"
        )
    sec, nanosec = value.get("sec"), value.get("nanosec")
    if not isinstance(sec, int) or isinstance(sec, bool) or not -_INT32_MAX - 1 <= sec <= _INT32_MAX:
        raise _file_error(path, f"field '{field}.sec' must be an int32, got {sec!r}")
    if not isinstance(nanosec, int) or isinstance(nanosec, bool) or not 0 <= nanosec < _NS_PER_S:
        raise _file_error(
            path, f"field '{field}.nanosec' must be an integer in [0, 999999999], got {nanosec!r}"
        )
    return sec * _NS_PER_S + nanosec


def _read_joint_trajectory(path: Path) -> Contents:
    doc = _json_object(path, "a JSON object (a JointTrajectory)")
    missing = [key for key in ("joint_names", "points") if key not in doc]
    if missing:
        raise _file_error(path, f"missing field(s) {missing} of a JointTrajectory message")
    names, points = doc["joint_names"], doc["points"]
    if not isinstance(names, list):
        raise _file_error(path, f"field 'joint_names' must be a list of strings, got {type(names).__name__}")
    if not isinstance(points, list) or not points:
        raise _file_error(path, "field 'points' must be a non-empty list of JointTrajectoryPoint objects")
    header = doc.get("header", {})
    if not isinstance(header, dict):
        raise _file_error(path, f"field 'header' must be an object, got {type(header).__name__}")
    start_ns = _ros_nanoseconds(path, "header.stamp", header["stamp"]) if "stamp" in header else 0
    offsets, positions = [], []
    derivatives: dict[str, list[list[float]]] = {"velocities": [], "accelerations": []}
    for i, point in enumerate(points):
        if not isinstance(point, dict):
            raise _file_error(path, f"field 'points[{i}]' must be an object, got {type(point).__name__}")
        if "positions" not in point or "time_from_start" not in point:
            raise _file_error(path, f"field 'points[{i}]' needs 'positions' and 'time_from_start'")
        row = _json_vector(path, f"points[{i}].positions", point["positions"])
        if len(row) != len(names):
            raise _file_error(
                path, f"field 'points[{i}].positions' has {len(row)} values, expected {len(names)}"
            )
        for key in ("velocities", "accelerations", "effort"):
            values = _json_vector(path, f"points[{i}].{key}", point.get(key, []))
            if len(values) not in (0, len(names)):
                raise _file_error(
                    path, f"field 'points[{i}].{key}' has {len(values)} values, expected 0 or {len(names)}"
                )
            if key in derivatives and values:
                derivatives[key].append(values)
        offsets.append(_ros_nanoseconds(path, f"points[{i}].time_from_start", point["time_from_start"]))
        positions.append(row)
    times = [(start_ns + offset) / 1e9 for offset in offsets]
    if all(len(rows) == len(points) for rows in derivatives.values()):
        return times, positions, names, derivatives["velocities"], derivatives["accelerations"]
    return times, positions, names, None, None


_WRITERS: dict[str, Writer] = {
    "csv": _write_csv,
    "json": _write_json,
    "npz": _write_npz,
    "joint_trajectory": _write_joint_trajectory,
}
_READERS: dict[str, Reader] = {
    "csv": _read_csv,
    "json": _read_json,
    "npz": _read_npz,
    "joint_trajectory": _read_joint_trajectory,
}
_SUFFIXES: dict[str, str] = {".csv": "csv", ".json": "json", ".npz": "npz"}


def _resolve_format(path: PathLike, format: str | None, table: dict[str, object]) -> str:
    """The format name from ``format`` or else from the suffix of ``path``."""
    if not isinstance(path, str | os.PathLike) or not str(path):
        raise InvalidInputError(
            f"path must be a non-empty file path (str or os.PathLike), got {describe(path)}"
        )
    valid = ", ".join(map(repr, table))
    if format is None:
        suffix = Path(path).suffix.lower()
        if _SUFFIXES.get(suffix) not in table:
            suffixes = ", ".join(s for s, f in _SUFFIXES.items() if f in table)
            raise InvalidInputError(
                f"cannot tell the trajectory format of {str(path)!r} from its suffix {suffix!r}; "
                f"valid suffixes: {suffixes} (or pass format= one of {valid})"
            )
        return _SUFFIXES[suffix]
    if isinstance(format, str) and format.lower() in table:
        return format.lower()
    raise InvalidInputError(f"unsupported trajectory format {format!r}; valid formats: {valid}")
