"""Check one file's tree node by node against the registry, each problem located in the file.

Shape (children of leaves, decorators and composites), parameters, blackboard references and includes.

`bt_nav.missions.loader` runs a `TreeWalker` over every file it reads (the mission file and each
subtree file it includes); the walker adds problems to the load's session rather than raising.
"""

from __future__ import annotations

import dataclasses
import os
import re
from pathlib import Path
from typing import Any, Protocol, TypeVar

from pydantic import BaseModel, ValidationError

from bt_nav.errors import LocatedProblem, SourceLocation, did_you_mean
from bt_nav.missions.located_validation import (
    DataPath,
    Subject,
    doc_path,
    dotted,
    item_problem,
    short,
    value_at,
)
from bt_nav.missions.registry import SUBTREE, BlackboardRef, NodeKind, NodeType, Registry
from bt_nav.missions.schema import NodeSpec
from bt_nav.missions.yaml_source import SourceDocument

M = TypeVar("M", bound=BaseModel)
_BLACKBOARD_KEY = re.compile(r"(/[A-Za-z_][A-Za-z0-9_]*)+")
_STRUCTURE_KEYS = frozenset({"type", "name", "children", "child"})
_SUBTREE_KEYS = ("file", "name", "type")


class LoadSession(Protocol):
    """What a walker needs of the load it is part of."""

    root: Path
    registry: Registry
    problems: list[LocatedProblem]
    open_files: list[Path]

    def add(self, location: SourceLocation, message: str) -> None:
        """Record a problem."""

    def include(self, display_path: str, resolved: Path) -> NodeSpec | None:
        """The tree of an included subtree file, or None when it has problems (recorded)."""


def kind_of(value: object) -> str:
    """What a value is, as messages name it: "a mapping", "text", "a number (3)", ..."""
    names = {dict: "a mapping", list: "a list", str: "text", bool: "a boolean", type(None): "nothing"}
    return names.get(type(value), f"a number ({value!r})")


def validate(
    problems: list[LocatedProblem],
    doc: SourceDocument,
    model: type[M],
    data: object,
    base: DataPath,
    subject: Subject,
) -> M | None:
    """Validate `data` (found at `base`) with `model`; add one located problem per error to `problems`.

    A parameter that does not take a blackboard reference (`{bb: ...}`) is told so in those words.
    """
    try:
        return model.model_validate(data)
    except ValidationError as error:
        for item in error.errors(include_url=False):
            if isinstance(item.get("input"), BlackboardRef) and item["type"] != "extra_forbidden":
                path = doc_path(doc.data, base, item["loc"], model)
                name = dotted(path[len(base) :])
                message = f"{subject.noun} '{name}'{subject.owner} does not take a blackboard reference"
                problems.append(LocatedProblem(doc.location(path), message))
                continue
            problem = item_problem(doc, model, base, item, subject)
            if problem is not None:
                problems.append(problem)
        return None


