"""Read a YAML file into plain data while remembering where every key and value came from.

Only composition runs: PyYAML builds its node graph with marks, and this module turns it into dicts,
lists and scalars itself, so no tag can construct an object and nothing in the file is ever executed.
Plain scalars are read by YAML 1.2 core rules; those that YAML 1.1 would read differently (`on`, `no`,
`010`, `12:30`) are errors that say how to quote them. Duplicate keys, tags, too many aliases (the
"billion laughs"), tab indentation, deep nesting, oversized and binary input are located errors too.
"""

from __future__ import annotations

import re
import stat
from dataclasses import dataclass, field
from pathlib import Path

import yaml
from yaml.events import AliasEvent
from yaml.nodes import MappingNode, Node, ScalarNode, SequenceNode

from bt_nav.errors import FileLoadError, LocatedProblem, SourceLocation, TreeLoadError
from bt_nav.missions.located_validation import DataPath as DataPath

MAX_BYTES = 512 * 1024
"""Largest file read, in bytes; mission and world.yaml files are a few kilobytes."""
MAX_DEPTH = 64
"""Deepest nesting of mappings and sequences."""
MAX_ALIASES = 16
"""Most aliases (`*name`) in one file."""
MAX_VALUES = 20_000
"""Most values a file may expand to once aliases are followed."""


_PLAIN = "bt_nav:plain"
_QUOTED = "bt_nav:quoted"
_COLLECTION = "bt_nav:collection"

_NULLS = frozenset({"", "~", "null", "Null", "NULL"})
_BOOLS = {"true": True, "True": True, "TRUE": True, "false": False, "False": False, "FALSE": False}
_YAML11_BOOLS = {
    **{word: True for word in ("y", "Y", "yes", "Yes", "YES", "on", "On", "ON")},
    **{word: False for word in ("n", "N", "no", "No", "NO", "off", "Off", "OFF")},
}
_LEADING_ZERO = re.compile(r"[-+]?0[0-9]+")
_SEXAGESIMAL = re.compile(r"[-+]?[0-9]+(?::[0-5]?[0-9])+(?:\.[0-9]*)?")
_INT = re.compile(r"[-+]?(?:0|[1-9][0-9]*)")
_HEX_OR_OCTAL = re.compile(r"0x[0-9a-fA-F]+|0o[0-7]+")
_FLOAT = re.compile(r"[-+]?(?:\.[0-9]+|[0-9]+(?:\.[0-9]*)?)(?:[eE][-+]?[0-9]+)?")
_SPECIAL_FLOATS = {
    **{f"{sign}.{word}": float(f"{sign}inf") for sign in ("", "+", "-") for word in ("inf", "Inf", "INF")},
    **{f".{word}": float("nan") for word in ("nan", "NaN", "NAN")},
}
_STANDARD_TAG = "tag:yaml.org,2002:"


@dataclass(frozen=True)
class SourceDocument:
    """A YAML file read into plain data, with the location of every key and value.

    Args:
        display_path: The path as it is printed in messages.
        data: The content: dicts, lists, str, int, float, bool and None.
        value_marks: Location of each value, by its path from the root.
        key_marks: Location of each mapping key, by the path of the value it names.
        flagged: Paths whose value already has a problem (checks on them would only repeat it).
    """

    display_path: str
    data: object
    value_marks: dict[DataPath, SourceLocation] = field(default_factory=dict)
    key_marks: dict[DataPath, SourceLocation] = field(default_factory=dict)
    flagged: frozenset[DataPath] = frozenset()

    def location(self, path: DataPath, *, key: bool = False) -> SourceLocation:
        """Where the value (or, with `key`, the key) at `path` is; the nearest enclosing value if absent."""
        if key and path in self.key_marks:
            return self.key_marks[path]
        for end in range(len(path), -1, -1):
            if path[:end] in self.value_marks:
                return self.value_marks[path[:end]]
        return SourceLocation(self.display_path, 1, 1)

    def is_flagged(self, path: DataPath) -> bool:
        """True when the value at `path` or one enclosing it has a problem already."""
        return any(path[:end] in self.flagged for end in range(len(path) + 1))


