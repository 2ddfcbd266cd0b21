"""Pydantic validation of a located document: every error becomes one ``file:line:col: message``.

A document is plain data plus a locator from a data path (keys and list indices) to line:column: YAML
read by `bt_nav.missions.yaml_source`, JSON by `bt_nav.sim.located_json`, Groot2 XML by
`bt_nav.missions.groot`. Mission files, world files and GeoJSON are all validated by pydantic models
and reported through `validation_problems`, so one field is named the same way in every format:

```
trees/x.yaml:5:20: 'control.rate_hz': Input should be less than or equal to 1000, actually: 2000.0
world.geojson:10:67: 'features[4].properties.width_m': Input should be greater than 0, actually: -2.0
```
"""

from __future__ import annotations

import types
import typing
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any, Literal, Protocol, TypeVar, get_args, get_origin

from pydantic import BaseModel, ValidationError

from bt_nav.errors import LocatedProblem, SourceLocation, did_you_mean

DataPath = tuple[str | int, ...]
"""Where a value sits in a document: keys and list indices from the root."""
M = TypeVar("M", bound=BaseModel)
_MESSAGE_ONLY = frozenset({"value_error", "assertion_error", "too_short", "too_long"})
"""Error types whose message says everything (a custom check's text, a length): no `actually:` part."""


class LocatedDocument(Protocol):
    """Plain data read from a file, and where each value and key of it was written."""

    @property
    def display_path(self) -> str:
        """The file as messages name it."""

    @property
    def data(self) -> object:
        """The content: dicts, lists, str, int, float, bool and None."""

    def location(self, path: DataPath, *, key: bool = False) -> SourceLocation:
        """Where the value (or, with `key`, the key) at `path` is; the nearest enclosing value if absent."""

    def is_flagged(self, path: DataPath) -> bool:
        """True when the value at `path` or one enclosing it has a problem reported already."""


@dataclass(frozen=True)
class Subject:
    """How messages name what was validated: "unknown {noun} 'x'{owner}" (owner: " for 'sequence'")."""

    noun: str = "key"
    owner: str = ""


def validate_located(
    model: type[M],
    doc: LocatedDocument,
    problems: list[LocatedProblem],
    context: Mapping[str, object] | None = None,
) -> M | None:
    """Validate the document's data with `model` (`context` is passed to its validators).

    Returns:
        The model, or None after adding one located problem per validation error to `problems`.
    """
    try:
        return model.model_validate(doc.data, context=context)
    except ValidationError as error:
        problems.extend(validation_problems(error, doc, model, (), Subject()))
        return None


def validation_problems(
    error: ValidationError, doc: LocatedDocument, model: type[BaseModel], base: DataPath, subject: Subject
) -> list[LocatedProblem]:
    """One located problem per error of `model` validated on the data at `base`.

    Errors at places where the document has reported a problem already are left out.
    """
    found = (item_problem(doc, model, base, item, subject) for item in error.errors(include_url=False))
    problems = [problem for problem in found if problem is not None]
    return sorted(problems, key=lambda p: (p.location.line, p.location.column))


def item_problem(
    doc: LocatedDocument, model: type[BaseModel], base: DataPath, item: Any, subject: Subject
) -> LocatedProblem | None:
    """The located problem of one pydantic error (an item of `ValidationError.errors()`).

    Returns:
        The problem, or None where the document has reported a problem at that place already.
    """
    path = doc_path(doc.data, base, item["loc"], model)
    if doc.is_flagged(path):
        return None
    relative = path[len(base) :]
    name = dotted(relative)
    kind, message = item["type"], str(item["msg"]).removeprefix("Value error, ")
    noun, owner = subject.noun, subject.owner
    if kind == "extra_forbidden":
        known = fields_at(model, item["loc"][:-1])
        hint = did_you_mean(str(relative[-1]), known) if known else ""
        listing = ", ".join(f"'{field}'" for field in known) if known else "none"
        return _at(doc, path, f"unknown {noun} '{name}'{owner}{hint}; known: {listing}", key=True)
    if kind == "missing":
        return _at(doc, path[:-1], f"missing required {noun} '{name}'{owner}")
    if kind in ("union_tag_invalid", "union_tag_not_found"):
        tag_key = str(item["ctx"]["discriminator"]).strip("'")
        tagged = dotted((*relative, tag_key))
        if kind == "union_tag_not_found":
            return _at(doc, path, f"missing required {noun} '{tagged}'{owner}")
        tag, expected = str(item["ctx"]["tag"]), str(item["ctx"]["expected_tags"])
        hint = did_you_mean(tag, [t.strip("'") for t in expected.split(", ")])
        return _at(doc, (*path, tag_key), f"'{tagged}': unknown {tag_key} '{tag}'{hint}; known: {expected}")
    if kind not in _MESSAGE_ONLY:
        message += f", actually: {short(item.get('input'))}"
    return _at(doc, path, f"'{name}': {message}" if relative else message)