class TreeWalker:
    """Check and build the `NodeSpec`s of one file's tree."""

    def __init__(self, session: LoadSession, doc: SourceDocument, resolved: Path) -> None:
        self.session = session
        self.doc = doc
        self.resolved = resolved

    def problem(self, path: DataPath, message: str, *, key: bool = False) -> None:
        if not self.doc.is_flagged(path):
            self.session.add(self.doc.location(path, key=key), message)

    def node(self, path: DataPath) -> NodeSpec | None:
        raw = value_at(self.doc.data, path)
        if not isinstance(raw, dict):
            self.problem(path, f"Expected a node (a mapping with `type`), actually: {kind_of(raw)}")
            return None
        type_name = raw.get("type")
        if not isinstance(type_name, str):
            known = ", ".join(self.session.registry.names())
            self.problem(
                path if type_name is None else (*path, "type"), f"node needs a `type`; known: {known}"
            )
            return None
        if type_name == SUBTREE:
            return self.subtree(path, raw)
        node_type = self.session.registry.get(type_name)
        if node_type is None:
            hint = self.session.registry.suggest(type_name)
            self.problem((*path, "type"), f"unknown node type '{type_name}'{hint}")
            self.children(path, raw, None)
            return None
        name = self.name(path, raw, node_type.default_name)
        children = self.children(path, raw, node_type)
        params = self.params(path, raw, node_type)
        if name is None or children is None or params is None:
            return None
        if node_type.check_children is not None:
            problem = node_type.check_children(params, [child.name for child in children])
            if problem is not None:
                self.problem(path, problem)
                return None
        return NodeSpec(node_type, name, params, tuple(children), self.doc.location(path))

    def name(self, path: DataPath, raw: dict[str, object], default: str) -> str | None:
        name = raw.get("name", default)
        if not isinstance(name, str) or not name.strip():
            self.problem((*path, "name"), f"Expected `name` to be non-empty text, actually: {short(name)}")
            return None
        return name

    def children(
        self, path: DataPath, raw: dict[str, object], node_type: NodeType[Any] | None
    ) -> list[NodeSpec] | None:
        """The built children, after checking that their number fits the node's kind."""
        shape_ok = node_type is None or self.shape(path, raw, node_type)
        child_paths: list[DataPath] = []
        if isinstance(raw.get("children"), list):
            child_paths = [(*path, "children", i) for i in range(len(raw["children"]))]  # type: ignore[arg-type]
        elif "child" in raw:
            child_paths = [(*path, "child")]
        built = [self.node(child_path) for child_path in child_paths]
        if not shape_ok or any(child is None for child in built):
            return None
        return [child for child in built if child is not None]

    def shape(self, path: DataPath, raw: dict[str, object], node_type: NodeType[Any]) -> bool:
        """Check `child` / `children` against the node's kind; True when they fit."""
        what, kind = f"'{node_type.name}'", node_type.kind
        children = raw.get("children")
        if kind is NodeKind.LEAF:
            for key in ("children", "child"):
                if key in raw:
                    self.problem((*path, key), f"leaf {what} takes no `{key}`", key=True)
            return not ({"children", "child"} & raw.keys())
        if kind is NodeKind.DECORATOR:
            if "children" in raw:
                count = len(children) if isinstance(children, list) else "not a list"
                self.problem(
                    (*path, "children"),
                    f"decorator {what} takes exactly one `child`, not `children` ({count})",
                    key=True,
                )
                return False
            if "child" not in raw:
                self.problem(path, f"decorator {what} needs exactly one `child`, got none")
                return False
            return True
        if "child" in raw:
            self.problem(
                (*path, "child"), f"composite {what} takes `children` (a list), not `child`", key=True
            )
            return False
        if not isinstance(children, list) or not children:
            where = (*path, "children") if "children" in raw else path
            self.problem(where, f"composite {what} needs `children`: a list of at least one node")
            return False
        return True

    def params(self, path: DataPath, raw: dict[str, object], node_type: NodeType[Any]) -> BaseModel | None:
        values = {key: value for key, value in raw.items() if key not in _STRUCTURE_KEYS}
        resolved = {key: self.references(value, (*path, key)) for key, value in values.items()}
        if any(value is _BAD_REFERENCE for value in resolved.values()):
            return None
        subject = Subject("parameter", f" for '{node_type.name}'")
        return validate(self.session.problems, self.doc, node_type.params, resolved, path, subject)

    def references(self, value: object, path: DataPath) -> object:
        """`value` with every `{bb: /key}` mapping replaced by a `BlackboardRef`."""
        if isinstance(value, list):
            items = [self.references(item, (*path, i)) for i, item in enumerate(value)]
            return _BAD_REFERENCE if _BAD_REFERENCE in items else items
        if not isinstance(value, dict):
            return value
        if "bb" not in value:
            entries = {key: self.references(item, (*path, key)) for key, item in value.items()}
            return _BAD_REFERENCE if _BAD_REFERENCE in entries.values() else entries
        key = value["bb"]
        if set(value) != {"bb"} or not isinstance(key, str) or not _BLACKBOARD_KEY.fullmatch(key):
            shown = short(key) if set(value) == {"bb"} else "extra keys beside `bb`"
            self.problem(path, f"malformed blackboard reference ({shown}): write {{bb: /namespace/key}}")
            return _BAD_REFERENCE
        return BlackboardRef(bb=key)

    def subtree(self, path: DataPath, raw: dict[str, object]) -> NodeSpec | None:
        """Inline the tree of the file a `subtree` node names, renamed by its `name` if given."""
        for key in raw:
            if key not in _SUBTREE_KEYS:
                hint = did_you_mean(key, _SUBTREE_KEYS)
                self.problem(
                    (*path, key), f"unknown key '{key}' for 'subtree'{hint}; known: 'file', 'name'", key=True
                )
        file_value = raw.get("file")
        if not isinstance(file_value, str) or not file_value:
            self.problem(
                path if "file" not in raw else (*path, "file"),
                "'subtree' needs `file`: a path relative to this file",
            )
            return None
        name = self.name(path, raw, "subtree") if "name" in raw else None
        spec = self.included(path, file_value)
        if spec is None or ("name" in raw and name is None):
            return None
        return dataclasses.replace(spec, name=name) if name is not None else spec

    def included(self, path: DataPath, file_value: str) -> NodeSpec | None:
        relative = Path(file_value)
        target = resolve_path(self.resolved.parent / relative)
        root, where = self.session.root, (*path, "file")
        if target is None:
            self.problem(where, f"include '{file_value}' is a symbolic link loop or not a valid path")
        elif relative.is_absolute() or not target.is_relative_to(root):
            self.problem(where, f"include '{file_value}' is outside the trees' root folder")
        elif target in self.session.open_files:
            cycle = [*self.session.open_files[self.session.open_files.index(target) :], target]
            chain = " -> ".join(str(p.relative_to(root)) for p in cycle)
            self.problem(where, f"include cycle: {chain}")
        elif not target.is_file():
            self.problem(where, f"include '{file_value}' not found")
        else:
            display = os.path.normpath(Path(self.doc.display_path).parent / relative)
            return self.session.include(display, target)
        return None


def resolve_path(path: Path) -> Path | None:
    """The absolute path with every symbolic link followed; None when the links loop or it holds NUL."""
    try:
        return path.resolve()
    except (OSError, RuntimeError, ValueError):  # a symlink loop (RuntimeError before 3.13), a NUL byte
        return None


class _BadReference:
    """Marks a malformed blackboard reference, already reported."""


_BAD_REFERENCE = _BadReference()