def read_source(
    path: Path, display_path: str, error_type: type[FileLoadError] = TreeLoadError
) -> SourceDocument:
    """Read and check one YAML file.

    Args:
        path: The file to read.
        display_path: How to name the file in messages.
        error_type: The error to raise (`TreeLoadError` for missions, `WorldLoadError` for worlds).

    Returns:
        The document.

    Raises:
        FileLoadError: (as `error_type`) The file is unreadable, too large, binary, not valid YAML, or
            breaks a rule above.
    """
    try:
        return parse_source(_read_bytes(path, display_path, MAX_BYTES), display_path, error_type)
    except FileLoadError as error:
        raise _as(error, error_type) from None


def read_text(path: Path, display_path: str, limit: int, what: str, error_type: type[FileLoadError]) -> str:
    """The UTF-8 text of a file of at most `limit` bytes (its size checked before it is read).

    A leading byte-order mark is dropped; a NUL byte or bytes that are not UTF-8 are located errors.

    Raises:
        FileLoadError: (as `error_type`) Unreadable, not a regular file, too large, binary or not UTF-8.
    """
    try:
        return _decode(_read_bytes(path, display_path, limit), display_path, what)
    except FileLoadError as error:
        raise _as(error, error_type) from None


def parse_source(
    raw: bytes, display_path: str, error_type: type[FileLoadError] = TreeLoadError
) -> SourceDocument:
    """Check and parse YAML bytes (see `read_source`)."""
    try:
        text = _decode(raw, display_path, "YAML")
        _reject_tab_indentation(text, display_path)
        node = _compose(text, display_path)
        if node is None:
            return SourceDocument(display_path, None, {(): SourceLocation(display_path, 1, 1)})
        converter = _Converter(display_path)
        data = converter.value(node, (), 0)
    except FileLoadError as error:
        raise _as(error, error_type) from None
    if converter.problems:
        raise error_type(sorted(converter.problems, key=lambda p: (p.location.line, p.location.column)))
    return SourceDocument(
        display_path, data, converter.value_marks, converter.key_marks, frozenset(converter.flagged)
    )


def _as(error: FileLoadError, error_type: type[FileLoadError]) -> FileLoadError:
    """The problems of an error raised in this module, as the caller's error type."""
    return error if isinstance(error, error_type) else error_type(error.problems)


def _single(display_path: str, line: int, column: int, message: str) -> FileLoadError:
    return FileLoadError([LocatedProblem(SourceLocation(display_path, line, column), message)])


def _read_bytes(path: Path, display_path: str, limit: int) -> bytes:
    """At most `limit` bytes of a regular file; its kind and size are checked before it is opened."""
    too_large = f"file is larger than the {_size(limit)} limit"
    try:
        status = path.stat()
        if not stat.S_ISREG(status.st_mode):  # a pipe or device could block or never end
            raise _single(
                display_path, 1, 1, "cannot read file: not a regular file (a folder, pipe or device)"
            )
        if status.st_size > limit:
            raise _single(display_path, 1, 1, too_large)
        with path.open("rb") as stream:
            raw = stream.read(limit + 1)
    except OSError as error:
        raise _single(display_path, 1, 1, f"cannot read file: {error.strerror or error}") from None
    if len(raw) > limit:  # the file grew while it was read
        raise _single(display_path, 1, 1, too_large)
    return raw


def _size(limit: int) -> str:
    return f"{limit >> 20} MiB" if limit >= 1 << 20 else f"{limit >> 10} KiB"


def _line_column(text: str, offset: int) -> tuple[int, int]:
    line = text.count("\n", 0, offset) + 1
    return line, offset - (text.rfind("\n", 0, offset) + 1) + 1


