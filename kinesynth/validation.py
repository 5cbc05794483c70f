"""Argument checks that every public function of kinesynth uses at its edge.

In the manner of scikit-learn's ``utils.validation``: one checker per kind of argument. Each returns the
value in its canonical form (a float64 array, a Python float or int, a tuple of names) or raises
:class:`~kinesynth.errors.InvalidInputError` with a message that names the argument, shows the value
received and says what would be valid. Nothing here allocates in proportion to a size it has not yet
checked against its cap.
"""

from __future__ import annotations

import math
import numbers
from collections.abc import Callable, Iterable, Sequence
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from kinesynth.errors import InvalidInputError

FloatArray = NDArray[np.float64]

#: How far a quaternion's norm may be from 1 before it is refused (it is then renormalised exactly).
QUATERNION_NORM_TOLERANCE = 1e-6
#: Vectors up to this size are checked element by element in Python (faster than a NumPy call).
SMALL = 64


def describe(value: object, limit: int = 60) -> str:
    """A short ``repr`` of ``value`` for an error message."""
    text = repr(value)
    return text if len(text) <= limit else text[: limit - 3] + "..."


def format_number(value: float) -> str:
    """A number as it appears in error messages (``repr`` of the Python float)."""
    return repr(float(value))


def as_float_array(value: ArrayLike, name: str) -> FloatArray:
    """A float64 copy of ``value``; refuses ragged, non-numeric, boolean and object input."""
    if value is None or isinstance(value, str | bytes):
        raise InvalidInputError(f"{name} must be an array of real numbers, got {describe(value)}")
    try:
        raw = np.asarray(value)
    except (TypeError, ValueError) as err:
        raise InvalidInputError(
            f"{name} cannot be read as a numeric array ({err}); got {describe(value)}"
        ) from None
    if raw.dtype.kind not in "iuf":
        raise InvalidInputError(
            f"{name} must contain real numbers, got an array of dtype {raw.dtype}: {describe(value)}"
        )
    return np.array(raw, dtype=np.float64)


def check_array(
    value: ArrayLike,
    name: str,
    *,
    shape: tuple[int | None, ...] | None = None,
    finite: bool = True,
    labels: Sequence[str] | None = None,
) -> FloatArray:
    """A finite float64 array of the given ``shape`` (``None`` entries are free).

    ``labels`` names the entries of the last axis (joint names, say) in the error for a non-finite value.
    """
    array = as_float_array(value, name)
    check_shape(array, name, shape)
    if finite:
        check_finite(array, name, labels)
    return array


def check_shape(array: FloatArray, name: str, shape: tuple[int | None, ...] | None) -> None:
    """Raise unless ``array`` has ``shape`` (``None`` entries are free)."""
    if shape is not None:
        matches = array.ndim == len(shape) and all(
            want is None or want == got for want, got in zip(shape, array.shape, strict=True)
        )
        if not matches:
            wanted = (
                "("
                + ", ".join("any" if s is None else str(s) for s in shape)
                + ("," if len(shape) == 1 else "")
                + ")"
            )
            raise InvalidInputError(f"{name} must have shape {wanted}, got shape {array.shape}")


def check_finite(
    array: FloatArray,
    name: str,
    labels: Sequence[str] | None = None,
    context: Callable[[tuple[int, ...]], str] | None = None,
) -> None:
    """Raise at the first non-finite entry of ``array``, naming its index and, in parentheses, what
    ``context(index)`` says of it (default: the joint ``labels`` name the last axis by)."""
    if array.ndim == 1 and array.size <= SMALL:
        if all(map(math.isfinite, array.tolist())):
            return
    elif np.isfinite(array).all():
        return
    index = tuple(int(i) for i in np.argwhere(~np.isfinite(array))[0])
    where = f"{name}[{', '.join(map(str, index))}]" if index else name
    if context is not None:
        label = f" ({context(index)})"
    else:
        label = f" (joint {labels[index[-1]]!r})" if labels is not None and index else ""
    raise InvalidInputError(f"{where}{label} is {format_number(array[index])}; {name} must be finite")


