"""BehaviorTree.CPP v4 XML (what Groot2 opens and saves) to and from the mission tree format.

```
<root BTCPP_format="4" main_tree_to_execute="encinitas_low">
  <BehaviorTree ID="encinitas_low">
    <selector name="Mission" memory="false"> ... </selector>
  </BehaviorTree>
  <TreeNodesModel>
    <Action ID="go_to_waypoint"><input_port name="arrival_radius_m" type="double" default="20.0">...
```
A node's element is its bt_nav `type` (lower snake case, so it never collides with BehaviorTree.CPP's
built-in `Sequence`, `Fallback`, ...), its `name` and parameters are attributes, and the
TreeNodesModel declares every registered node type with one input port per parameter and one port per
blackboard key its behaviours read or write. Values follow BehaviorTree.CPP's conventions
(`bt_nav.missions.groot_ports`): `20.0`, `true`, `fast`, `{/mission/state}` for a blackboard reference,
`json:...` for lists, mappings and a null that is not the default. Reading turns the XML into the same
plain data a YAML file holds, with element lines, and hands it to the mission loader, so an imported tree
is checked exactly as a YAML one is; BehaviorTree.CPP's own node types (`Fallback`, ...) are refused with
the bt_nav node that does the same. Parsing uses expat through `xml.etree` with document types refused
(no entity expansion, no external entities).
"""

from __future__ import annotations

import re
import xml.etree.ElementTree as ET
from pathlib import Path
from typing import Any, Literal, get_args, get_origin
from xml.parsers import expat

from pydantic.fields import FieldInfo

from bt_nav.errors import ConfigError, LocatedProblem, SourceLocation, TreeLoadError
from bt_nav.missions.groot_ports import PortTextError, blackboard_ports, port_text, port_value
from bt_nav.missions.loader import load_tree
from bt_nav.missions.registry import NodeKind, NodeType, Registry, default_registry
from bt_nav.missions.schema import NodeSpec
from bt_nav.missions.yaml_source import MAX_BYTES, MAX_DEPTH, DataPath, SourceDocument

FORMAT_VERSION = "4"
"""The `BTCPP_format` written and the only one read."""
MODEL_TAGS: dict[NodeKind, str] = {
    NodeKind.LEAF: "Action",
    NodeKind.DECORATOR: "Decorator",
    NodeKind.COMPOSITE: "Control",
}
"""The TreeNodesModel element of each node kind (bt_nav has no RUNNING-free `Condition` contract)."""
_EXPLICIT_TAGS = frozenset({*MODEL_TAGS.values(), "Condition"})
_PORT_TYPES: dict[object, str] = {float: "double", int: "int", bool: "bool", str: "std::string"}
_BTCPP_NODES = {
    "Sequence": 'sequence with memory="true"',
    "ReactiveSequence": 'sequence with memory="false"',
    "Fallback": 'selector with memory="true"',
    "ReactiveFallback": 'selector with memory="false"',
    "Parallel": "parallel",
    "Inverter": "inverter",
    "ForceSuccess": "failure_is_success",
    "ForceFailure": "success_is_failure",
    "RetryUntilSuccessful": "retry (num_failures)",
    "Repeat": "repeat (num_success)",
    "Timeout": "timeout (duration_s, in seconds)",
    "RunOnce": "one_shot",
}
"""BehaviorTree.CPP's built-in node types that have a bt_nav equivalent, and that equivalent."""
_FLOW = {"input_port": "read", "output_port": "written", "inout_port": "read and written"}
"""What each port direction says about a blackboard key."""
_NOT_IN_IDS = re.compile(r"[\x00-\x20\x7f<>&\"'/\\:*?|.]")
"""Characters BehaviorTree.CPP refuses in model and tree IDs: control characters, space, and <>&"'/\\:*?|."""
_NOT_XML = re.compile("[^\t\n\r\x20-\ud7ff\ue000-\ufffd\U00010000-\U0010ffff]")
"""A character no XML 1.0 document may hold, even escaped."""


# --------------------------------------------------------------------------------------------------
# writing


