"""Scenario files as YAML with line numbers, and every problem as ``file:line: field.path: message``.

:func:`read_yaml` reads one YAML document into plain data and keeps its node tree, whose marks give the
line of every key and value. :class:`Source` (a file and its tree) turns a location such as
``("steps", 2, "time", "rate_hz")`` into ``reach.yaml:14: steps[2].time.rate_hz: message``;
:func:`format_errors` does the same for pydantic's validation errors, with messages that name the bad
value and what is allowed. Syntax errors, files that are not UTF-8 and duplicate keys (which YAML would
silently collapse) are reported the same way.
"""

from __future__ import annotations

import difflib
import re
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import yaml

from kinesynth.errors import InvalidInputError

__all__ = [
    "MAX_ERRORS",
    "ScenarioError",
    "Source",
    "dotted",
    "format_errors",
    "line_of",
    "node_at",
    "read_bytes",
    "read_yaml",
    "shown",
]

#: at most this many problems are reported for one file
MAX_ERRORS = 8


class ScenarioError(InvalidInputError):
    """A scenario file is malformed; ``problems`` holds one ``file:line: path: message`` per problem."""

    def __init__(self, problems: Sequence[str]) -> None:
        self.problems = list(problems)
        super().__init__("\n".join(self.problems))


class _Loader(yaml.SafeLoader):
    """SafeLoader that also reads ``1e-6`` (no dot) as a float, as YAML 1.2 does."""


_Loader.yaml_implicit_resolvers = {k: list(v) for k, v in yaml.SafeLoader.yaml_implicit_resolvers.items()}
_Loader.add_implicit_resolver(
    "tag:yaml.org,2002:float",
    re.compile(
        r"""^(?:[-+]?(?:[0-9][0-9_]*)\.[0-9_]*(?:[eE][-+]?[0-9]+)?
        |[-+]?(?:[0-9][0-9_]*)(?:[eE][-+]?[0-9]+)
        |\.[0-9_]+(?:[eE][-+][0-9]+)?
        |[-+]?\.(?:inf|Inf|INF)
        |\.(?:nan|NaN|NAN))$""",
        re.X,
    ),
    list("-+0123456789."),
)


def line_of(node: yaml.Node | None) -> int:
    """The 1-based line a node starts on (1 without a node)."""
    return 1 if node is None else node.start_mark.line + 1


def dotted(loc: Sequence[Any]) -> str:
    """``steps[2].generate.rate_hz`` for the location ('steps', 2, 'generate', 'rate_hz')."""
    out = ""
    for part in loc:
        if isinstance(part, int):
            out += f"[{part}]"
        else:
            out += ("." if out else "") + str(part)
    return out or "(top level)"


def shown(value: Any) -> str:
    """``repr(value)``, shortened to 60 characters."""
    text = repr(value)
    return text if len(text) <= 60 else text[:57] + "..."


def type_name(value: Any) -> str:
    return {list: "list", str: "string", int: "integer", float: "number", bool: "boolean"}.get(
        type(value), type(value).__name__
    )


def node_at(root: yaml.Node, loc: Sequence[Any], key: bool = False) -> yaml.Node:
    """The deepest YAML node along ``loc`` (the key node of the last part when ``key``)."""
    node = root
    for depth, part in enumerate(loc):
        last = depth == len(loc) - 1
        if isinstance(node, yaml.MappingNode):
            match = next(
                ((k, v) for k, v in node.value if isinstance(k, yaml.ScalarNode) and k.value == str(part)),
                None,
            )
            if match is None:
                return node
            node = match[0] if (key and last) else match[1]
        elif isinstance(node, yaml.SequenceNode) and isinstance(part, int) and 0 <= part < len(node.value):
            node = node.value[part]
        else:
            return node
    return node


@dataclass(frozen=True)
class Source:
    """A YAML file and its node tree: turns locations in the data into ``file:line: path: message``."""

    path: Path
    root: yaml.Node

    def problem(self, loc: Sequence[Any], message: str, key: bool = False) -> str:
        return f"{self.path}:{line_of(node_at(self.root, loc, key))}: {dotted(loc)}: {message}"


def _duplicates(node: yaml.Node, path: tuple) -> Iterable[tuple[yaml.Node, tuple, str]]:
    """Keys that appear twice in a mapping (YAML would silently keep the last)."""
    if isinstance(node, yaml.MappingNode):
        seen: dict[str, int] = {}
        for key, value in node.value:
            name = key.value if isinstance(key, yaml.ScalarNode) else None
            if name is not None and name in seen:
                yield key, (*path, name), f"duplicate key {name!r} (first on line {seen[name]})"
            elif name is not None:
                seen[name] = line_of(key)
            yield from _duplicates(value, (*path, name))
    elif isinstance(node, yaml.SequenceNode):
        for i, item in enumerate(node.value):
            yield from _duplicates(item, (*path, i))


def read_bytes(path: Path) -> bytes:
    """The contents of a scenario file; ScenarioError when it cannot be read."""
    try:
        return path.read_bytes()
    except FileNotFoundError:
        raise ScenarioError([f"{path}: no such scenario file"]) from None
    except IsADirectoryError:
        raise ScenarioError([f"{path}: is a folder, not a scenario file"]) from None
    except OSError as err:
        raise ScenarioError([f"{path}: cannot read: {err.strerror or err}"]) from None