def field_problem(doc: LocatedDocument, path: DataPath, message: str, *, key: bool = False) -> LocatedProblem:
    """A problem at the value (or, with `key`, the key) at `path`, worded as validation problems are.

    For checks the models cannot make (one that needs another file): ``'a.b[0]': message``.
    """
    return _at(doc, path, f"'{dotted(path)}': {message}", key=key)


def _at(doc: LocatedDocument, path: DataPath, message: str, *, key: bool = False) -> LocatedProblem:
    return LocatedProblem(doc.location(path, key=key), message)


def doc_path(
    data: object, base: DataPath, loc: tuple[str | int, ...], model: type[BaseModel] | None = None
) -> DataPath:
    """The document path of a pydantic error location of `model`: union tags in `loc` left out.

    A tag is known by the model's annotations (a part that picks a union member); without `model`, or
    for unions of plain types, a part the data does not hold is taken for a tag (the last part is kept:
    it names a missing or extra key).
    """
    tags = _walk(model, loc)[0] if model is not None else [False] * len(loc)
    path: list[str | int] = list(base)
    current = value_at(data, base)
    for index, (part, is_tag) in enumerate(zip(loc, tags, strict=True)):
        if is_tag:
            continue
        present = isinstance(current, dict) and part in current
        present = present or (
            isinstance(current, list) and isinstance(part, int) and 0 <= part < len(current)
        )
        if present:
            current = current[part]  # type: ignore[index]
            path.append(part)
        elif index == len(loc) - 1:
            path.append(part)
    return tuple(path)


def value_at(data: object, path: DataPath) -> object:
    """The value at `path` (which must exist)."""
    for part in path:
        data = data[part]  # type: ignore[index]
    return data


def dotted(path: DataPath) -> str:
    """A data path as written in messages: ``route.waypoints[1].lat_deg``."""
    text = ""
    for part in path:
        text += f"[{part}]" if isinstance(part, int) else (f".{part}" if text else str(part))
    return text


def short(value: object) -> str:
    """`repr` of a value, cut to 40 characters."""
    text = repr(value)
    return text if len(text) <= 40 else text[:37] + "..."


def fields_at(model: type[BaseModel], loc: tuple[str | int, ...]) -> list[str]:
    """Field names of the model(s) at a pydantic error location, for "did you mean" hints."""
    models = [m for m in _members(_walk(model, loc)[1]) if isinstance(m, type) and issubclass(m, BaseModel)]
    return list(dict.fromkeys(name for m in models for name in m.model_fields))


def _walk(model: type[BaseModel], loc: tuple[str | int, ...]) -> tuple[list[bool], list[object]]:
    """Follow `loc` through the model's annotations: which parts are union tags, and where it ends.

    A location steps into a field, a list item or dict value (an index or key), or a member of a
    union of models (the member's tag or class name, which pydantic puts in the location).
    """
    tags: list[bool] = []
    current: list[object] = [model]
    for part in loc:
        members = _members(current)
        models = [m for m in members if isinstance(m, type) and issubclass(m, BaseModel)]
        if len(members) > 1 and models:
            chosen = [m for m in models if _has_tag(m, part) or m.__name__ == part]
            tags.append(bool(chosen))
            if chosen:
                current = list(chosen)
                continue
        else:
            tags.append(False)
        following: list[object] = []
        for annotation in members:
            if isinstance(annotation, type) and issubclass(annotation, BaseModel):
                if part in annotation.model_fields:
                    following.append(annotation.model_fields[str(part)].annotation)
            elif get_origin(annotation) in (list, dict, tuple):
                following.append(get_args(annotation)[-1])
        current = following
    return tags, current


def _members(annotations: list[object]) -> list[object]:
    """The annotations with `Annotated` and `Optional` unwrapped and unions split into their members."""
    flat: list[object] = []
    for annotation in annotations:
        origin = get_origin(annotation)
        if origin is typing.Annotated:
            flat.extend(_members([get_args(annotation)[0]]))
        elif origin in (typing.Union, types.UnionType):
            flat.extend(_members(list(get_args(annotation))))
        elif annotation is not type(None):
            flat.append(annotation)
    return flat


def _has_tag(model: type[BaseModel], tag: object) -> bool:
    """True when a `Literal` field of the model allows `tag` (the model is that union member)."""
    return any(
        get_origin(field.annotation) is Literal and tag in get_args(field.annotation)
        for field in model.model_fields.values()
    )
