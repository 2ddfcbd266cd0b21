"""Read a JSON file with `json` and locate any value in it by its data path, as line:column.

`json` keeps no positions, so `JsonDocument.location` finds one on demand: it walks the text along the
path, skipping the members before the one it wants with `json`'s own decoder (`raw_decode`). Only a
problem pays for that walk. Before parsing, one scan of the text bounds nesting (`MAX_DEPTH`) and the
length of numbers, so a hostile file ends in a located error, never a `RecursionError`.
"""

from __future__ import annotations

import bisect
import json
import re
from dataclasses import dataclass, field
from functools import cached_property
from pathlib import Path

from bt_nav.errors import FileLoadError, LocatedProblem, SourceLocation
from bt_nav.missions.located_validation import DataPath, value_at
from bt_nav.missions.yaml_source import MAX_DEPTH, read_text

MAX_NUMBER_CHARS = 100
"""Longest number read; longer ones are errors (Python refuses to parse very long integers)."""

_DECODER = json.JSONDecoder()
_WHITESPACE = re.compile(r"[ \t\n\r]*")
_LIMIT_TOKENS = re.compile(
    rf'"(?:[^"\\]|\\.)*"|[\[{{]|[\]}}]|(?<![-+.\deE])[-+.\deE]{{{MAX_NUMBER_CHARS + 1},}}'
)
"""A string (skipped whole), an opening or closing bracket, or a run of number characters too long."""


@dataclass(frozen=True)
class JsonDocument:
    """A JSON file read into plain data, locating any value or key of it (see `LocatedDocument`).

    Args:
        display_path: The path as it is printed in messages.
        data: The content: dicts, lists, str, int, float, bool and None.
        text: The text it was parsed from.
    """

    display_path: str
    data: object
    text: str = field(repr=False)

    def location(self, path: DataPath, *, key: bool = False) -> SourceLocation:
        """Where the value (or, with `key`, the key) at `path` is; the nearest enclosing value if absent."""
        return self.at_offset(_locate(self.text, path, key=key))

    def is_flagged(self, path: DataPath) -> bool:
        """Always False: a JSON document with a problem of its own is never returned."""
        return False

    def at_offset(self, offset: int) -> SourceLocation:
        """The 1-based line and column of a character offset into `text`."""
        line = bisect.bisect_right(self._line_starts, offset)
        return SourceLocation(self.display_path, line, offset - self._line_starts[line - 1] + 1)

    @cached_property
    def _line_starts(self) -> list[int]:
        return [0, *(match.end() for match in re.finditer("\n", self.text))]


def read_json(
    path: Path, display_path: str, limit: int, error_type: type[FileLoadError], what: str = "JSON"
) -> JsonDocument:
    """Read and parse a JSON file of at most `limit` bytes (`what` names the format in messages).

    Raises:
        FileLoadError: (as `error_type`) Unreadable, too large, not UTF-8, nested too deep, a number
            too long, not JSON, or a key given twice in one object; located.
    """
    return parse_json(read_text(path, display_path, limit, what, error_type), display_path, error_type)


def parse_json(text: str, display_path: str, error_type: type[FileLoadError]) -> JsonDocument:
    """Parse JSON text (see `read_json`)."""
    empty = JsonDocument(display_path, None, text)
    limit = _limit_problem(text)
    if limit is not None:
        raise error_type([LocatedProblem(empty.at_offset(limit[0]), limit[1])])
    repeated: list[_Repeats] = []
    try:
        data = json.loads(text, object_pairs_hook=lambda pairs: _object(pairs, repeated))
    except json.JSONDecodeError as error:
        found = repr(text[error.pos]) if error.pos < len(text) else "end of file"
        message = f"invalid JSON: {error.msg[:1].lower()}{error.msg[1:]}, found {found}"
        raise error_type([LocatedProblem(empty.at_offset(error.pos), message)]) from None
    document = JsonDocument(display_path, data, text)
    if repeated:
        raise error_type(_repeated_keys(document))
    return document


class _Repeats(dict[str, object]):
    """An object that had a key more than once (the first value kept), and those keys."""

    keys_twice: tuple[str, ...]


def _object(pairs: list[tuple[str, object]], repeated: list[_Repeats]) -> dict[str, object]:
    result: dict[str, object] = {}
    twice = []
    for key, value in pairs:
        if key in result:
            twice.append(key)
        else:
            result[key] = value
    if not twice:
        return result
    marked = _Repeats(result)
    marked.keys_twice = tuple(twice)
    repeated.append(marked)
    return marked


def _repeated_keys(document: JsonDocument) -> list[LocatedProblem]:
    """A problem at each repeated key, found by walking the data to the objects that hold one."""
    problems = []
    pending: list[DataPath] = [()]
    while pending:
        path = pending.pop()
        value = value_at(document.data, path)
        if isinstance(value, _Repeats):
            for n, key in enumerate(value.keys_twice):
                first = document.location((*path, key), key=True)
                repeat = document.at_offset(
                    _locate(
                        document.text, (*path, key), key=True, occurrence=1 + value.keys_twice[:n].count(key)
                    )
                )
                message = f"duplicate key '{key}' (first at line {first.line}, column {first.column})"
                problems.append(LocatedProblem(repeat, message))
        if isinstance(value, dict):
            pending.extend((*path, key) for key in value)
        elif isinstance(value, list):
            pending.extend((*path, i) for i in range(len(value)))
    return sorted(problems, key=lambda p: (p.location.line, p.location.column))


def _limit_problem(text: str) -> tuple[int, str] | None:
    """(offset, message) of the first bracket nested too deep or number too long, or None."""
    depth = 0
    for match in _LIMIT_TOKENS.finditer(text):
        char = text[match.start()]
        if char in "[{":
            depth += 1
            if depth > MAX_DEPTH:
                return match.start(), f"nested deeper than {MAX_DEPTH} levels"
        elif char in "]}":
            depth -= 1
        elif char != '"':
            return match.start(), f"number longer than {MAX_NUMBER_CHARS} characters"
    return None


def _skip(text: str, offset: int) -> int:
    match = _WHITESPACE.match(text, offset)
    return match.end() if match else offset


def _locate(text: str, path: DataPath, *, key: bool = False, occurrence: int = 0) -> int:
    """Offset of the value at `path` (of its key, with `key`; of the nearest enclosing value if absent).

    `occurrence` counts repeats of the last key: 1 finds its second appearance in the object.
    """
    offset = _skip(text, 0)
    for depth, part in enumerate(path):
        last = depth == len(path) - 1
        found = _member(text, offset, part, occurrence if last else 0)
        if found is None:
            return offset
        key_offset, offset = found
        if last and key:
            return key_offset
    return offset


def _member(text: str, offset: int, part: str | int, occurrence: int) -> tuple[int, int] | None:
    """(key or item offset, value offset) of member `part` of the object or array at `offset`, or None."""
    opener = text[offset : offset + 1]
    if opener not in ("{", "[") or (opener == "{") != isinstance(part, str):
        return None
    i, index, seen = _skip(text, offset + 1), 0, 0
    while text[i : i + 1] not in ("]", "}", ""):
        start = i
        if opener == "{":
            name, i = _DECODER.raw_decode(text, i)
            i = _skip(text, _skip(text, i) + 1)  # past the ':'
            if name == part:
                seen += 1
                if seen > occurrence:
                    return start, i
        elif index == part:
            return start, i
        i = _skip(text, _DECODER.raw_decode(text, i)[1])
        if text[i : i + 1] == ",":
            i = _skip(text, i + 1)
        index += 1
    return None