def read_yaml(path: Path, raw: bytes | None = None) -> tuple[Any, yaml.Node]:
    """The data and the node tree (with line marks) of one YAML document; ScenarioError on bad input.

    ``raw``: the file's contents, when they were read already (``path`` then only names the file).
    """
    shown_path = str(path)
    raw = read_bytes(path) if raw is None else raw
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as err:
        line = raw[: err.start].count(b"\n") + 1
        raise ScenarioError(
            [f"{shown_path}:{line}: not UTF-8 text ({err.reason} at byte {err.start})"]
        ) from None
    loader = _Loader(text)
    try:
        node = loader.get_single_node()
        if node is None:
            raise ScenarioError(
                [f"{shown_path}:1: empty scenario; expected a mapping with at least 'robot' and 'steps'"]
            )
        problems = [f"{shown_path}:{line_of(k)}: {dotted(p)}: {m}" for k, p, m in _duplicates(node, ())]
        if problems:
            raise ScenarioError(problems[:MAX_ERRORS])
        data = loader.construct_document(node)
    except yaml.MarkedYAMLError as err:
        mark = err.problem_mark or err.context_mark
        where = f"{mark.line + 1}:{mark.column + 1}" if mark else "1"
        problem = err.problem or str(err)
        context = f" ({err.context})" if err.context else ""
        raise ScenarioError([f"{shown_path}:{where}: YAML syntax error: {problem}{context}"]) from None
    except yaml.YAMLError as err:
        raise ScenarioError([f"{shown_path}: YAML error: {err}"]) from None
    finally:
        loader.dispose()
    if not isinstance(data, dict):
        raise ScenarioError(
            [
                f"{shown_path}:{line_of(node)}: a scenario is a mapping with keys such as 'robot' and 'steps', "
                f"got a {type_name(data)}"
            ]
        )
    return data, node


# ----------------------------------------------------------------------------------------------------
# pydantic's errors as file:line messages
# ----------------------------------------------------------------------------------------------------
def normalise_loc(loc: Sequence[Any], tags: Sequence[str]) -> tuple:
    """A pydantic error location without the tags of a tagged union of one-key mappings
    (('steps', 2, 'time', 'time', x) becomes ('steps', 2, 'time', x) when 'time' is one of ``tags``)."""
    out: list[Any] = []
    i = 0
    loc = list(loc)
    while i < len(loc):
        part = loc[i]
        if (
            isinstance(part, str)
            and part in tags
            and i + 1 < len(loc)
            and loc[i + 1] == part
            and out
            and isinstance(out[-1], int)
        ):
            i += 1
            continue
        out.append(part)
        i += 1
    return tuple(out)


def _unknown_step(loc: tuple, value: Any, kinds: Sequence[str]) -> tuple[tuple, str, bool]:
    steps = ", ".join(kinds)
    if isinstance(value, dict) and len(value) == 1:
        name = next(iter(value))
        close = difflib.get_close_matches(str(name), list(kinds), n=1)
        hint = f" (did you mean {close[0]!r}?)" if close else ""
        return loc, f"unknown step type {name!r}{hint}; step types: {steps}", False
    if isinstance(value, dict):
        message = (
            f"a step is a mapping with one key, the step type, got keys {list(value)}; step types: {steps} "
            "(check the indentation of the step's fields)"
        )
        return loc, message, False
    return loc, f"a step is a mapping with one key, the step type ({steps}); got {shown(value)}", False


def _message(error: dict, kinds: Sequence[str]) -> tuple[tuple, str, bool]:
    """(location, message, whether the location names a key) of one pydantic error."""
    loc = normalise_loc(error["loc"], kinds)
    kind = error["type"]
    ctx = error.get("ctx") or {}
    value = error.get("input")
    if kind == "unknown_key":
        return (*loc, ctx["key"][1:-1] if isinstance(ctx["key"], str) else ctx["key"]), error["msg"], True
    if kind == "missing":
        return loc, f"missing required key {loc[-1]!r}", False
    if kind == "unknown_step":
        return _unknown_step(loc, value, kinds)
    message = re.sub(r" or instance of \w+", " (a mapping)", error["msg"])
    message = message[0].lower() + message[1:] if message else message
    if (
        kind.endswith("_type")
        or kind in ("literal_error", "string_pattern_mismatch")
        or kind.startswith(("greater", "less", "too_", "finite", "int_", "float_"))
    ):
        message = f"{message}, got {shown(value)}"
    if kind == "string_pattern_mismatch":
        message = (
            f"names use letters, digits, '_', '-' and '.', starting with a letter or '_', got {shown(value)}"
        )
    return loc, message, False


def format_errors(
    source: Source, errors: Iterable[dict], step_kinds: Sequence[str], prefix: str = ""
) -> list[str]:
    """One ``file:line: path: message`` per pydantic error (``errors(include_url=False)``).

    ``step_kinds``: the tags of the step union (dropped from locations, listed for an unknown step).
    """
    lines = []
    for error in errors:
        loc, message, is_key = _message(error, step_kinds)
        lines.append(source.problem(loc, f"{prefix}{message}", key=is_key))
    return lines