def export_groot2(spec: NodeSpec, tree_name: str, registry: Registry | None = None) -> str:
    """A BehaviorTree.CPP v4 document holding `spec` as one tree, with the registry's node models.

    Args:
        spec: The validated tree (includes inlined); parameters are written as the file gave them.
        tree_name: The tree's name (a mission's or file's); its `BehaviorTree` ID is `tree_id(tree_name)`.
        registry: The node types to declare in TreeNodesModel (default: bt_nav's and plugins').

    Returns:
        The XML text, indented, with an XML declaration.

    Raises:
        ConfigError: A name or value holds a character XML cannot carry (a control character).
    """
    registry = registry or default_registry()
    main = tree_id(tree_name, registry)
    root = ET.Element("root", {"BTCPP_format": FORMAT_VERSION, "main_tree_to_execute": main})
    behavior_tree = ET.SubElement(root, "BehaviorTree", {"ID": main})
    behavior_tree.append(_node_element(spec))
    root.append(tree_nodes_model(registry))
    ET.indent(root)
    return '<?xml version="1.0" encoding="UTF-8"?>\n' + ET.tostring(root, encoding="unicode") + "\n"


def tree_id(name: str, registry: Registry) -> str:
    """A `BehaviorTree` ID BehaviorTree.CPP accepts: forbidden characters as `_`, never a node type's ID."""
    candidate = _NOT_IN_IDS.sub("_", name) or "tree"
    return f"{candidate}_tree" if candidate in {*registry.names(), "root", "Root"} else candidate


def _node_element(spec: NodeSpec) -> ET.Element:
    """A node as an element: its parameters as written, but a null that is the default left out."""
    fields = spec.node_type.params.model_fields
    attributes = {"name": spec.name}
    attributes.update(
        {
            key: port_text(value)
            for key, value in spec.params.model_dump(mode="json", exclude_unset=True).items()
            if value is not None or fields[key].default is not None
        }
    )
    for key, text in attributes.items():
        unwritable = _NOT_XML.search(text)
        if unwritable is not None:
            code = f"U+{ord(unwritable.group()):04X}"
            raise ConfigError(f"node '{spec.name}': `{key}` holds {code}, which XML 1.0 cannot carry")
    element = ET.Element(spec.type, attributes)
    element.extend(_node_element(child) for child in spec.children)
    return element


def tree_nodes_model(registry: Registry) -> ET.Element:
    """The TreeNodesModel element: every node type, its kind, an input port per parameter, and its data flow.

    The data flow is a port per blackboard key its behaviours declare (`groot_ports.blackboard_ports`).
    """
    model = ET.Element("TreeNodesModel")
    for node_type in registry:
        entry = ET.SubElement(model, MODEL_TAGS[node_type.kind], {"ID": node_type.name})
        for name, field in node_type.params.model_fields.items():
            entry.append(_input_port(name, field))
        for port in blackboard_ports(node_type):
            element = ET.SubElement(entry, port.direction, {"name": port.name, "default": port.text})
            element.text = f"Blackboard {port.key} ({_FLOW[port.direction]}); bt_nav does not remap it."
    return model


def _input_port(name: str, field: FieldInfo) -> ET.Element:
    attributes = {"name": name}
    nullable = _is_optional(field.annotation) and field.default is not None  # null goes out as json:null
    port_type = None if nullable else _port_type(field.annotation)
    if port_type is not None:
        attributes["type"] = port_type
    if not field.is_required() and field.default is not None:
        attributes["default"] = port_text(field.get_default(call_default_factory=True))
    port = ET.Element("input_port", attributes)
    choices = _choices(field.annotation)
    port.text = (field.description or "") + (f" One of: {', '.join(choices)}." if choices else "")
    port.text += " Null is json:null." if nullable else ""
    return port


def _port_type(annotation: object) -> str | None:
    """BehaviorTree.CPP's name for a parameter's type (None for mappings and references: any type)."""
    options = (
        [arg for arg in get_args(annotation) if arg is not type(None)] if _is_optional(annotation) else []
    )
    annotation = options[0] if len(options) == 1 else annotation
    if get_origin(annotation) is Literal:
        return "std::string"
    if get_origin(annotation) is list and get_args(annotation)[0] in _PORT_TYPES:
        return f"std::vector<{_PORT_TYPES[get_args(annotation)[0]]}>"
    return _PORT_TYPES.get(annotation)


def _is_optional(annotation: object) -> bool:
    return type(None) in get_args(annotation)


def _choices(annotation: object) -> list[str]:
    for candidate in (annotation, *get_args(annotation)):
        if get_origin(candidate) is Literal:
            return [str(choice) for choice in get_args(candidate)]
    return []


# --------------------------------------------------------------------------------------------------
# reading