def interval_text(minimum: float, maximum: float, include_minimum: bool, include_maximum: bool) -> str:
    """`` > 0``, `` in [0, 1]`` and so on, for error messages."""
    low = ("≥ " if include_minimum else "> ") + format_number(minimum)
    high = ("≤ " if include_maximum else "< ") + format_number(maximum)
    if math.isinf(minimum) and math.isinf(maximum):
        return ""
    if math.isinf(maximum):
        return " " + low
    if math.isinf(minimum):
        return " " + high
    return f" {'[' if include_minimum else '('}{format_number(minimum)}, {format_number(maximum)}{']' if include_maximum else ')'}".replace(
        " ", " in ", 1
    )


def check_real(
    value: object,
    name: str,
    *,
    minimum: float = -math.inf,
    maximum: float = math.inf,
    include_minimum: bool = True,
    include_maximum: bool = True,
    unit: str = "",
) -> float:
    """A finite real number in the given interval, as a Python float."""
    suffix = f" {unit}" if unit else ""
    valid = "a finite number" + interval_text(minimum, maximum, include_minimum, include_maximum) + suffix
    if isinstance(value, bool) or not isinstance(value, numbers.Real | np.floating | np.integer):
        raise InvalidInputError(f"{name} must be {valid}, got {type(value).__name__} {describe(value)}")
    number = float(value)
    below = number < minimum or (number == minimum and not include_minimum)
    above = number > maximum or (number == maximum and not include_maximum)
    if not math.isfinite(number) or below or above:
        raise InvalidInputError(f"{name} must be {valid}, got {describe(value)}")
    return number


def check_positive(value: object, name: str, *, maximum: float = math.inf, unit: str = "") -> float:
    """A finite number > 0 (and ≤ ``maximum``)."""
    return check_real(value, name, minimum=0.0, include_minimum=False, maximum=maximum, unit=unit)


def check_nonnegative(value: object, name: str, *, maximum: float = math.inf, unit: str = "") -> float:
    """A finite number ≥ 0 (and ≤ ``maximum``)."""
    return check_real(value, name, minimum=0.0, maximum=maximum, unit=unit)


def check_count(
    value: object, name: str, *, minimum: int = 1, maximum: int | None = None, advice: str = ""
) -> int:
    """An integer in [minimum, maximum]; ``advice`` says how to stay under the cap."""
    if isinstance(value, bool) or not isinstance(value, numbers.Integral):
        if isinstance(value, float) and value.is_integer():
            value = int(value)
        else:
            raise InvalidInputError(
                f"{name} must be an integer ≥ {minimum}, got {type(value).__name__} {describe(value)}"
            )
    count = int(value)
    if count < minimum:
        raise InvalidInputError(f"{name} must be an integer ≥ {minimum}, got {count}")
    if maximum is not None and count > maximum:
        tail = f"; {advice}" if advice else ""
        raise InvalidInputError(f"{name} must be at most {maximum:,}, got {count:,}{tail}")
    return count


def check_bool(value: object, name: str) -> bool:
    """A ``bool`` (NumPy booleans included); refuses strings, numbers and ``None``."""
    if isinstance(value, bool | np.bool_):
        return bool(value)
    raise InvalidInputError(f"{name} must be True or False, got {type(value).__name__} {describe(value)}")


def check_choice(value: object, name: str, choices: Sequence[str]) -> str:
    """One of ``choices`` (strings)."""
    if not isinstance(value, str) or value not in choices:
        raise InvalidInputError(
            f"{name} must be one of {', '.join(map(repr, choices))}; got {describe(value)}"
        )
    return value