def _decode(raw: bytes, display_path: str, what: str) -> str:
    if b"\x00" in raw:
        line, column = _line_column(raw.decode("latin-1"), raw.index(b"\x00"))
        raise _single(display_path, line, column, f"binary file (NUL byte): expected UTF-8 {what} text")
    try:
        return raw.decode("utf-8-sig")
    except UnicodeDecodeError as error:
        line, column = _line_column(raw[: error.start].decode("utf-8", "replace"), error.start)
        message = f"not UTF-8 text (byte 0x{raw[error.start]:02x}): save the file as UTF-8"
        raise _single(display_path, line, column, message) from None


def _reject_tab_indentation(text: str, display_path: str) -> None:
    problems = []
    for number, line in enumerate(text.splitlines(), start=1):
        content = line.lstrip(" \t")
        indent = line[: len(line) - len(content)]
        if "\t" in indent and content and not content.startswith("#"):
            location = SourceLocation(display_path, number, indent.index("\t") + 1)
            problems.append(LocatedProblem(location, "tab character in indentation: indent with spaces"))
    if problems:
        raise FileLoadError(problems)


class _ComposingLoader(yaml.SafeLoader):
    """A SafeLoader used only to compose: every untagged node gets a private tag, never a Python type."""

    def __init__(self, text: str) -> None:
        super().__init__(text)
        self.depth = 0
        self.aliases = 0

    def resolve(self, kind: type[Node], value: object, implicit: tuple[bool, bool]) -> str:
        """Tag untagged scalars as plain or quoted and every collection alike; conversion reads them."""
        if kind is ScalarNode:
            return _PLAIN if implicit[0] else _QUOTED
        return _COLLECTION

    def compose_node(self, parent: Node | None, index: int) -> Node | None:
        """Compose one node, counting aliases and nesting depth before descending."""
        mark = self.peek_event().start_mark  # type: ignore[no-untyped-call]
        if self.check_event(AliasEvent):
            self.aliases += 1
            if self.aliases > MAX_ALIASES:
                raise _LimitError(mark, f"more than {MAX_ALIASES} aliases: write the values out")
        self.depth += 1
        try:
            if self.depth > MAX_DEPTH:
                raise _LimitError(mark, f"nested deeper than {MAX_DEPTH} levels")
            return super().compose_node(parent, index)
        finally:
            self.depth -= 1


class _LimitError(Exception):
    def __init__(self, mark: yaml.Mark, message: str) -> None:
        super().__init__(message)
        self.mark = mark
        self.message = message


def _compose(text: str, display_path: str) -> Node | None:
    loader = _ComposingLoader(text)
    try:
        node: Node | None = loader.get_single_node()
        return node
    except _LimitError as error:
        raise _single(display_path, error.mark.line + 1, error.mark.column + 1, error.message) from None
    except yaml.MarkedYAMLError as error:
        mark = error.problem_mark or error.context_mark
        line, column = (mark.line + 1, mark.column + 1) if mark is not None else (1, 1)
        context = f" ({error.context})" if error.context else ""
        raise _single(display_path, line, column, f"invalid YAML: {error.problem}{context}") from None
    except yaml.reader.ReaderError as error:
        line, column = _line_column(text, error.position)
        message = f"invalid YAML: character #x{error.character:04x} is not allowed in YAML text"
        raise _single(display_path, line, column, message) from None
    finally:
        loader.dispose()


def _short_tag(tag: str) -> str:
    return "!!" + tag.removeprefix(_STANDARD_TAG) if tag.startswith(_STANDARD_TAG) else tag