def import_groot2(path: str | Path, registry: Registry | None = None) -> NodeSpec:
    """Load the main tree of a BehaviorTree.CPP v4 file as a validated bt_nav tree.

    Args:
        path: The XML file (`SubTree` references to its other trees are inlined).
        registry: The node types allowed (default: bt_nav's and installed plugins').

    Returns:
        The tree, checked exactly as a YAML file's is.

    Raises:
        TreeLoadError: Unreadable or malformed XML, a document type, a file that is not BehaviorTree.CPP
            v4, or any problem the mission loader finds; each with file:line:column.
    """
    path = Path(path)
    registry = registry or default_registry()
    try:
        with path.open("rb") as stream:
            raw = stream.read(MAX_BYTES + 1)
    except OSError as error:
        raise _error(str(path), 1, 1, f"cannot read file: {error.strerror or error}") from None
    if len(raw) > MAX_BYTES:
        raise _error(str(path), 1, 1, f"file is larger than the {MAX_BYTES // 1024} KiB limit")
    document = groot2_document(raw, str(path), registry)
    return load_tree(path, registry=registry, document=document)


def groot2_document(raw: bytes, display_path: str, registry: Registry) -> SourceDocument:
    """The main tree of BehaviorTree.CPP v4 XML as a subtree document (`tree:`), with element locations.

    Raises:
        TreeLoadError: The XML is malformed, has a document type, or is not a BehaviorTree.CPP v4 file.
    """
    root, lines = _parse(raw, display_path)
    return _Converter(display_path, lines, registry).document(root)


class _RefusedDoctype(Exception):
    """A document type declaration: refused, so no entity is ever declared or expanded."""


def _parse(raw: bytes, display_path: str) -> tuple[ET.Element, dict[ET.Element, tuple[int, int]]]:
    """Parse with expat into an ElementTree, remembering each element's line and column (1-based)."""
    parser = expat.ParserCreate()
    parser.SetParamEntityParsing(expat.XML_PARAM_ENTITY_PARSING_NEVER)
    builder = ET.TreeBuilder()
    lines: dict[ET.Element, tuple[int, int]] = {}

    def start(tag: str, attributes: dict[str, str]) -> None:
        lines[builder.start(tag, attributes)] = (parser.CurrentLineNumber, parser.CurrentColumnNumber + 1)

    def refuse(*_: object) -> None:
        raise _RefusedDoctype(parser.CurrentLineNumber, parser.CurrentColumnNumber + 1)

    parser.StartElementHandler = start
    parser.EndElementHandler = builder.end
    parser.CharacterDataHandler = builder.data
    parser.StartDoctypeDeclHandler = refuse
    parser.EntityDeclHandler = refuse
    try:
        parser.Parse(raw, True)
    except expat.ExpatError as error:
        message = f"malformed XML: {expat.ErrorString(error.code)}"
        raise _error(display_path, error.lineno, error.offset + 1, message) from None
    except _RefusedDoctype as refused:
        line, column = refused.args
        raise _error(
            display_path, line, column, "document type declarations (DTDs, entities) are refused"
        ) from None
    return builder.close(), lines