def check_names(
    value: object, name: str, *, valid: Sequence[str] | None = None, allow_empty: bool = True
) -> tuple[str, ...]:
    """A sequence of distinct names (a single string counts as one name), each in ``valid`` if given."""
    if isinstance(value, str):
        value = (value,)
    if value is None or not isinstance(value, Iterable):
        raise InvalidInputError(
            f"{name} must be a list of names, got {type(value).__name__} {describe(value)}"
        )
    names = list(value)
    if not names and not allow_empty:
        raise InvalidInputError(f"{name} must name at least one item, got an empty list")
    seen: set[str] = set()
    for i, item in enumerate(names):
        if not isinstance(item, str) or not item:
            raise InvalidInputError(f"{name}[{i}] must be a non-empty string, got {describe(item)}")
        if item in seen:
            raise InvalidInputError(f"{name} names {item!r} twice")
        if valid is not None and item not in valid:
            shown = ", ".join(map(repr, list(valid)[:20])) + (", ..." if len(valid) > 20 else "")
            raise InvalidInputError(f"{name}[{i}] is {item!r}, which is not one of: {shown}")
        seen.add(item)
    return tuple(names)


def check_vector(value: ArrayLike, name: str, size: int, labels: Sequence[str] | None = None) -> FloatArray:
    """A finite float64 vector of length ``size``."""
    return check_array(value, name, shape=(size,), labels=labels)


def check_posture(
    value: ArrayLike, joint_names: Sequence[str], name: str = "posture", robot: str = ""
) -> FloatArray:
    """A finite posture over ``joint_names`` (one value per actuated joint, rad or m)."""
    of = f" for robot {robot!r}" if robot else ""
    array = as_float_array(value, name)
    if array.shape != (len(joint_names),):
        raise InvalidInputError(
            f"{name}{of} must have shape ({len(joint_names)},), one value per joint in robot.joint_names, "
            f"got shape {array.shape}"
        )
    check_finite(array, name, joint_names)
    return array


def check_base_pose(value: ArrayLike, name: str = "base_pose") -> FloatArray:
    """A floating-base pose (x, y, z, qx, qy, qz, qw): finite, with a unit quaternion.

    A quaternion whose norm is within ``QUATERNION_NORM_TOLERANCE`` of 1 is renormalised exactly; any
    other (zero, or far from unit) is refused rather than silently normalised.
    """
    pose = check_array(value, name, shape=(7,))
    norm = math.hypot(*pose[3:].tolist())
    if abs(norm - 1.0) > QUATERNION_NORM_TOLERANCE:
        raise InvalidInputError(
            f"{name} quaternion (qx, qy, qz, qw) = {pose[3:].tolist()} has norm {norm:.6g}; it must be a unit "
            f"quaternion (norm 1 within {QUATERNION_NORM_TOLERANCE:g})"
        )
    pose[3:] /= norm
    return pose


def check_callable(value: Any, name: str) -> Any:
    """A callable object."""
    if not callable(value):
        raise InvalidInputError(f"{name} must be callable, got {type(value).__name__} {describe(value)}")
    return value


def check_name(value: object, name: str, *, valid: Sequence[str] | None = None, what: str = "name") -> str:
    """One non-empty string, one of ``valid`` if given (``what`` says what it names in the message)."""
    if not isinstance(value, str) or not value:
        raise InvalidInputError(
            f"{name} must be a non-empty string ({what}), got {type(value).__name__} {describe(value)}"
        )
    if valid is not None and value not in valid:
        shown = ", ".join(map(repr, list(valid)[:20])) + (", ..." if len(valid) > 20 else "")
        raise InvalidInputError(f"{name} is {value!r}, which is not a known {what}; known: {shown}")
    return value


def check_instance(value: object, name: str, kind: type | tuple[type, ...], what: str) -> Any:
    """``value`` if it is an instance of ``kind``; ``what`` describes a valid value in the message."""
    if not isinstance(value, kind):
        raise InvalidInputError(f"{name} must be {what}, got {type(value).__name__} {describe(value)}")
    return value
