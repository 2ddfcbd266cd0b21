"""The JSON locator: `json` parses, and any data path is found again as line:column in the text."""

from __future__ import annotations

import json

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from bt_nav.errors import WorldLoadError
from bt_nav.missions.located_validation import DataPath
from bt_nav.sim.located_json import JsonDocument, parse_json

TEXT = """{
  "type": "FeatureCollection",
\t"features": [ {"a": 1},
    {"name": "caf\\u00e9 \\"x\\"", "b": [10, [20, 30]]}
  ]
}"""


def _doc(text: str = TEXT) -> JsonDocument:
    return parse_json(text, "f.json", WorldLoadError)


@pytest.mark.parametrize(
    ("path", "key", "where"),
    [
        ((), False, (1, 1)),
        (("type",), False, (2, 11)),
        (("type",), True, (2, 3)),
        (("features",), True, (3, 2)),
        (("features", 0, "a"), False, (3, 22)),
        (("features", 1, "b"), False, (4, 38)),
        (("features", 1, "b", 1, 0), False, (4, 44)),
        (("features", 1, "b", 1, 1), False, (4, 48)),
        (("features", 1, "missing"), False, (4, 5)),
        (("features", 7), False, (3, 14)),
    ],
    ids=repr,
)
def test_a_path_is_located_at_its_value_or_key(path: DataPath, key: bool, where: tuple[int, int]) -> None:
    location = _doc().location(path, key=key)
    assert (location.path, location.line, location.column) == ("f.json", *where)


_JSON = st.recursive(
    st.none() | st.booleans() | st.integers() | st.floats(allow_nan=False, allow_infinity=False) | st.text(),
    lambda inner: st.lists(inner, max_size=4) | st.dictionaries(st.text(max_size=5), inner, max_size=4),
    max_leaves=20,
)


def _paths(value: object, path: DataPath = ()) -> list[DataPath]:
    found = [path]
    if isinstance(value, dict):
        for key, item in value.items():
            found += _paths(item, (*path, key))
    elif isinstance(value, list):
        for i, item in enumerate(value):
            found += _paths(item, (*path, i))
    return found


@settings(max_examples=60, deadline=None)
@given(data=_JSON, indent=st.sampled_from([None, 0, 2, "\t"]), ascii_only=st.booleans())
def test_every_value_decodes_from_where_it_is_located(data: object, indent: object, ascii_only: bool) -> None:
    text = json.dumps(data, indent=indent, ensure_ascii=ascii_only)  # type: ignore[arg-type]
    doc = _doc(text)
    lines = text.split("\n")
    for path in _paths(data):
        at = doc.location(path)
        offset = sum(len(line) + 1 for line in lines[: at.line - 1]) + at.column - 1
        value, _ = json.JSONDecoder().raw_decode(text, offset)
        assert value == _value(data, path)


def _value(data: object, path: DataPath) -> object:
    for part in path:
        data = data[part]  # type: ignore[index]
    return data


def test_every_repeated_key_is_an_error_at_its_repeat() -> None:
    text = '{"a": 1, "b": {"c": 2, "c": 3, "d": 4, "d": 5},\n "a": 6, "a": 7}'
    with pytest.raises(WorldLoadError) as raised:
        _doc(text)
    assert [str(p) for p in raised.value.problems] == [
        "f.json:1:24: duplicate key 'c' (first at line 1, column 16)",
        "f.json:1:40: duplicate key 'd' (first at line 1, column 32)",
        "f.json:2:2: duplicate key 'a' (first at line 1, column 2)",
        "f.json:2:10: duplicate key 'a' (first at line 1, column 2)",
    ]


@pytest.mark.parametrize(
    ("text", "line"),
    [
        ('{"a": 1,\n "b" 2}', "f.json:2:6: invalid JSON: expecting ':' delimiter, found '2'"),
        ('{"a": [1, 2', "f.json:1:12: invalid JSON: expecting ',' delimiter, found end of file"),
        ("[" * 65 + "]" * 65, "f.json:1:65: nested deeper than 64 levels"),
        ('{"s": "[[[[", "n": ' + "1" * 101 + "}", "f.json:1:20: number longer than 100 characters"),
    ],
    ids=["syntax", "truncated", "too deep", "long number"],
)
def test_malformed_json_is_one_located_error(text: str, line: str) -> None:
    with pytest.raises(WorldLoadError) as raised:
        _doc(text)
    assert [str(p) for p in raised.value.problems] == [line]


def test_brackets_and_digits_inside_strings_do_not_count() -> None:
    text = json.dumps({"s": "[" * 100 + "9" * 200})
    assert _doc(text).data == {"s": "[" * 100 + "9" * 200}