class _Converter:
    """XML elements -> the plain data and value locations of a subtree file."""

    def __init__(
        self, display_path: str, lines: dict[ET.Element, tuple[int, int]], registry: Registry
    ) -> None:
        self.display_path = display_path
        self.lines = lines
        self.registry = registry
        self.marks: dict[DataPath, SourceLocation] = {}
        self.trees: dict[str, ET.Element] = {}
        self.open_trees: list[str] = []

    def at(self, element: ET.Element) -> SourceLocation:
        line, column = self.lines[element]
        return SourceLocation(self.display_path, line, column)

    def fail(self, element: ET.Element, message: str) -> TreeLoadError:
        return TreeLoadError([LocatedProblem(self.at(element), message)])

    def document(self, root: ET.Element) -> SourceDocument:
        if root.tag != "root":
            raise self.fail(
                root, f'Expected a BehaviorTree.CPP file: <root BTCPP_format="4">, actually: <{root.tag}>'
            )
        version = root.get("BTCPP_format")
        if version != FORMAT_VERSION:
            shown = "none" if version is None else f'"{version}"'
            raise self.fail(root, f'Expected BTCPP_format="4" (BehaviorTree.CPP v4), actually: {shown}')
        for child in root:
            if child.tag == "BehaviorTree":
                self.trees[child.get("ID", "")] = child
            elif child.tag != "TreeNodesModel":  # the model documents node types; the registry defines them
                raise self.fail(
                    child, f"unsupported element <{child.tag}>; expected <BehaviorTree> or <TreeNodesModel>"
                )
        main = self.main_tree(root)
        self.marks[()] = self.at(root)
        data = {"tree": self.tree_root(main, ("tree",))}
        return SourceDocument(self.display_path, data, self.marks, dict(self.marks))

    def main_tree(self, root: ET.Element) -> ET.Element:
        wanted = root.get("main_tree_to_execute")
        if wanted is not None:
            if wanted not in self.trees:
                known = ", ".join(f"'{name}'" for name in self.trees) or "none"
                raise self.fail(
                    root, f"main_tree_to_execute names no BehaviorTree '{wanted}'; known: {known}"
                )
            return self.trees[wanted]
        if len(self.trees) != 1:
            raise self.fail(
                root, f"{len(self.trees)} BehaviorTrees and no main_tree_to_execute: name the main one"
            )
        return next(iter(self.trees.values()))

    def tree_root(self, behavior_tree: ET.Element, path: DataPath) -> dict[str, object]:
        nodes = list(behavior_tree)
        if len(nodes) != 1:
            raise self.fail(
                behavior_tree, f"a BehaviorTree holds exactly one root node, actually: {len(nodes)}"
            )
        self.open_trees.append(behavior_tree.get("ID", ""))
        try:
            return self.node(nodes[0], path)
        finally:
            self.open_trees.pop()

    def node(self, element: ET.Element, path: DataPath) -> dict[str, object]:
        if len(path) > MAX_DEPTH:
            raise self.fail(element, f"the tree nests deeper than {MAX_DEPTH} levels")
        if element.tag == "SubTree":
            return self.subtree(element, path)
        if (element.text or "").strip() or any((child.tail or "").strip() for child in element):
            raise self.fail(
                element, f"unexpected text inside <{element.tag}>: nodes hold only attributes and nodes"
            )
        attributes = dict(element.attrib)
        type_name = attributes.pop("ID", "") if element.tag in _EXPLICIT_TAGS else element.tag
        node_type: NodeType[Any] | None = self.registry.get(type_name)
        if node_type is None and type_name in _BTCPP_NODES:
            hint = f"did you mean {_BTCPP_NODES[type_name]}?"
            raise self.fail(element, f"'{type_name}' is BehaviorTree.CPP's node type, not bt_nav's ({hint})")
        self.marks[path] = self.at(element)
        data: dict[str, object] = {"type": type_name}
        flow = {port.name: port for port in blackboard_ports(node_type)} if node_type is not None else {}
        for key, text in attributes.items():
            if key in flow:  # the node type's data flow, which bt_nav does not remap
                if text.strip(" ") != flow[key].text:
                    raise self.fail(
                        element,
                        f"'{key}' is blackboard key {flow[key].key}, which bt_nav does not remap: "
                        f'write {key}="{flow[key].text}" or leave it out, actually: {text!r}',
                    )
                continue
            data[key] = text if key == "name" else self.port(element, key, text)
            self.marks[(*path, key)] = self.at(element)
        children = list(element)
        if node_type is not None and node_type.kind is NodeKind.DECORATOR and len(children) == 1:
            data["child"] = self.node(children[0], (*path, "child"))
        elif children:
            data["children"] = [self.node(child, (*path, "children", i)) for i, child in enumerate(children)]
        return data

    def port(self, element: ET.Element, key: str, text: str) -> object:
        """A parameter's value from its attribute's text (`groot_ports.port_value`), located on error."""
        try:
            return port_value(text)
        except PortTextError as error:
            raise self.fail(element, f"'{key}': {error}") from None

    def subtree(self, element: ET.Element, path: DataPath) -> dict[str, object]:
        """Inline the BehaviorTree a `<SubTree ID=...>` names (renamed by its `name`)."""
        tree_id = element.get("ID")
        extra = sorted(set(element.attrib) - {"ID", "name"})
        if extra:
            raise self.fail(element, f"SubTree port remapping is not supported: {', '.join(extra)}")
        if tree_id not in self.trees:
            known = ", ".join(f"'{name}'" for name in self.trees)
            raise self.fail(element, f"SubTree names no BehaviorTree '{tree_id}'; known: {known}")
        if tree_id in self.open_trees:
            raise self.fail(element, f"SubTree cycle: {' -> '.join([*self.open_trees, tree_id])}")
        data = self.tree_root(self.trees[tree_id], path)
        if "name" in element.attrib:
            data["name"] = element.attrib["name"]
        return data


def _error(display_path: str, line: int, column: int, message: str) -> TreeLoadError:
    return TreeLoadError([LocatedProblem(SourceLocation(display_path, line, column), message)])