class _Converter:
    """Turn composed nodes into plain data, recording marks and collecting problems."""

    def __init__(self, display_path: str) -> None:
        self.display_path = display_path
        self.value_marks: dict[DataPath, SourceLocation] = {}
        self.key_marks: dict[DataPath, SourceLocation] = {}
        self.flagged: set[DataPath] = set()
        self.problems: list[LocatedProblem] = []
        self.count = 0

    def at(self, node: Node) -> SourceLocation:
        return SourceLocation(self.display_path, node.start_mark.line + 1, node.start_mark.column + 1)

    def problem(self, node: Node, path: DataPath, message: str) -> None:
        self.problems.append(LocatedProblem(self.at(node), message))
        self.flagged.add(path)

    def value(self, node: Node, path: DataPath, depth: int) -> object:
        self.count += 1
        if self.count > MAX_VALUES or depth > MAX_DEPTH:
            limit = f"more than {MAX_VALUES} values" if self.count > MAX_VALUES else "nesting too deep"
            location = self.at(node)
            message = f"file expands to {limit} (aliases)"
            raise _single(self.display_path, location.line, location.column, message)
        self.value_marks.setdefault(path, self.at(node))
        if node.tag not in (_PLAIN, _QUOTED, _COLLECTION):
            self.problem(node, path, f"tag '{_short_tag(node.tag)}' is not allowed: write plain values")
        if isinstance(node, MappingNode):
            return self.mapping(node, path, depth)
        if isinstance(node, SequenceNode):
            return [self.value(item, (*path, i), depth + 1) for i, item in enumerate(node.value)]
        return self.scalar(node, path)

    def mapping(self, node: MappingNode, path: DataPath, depth: int) -> dict[str, object]:
        result: dict[str, object] = {}
        for key_node, value_node in node.value:
            key = self.key(key_node, path)
            if key is None:
                continue
            if key in result:
                first = self.key_marks[(*path, key)]
                message = f"duplicate key '{key}' (first at line {first.line}, column {first.column})"
                self.problem(key_node, (*path, key), message)
                continue
            self.key_marks[(*path, key)] = self.at(key_node)
            result[key] = self.value(value_node, (*path, key), depth + 1)
        return result

    def key(self, node: Node, path: DataPath) -> str | None:
        if not isinstance(node, ScalarNode):
            self.problem(node, path, "a mapping key must be a plain name, not a collection")
            return None
        key_path = (*path, str(node.value))
        key = self.scalar(node, key_path)
        if not isinstance(key, str):
            self.problem(node, key_path, f"Expected a text key, actually: {node.value!r}")
            return None
        return key

    def scalar(self, node: Node, path: DataPath) -> object:
        text = str(node.value)
        if node.tag != _PLAIN:
            return text
        trap = yaml11_trap(text)
        if trap is not None:
            self.problem(node, path, trap)
            return text
        return plain_value(text)


def plain_value(text: str) -> object:
    """Read a plain scalar by YAML 1.2 core rules: null, bool, int, float, else text."""
    if text in _NULLS:
        return None
    if text in _BOOLS:
        return _BOOLS[text]
    if _INT.fullmatch(text):
        return int(text)
    if _HEX_OR_OCTAL.fullmatch(text):
        return int(text, 0)
    if _FLOAT.fullmatch(text):
        return float(text)
    return _SPECIAL_FLOATS.get(text, text)


def yaml11_trap(text: str) -> str | None:
    """Why a plain scalar is ambiguous between YAML 1.1 and 1.2, with the fix; None when it is not."""
    quoted = f'quote it ("{text}") for text'
    if text in _YAML11_BOOLS:
        meaning = "true" if _YAML11_BOOLS[text] else "false"
        return f"plain '{text}' is ambiguous (YAML 1.1 reads it as {meaning}): {quoted}, or write {meaning}"
    if _LEADING_ZERO.fullmatch(text):
        decimal = int(text)
        return (
            f"plain '{text}' is ambiguous (YAML 1.1 reads a leading 0 as octal): {quoted}, or write {decimal}"
        )
    if _SEXAGESIMAL.fullmatch(text):
        return f"plain '{text}' is ambiguous (YAML 1.1 reads it as a base-60 number): {quoted}"
    return None
