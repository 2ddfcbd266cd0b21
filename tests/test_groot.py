"""Groot2 interchange: BehaviorTree.CPP v4 XML out of every mission and back to the same tree."""

from __future__ import annotations

import json
import re
import xml.etree.ElementTree as ET
from pathlib import Path
from typing import Any

import py_trees
import pytest
import typer
from hypothesis import given, settings
from hypothesis import strategies as st
from pydantic import Field
from pydantic_core import PydanticUndefined
from typer.testing import CliRunner

from bt_nav.cli.tree import register
from bt_nav.errors import ConfigError, SourceLocation, TreeLoadError
from bt_nav.missions import (
    BlackboardRef,
    BuildContext,
    NodeKind,
    NodeSpec,
    NodeType,
    Registry,
    builtin_registry,
    default_registry,
    dump_tree,
    load_tree,
)
from bt_nav.missions.groot import (
    MODEL_TAGS,
    export_groot2,
    groot2_document,
    import_groot2,
)
from bt_nav.missions.groot_ports import port_text, port_value
from bt_nav.missions.registry import Params

ROOT = Path(__file__).parents[1]
TREES = ROOT / "trees"
SHIPPED = sorted(TREES.rglob("*.yaml"))


def invoke(*args: str) -> tuple[int, str, str]:
    app = typer.Typer()
    register(app)
    result = CliRunner().invoke(app, list(args))
    return result.exit_code, result.stdout, result.stderr


def shape(spec: NodeSpec) -> tuple[Any, ...]:
    """A tree's resolved form: type, name, parameters as given and as resolved, children."""
    return (
        spec.type,
        spec.name,
        spec.params.model_dump(exclude_unset=True),
        spec.params,
        tuple(shape(child) for child in spec.children),
    )


def test_export_of_encinitas_low_is_btcpp_v4_with_every_node_type_modelled() -> None:
    code, out, err = invoke("tree", "export", str(TREES / "encinitas_low.yaml"), "--format", "groot2")
    assert (code, err) == (0, "")
    root = ET.fromstring(out.encode())
    assert root.tag == "root" and root.get("BTCPP_format") == "4"
    (tree,) = root.findall("BehaviorTree")
    assert tree.get("ID") == root.get("main_tree_to_execute") == "encinitas_low"
    assert len(tree) == 1 and tree[0].tag == "selector" and tree[0].get("name") == "Mission"
    registry = default_registry()
    models = {entry.get("ID"): entry for entry in root.find("TreeNodesModel") or []}
    assert set(models) == {node_type.name for node_type in registry}
    for node_type in registry:
        entry = models[node_type.name]
        assert entry.tag == MODEL_TAGS[node_type.kind]
        ports = {port.get("name"): port for port in entry.findall("input_port")}
        assert list(ports)[: len(node_type.params.model_fields)] == list(node_type.params.model_fields)
        for name, field in node_type.params.model_fields.items():
            default = ports[name].get("default")
            if field.default in (PydanticUndefined, None):
                assert default is None
            else:
                assert port_value(default or "") == field.default
    used = {element.tag for element in tree.iter()} - {"BehaviorTree"}
    assert used <= set(models) and "go_to_waypoint" in used
    go_to = tree.find(".//go_to_waypoint")
    assert go_to is not None and go_to.attrib == {"name": "GoToWaypoint", "arrival_radius_m": "20.0",
                                                  "throttle": "fast"}  # fmt: skip


FORBIDDEN_IN_NAMES = set(" \t\n\r<>&\"'/\\:*?|.")
RESERVED_PORTS = {"name", "ID", "_autoremap", "_skipIf", "_successIf", "_failureIf", "_while", "_onSuccess",
                  "_onFailure", "_onHalted", "_post"}  # fmt: skip
CHILDREN = {"Action": (0, 0), "Condition": (0, 0), "Decorator": (1, 1), "Control": (1, None)}
PORT_TAGS = ("input_port", "output_port", "inout_port")
BLACKBOARD_KEY = re.compile(r"(/[A-Za-z_][A-Za-z0-9_]*)+")


def model_name_ok(name: str) -> bool:
    return bool(name) and name not in ("root", "Root") and not set(name) & FORBIDDEN_IN_NAMES


def port_name_ok(name: str) -> bool:
    return name[:1].isalpha() and not set(name) & FORBIDDEN_IN_NAMES and name not in RESERVED_PORTS


def btcpp_problems(text: str) -> list[str]:
    """BehaviorTree.CPP 4.10's own checks of a file (VerifyXML, port and model names), restated."""
    root = ET.fromstring(text.encode())
    problems: list[str] = []
    if root.tag != "root" or root.get("BTCPP_format") != "4":
        problems.append('not <root BTCPP_format="4">')
    model_roots = root.findall("TreeNodesModel")
    if len(model_roots) != 1:
        problems.append(f"{len(model_roots)} TreeNodesModel elements")
    models: dict[str, tuple[str, set[str]]] = {}
    for model in model_roots[0] if model_roots else []:
        ports = {port.get("name", "") for port in model if port.tag in PORT_TAGS}
        if model.tag not in CHILDREN or not model_name_ok(model.get("ID", "")):
            problems.append(f"bad model <{model.tag} ID={model.get('ID')!r}>")
        problems += [f"bad port name {port!r}" for port in ports if not port_name_ok(port)]
        models[model.get("ID", "")] = (model.tag, ports)
    trees = root.findall("BehaviorTree")
    if root.get("main_tree_to_execute") not in {tree.get("ID") for tree in trees}:
        problems.append("main_tree_to_execute names no BehaviorTree")
    for tree in trees:
        tree_id = tree.get("ID", "")
        if not model_name_ok(tree_id) or tree_id in models or len(tree) != 1:
            problems.append(f"bad BehaviorTree {tree_id!r} ({len(tree)} children)")
        for node in tree.iter():
            if node is tree:
                continue
            if node.tag not in models:
                problems.append(f"Node not recognized: {node.tag}")
                continue
            kind, ports = models[node.tag]
            low, high = CHILDREN[kind]
            if len(node) < low or (high is not None and len(node) > high):
                problems.append(f"{node.tag} ({kind}) has {len(node)} children")
            problems += [
                f"{node.tag}: no port {key!r}" for key in node.attrib if key != "name" and key not in ports
            ]
    return problems


@pytest.mark.parametrize("path", SHIPPED, ids=[str(p.relative_to(TREES)) for p in SHIPPED])
def test_every_shipped_tree_exports_as_btcpp_accepts_it(path: Path) -> None:
    assert btcpp_problems(export_groot2(load_tree(path), path.stem)) == []


def test_tree_ids_are_ones_btcpp_accepts() -> None:
    spec = load_tree(TREES / "subtrees" / "reflex.yaml")
    for name, expected in [
        ("my tree.v2", "my_tree_v2"),
        ("stop", "stop_tree"),
        ("root", "root_tree"),
        ("", "tree"),
    ]:
        root = ET.fromstring(export_groot2(spec, name).encode())
        assert root.get("main_tree_to_execute") == root[0].get("ID") == expected
        assert btcpp_problems(export_groot2(spec, name)) == []


@pytest.mark.parametrize("path", SHIPPED, ids=[str(p.relative_to(TREES)) for p in SHIPPED])
def test_every_shipped_tree_round_trips_through_xml(path: Path, tmp_path: Path) -> None:
    original = load_tree(path)
    xml_file = tmp_path / "tree.xml"
    xml_file.write_text(export_groot2(original, path.stem))
    imported = import_groot2(xml_file)
    assert shape(imported) == shape(original)
    assert dump_tree(imported) == dump_tree(original)


def test_cli_import_prints_the_yaml_of_an_exported_tree(tmp_path: Path) -> None:
    xml_file = tmp_path / "aldrich.xml"
    code, _, _ = invoke("tree", "export", str(TREES / "aldrich_high.yaml"), "-o", str(xml_file))
    assert code == 0
    code, out, err = invoke("tree", "import", str(xml_file))
    assert (code, err) == (0, "")
    assert out == dump_tree(load_tree(TREES / "aldrich_high.yaml"))


EVERY_VALUE_KIND = """\
tree:
  type: parallel
  name: Both
  policy: success_on_selected
  synchronise: false
  selected: [Drive]
  children:
    - type: timeout
      name: Drive
      duration_s: 30
      child:
        type: retry
        num_failures: 2
        child:
          type: go_to_waypoint
          throttle: slow
          steering: {law: proportional, dead_band_deg: 4.0, gain_us_per_deg: 3.5}
    - type: one_shot
      policy: on_successful_completion
      child:
        type: avoid_obstacle
        escape_after_s: null
        reverse_s: 1.5
"""


def test_parameters_of_every_kind_round_trip(tmp_path: Path) -> None:
    yaml_file = tmp_path / "kinds.yaml"
    yaml_file.write_text(EVERY_VALUE_KIND)
    original = load_tree(yaml_file)
    xml_text = export_groot2(original, "kinds")
    assert 'steering="json:{&quot;law&quot;: &quot;proportional&quot;' in xml_text
    assert 'selected="json:[&quot;Drive&quot;]"' in xml_text and 'escape_after_s="json:null"' in xml_text
    assert btcpp_problems(xml_text) == [] and convention_problems(xml_text) == []
    (tmp_path / "kinds.xml").write_text(xml_text)
    assert shape(import_groot2(tmp_path / "kinds.xml")) == shape(original)


def convention_problems(text: str) -> list[str]:
    """Values BehaviorTree.CPP v4 would misread: its `convertFromString` and `isBlackboardPointer`, restated.

    Any value that is `{...}` once spaces are stripped is a blackboard entry, so it must hold a key; JSON
    goes only after `json:`; anything else is read by the port's type, so it holds no JSON but a number or
    boolean (a JSON `null`, list, mapping or quoted string would arrive as that text). Checked on the
    tree's node attributes and on the model's port defaults.
    """
    root = ET.fromstring(text.encode())
    nodes = [node for tree in root.findall("BehaviorTree") for node in tree.iter() if node is not tree]
    values = [(f"<{node.tag}> {key}", value) for node in nodes for key, value in node.attrib.items()]
    ports = [port for model in root.find("TreeNodesModel") or [] for port in model]
    values += [(f"port {port.get('name')}", port.get("default", "")) for port in ports]
    problems: list[str] = []
    for where, value in values:
        if where.endswith(" name") or not value:
            continue
        stripped = value.strip(" ")
        if value.startswith("json:"):
            try:
                json.loads(value[5:])
            except ValueError:
                problems.append(f"{where}: bad JSON after json: {value!r}")
        elif len(stripped) >= 3 and stripped[0] == "{" and stripped[-1] == "}":
            if not BLACKBOARD_KEY.fullmatch(stripped[1:-1]):
                problems.append(f"{where}: {value!r} reads as blackboard entry {stripped[1:-1]!r}")
        else:
            try:
                plain = json.loads(value)
            except ValueError:
                continue
            if not isinstance(plain, bool | int | float):
                problems.append(f"{where}: JSON {value!r} without json:")
    return problems


class ReadsKey(Params):
    """A plugin node's parameters: blackboard references, alone and inside JSON."""

    source: BlackboardRef = Field(description="Where to read.")
    more: list[BlackboardRef] = Field(default_factory=list, description="Further keys.")


def registry_reading_keys() -> Registry:
    def build(p: ReadsKey, name: str, _: Any, __: BuildContext) -> py_trees.behaviour.Behaviour:
        return py_trees.behaviours.CheckBlackboardVariableExists(name=name, variable_name=p.source.bb)

    registry = builtin_registry()
    registry.register(NodeType("reads_key", ReadsKey, build, NodeKind.LEAF, "ReadsKey", "Check a key."))
    return registry


def test_blackboard_references_go_out_as_btcpp_blackboard_entries_and_back(tmp_path: Path) -> None:
    registry = registry_reading_keys()
    yaml_file = tmp_path / "refs.yaml"
    yaml_file.write_text(
        "tree: {type: reads_key, source: {bb: /mission/state}, more: [{bb: /sensors/gps}]}\n"
    )
    original = load_tree(yaml_file, registry=registry)
    xml_text = export_groot2(original, "refs", registry)
    node = ET.fromstring(xml_text.encode()).find("BehaviorTree/reads_key")
    assert node is not None and node.get("source") == "{/mission/state}"
    assert node.get("more") == 'json:[{"bb": "/sensors/gps"}]'
    assert convention_problems(xml_text) == [] and btcpp_problems(xml_text) == []
    (tmp_path / "refs.xml").write_text(xml_text)
    assert shape(import_groot2(tmp_path / "refs.xml", registry)) == shape(original)


@pytest.mark.parametrize("path", SHIPPED, ids=[str(p.relative_to(TREES)) for p in SHIPPED])
def test_every_shipped_tree_follows_btcpp_value_conventions_and_declares_its_data_flow(path: Path) -> None:
    spec = load_tree(path)
    root = ET.fromstring(export_groot2(spec, path.stem).encode())
    assert convention_problems(export_groot2(spec, path.stem)) == []
    models = {model.get("ID"): model for model in root.find("TreeNodesModel") or []}
    declared = {
        (port.get("default") or "").strip("{}")
        for _, node in spec.walk()
        for port in models[node.type]
        if port.get("name") not in node.node_type.params.model_fields
    }
    built = spec.build()
    used = {
        key for node in built.iterate() for client in node.blackboards for key in client.read | client.write
    }
    assert used and declared == used  # every key the tree's behaviours read or write is a port
    go_to = {port.get("name"): (port.tag, port.get("default")) for port in models["go_to_waypoint"]}
    assert go_to["sensors_gps"] == ("input_port", "{/sensors/gps}")
    assert go_to["sensors_heading"] == ("input_port", "{/sensors/heading}")
    assert go_to["command_motor"] == ("output_port", "{/command/motor}")


@pytest.mark.parametrize(
    "value",
    ["fast", "20", "true", "null", '"quoted"', "", " x ", "{x y}", " {/a} ", "json:[1]", 20.0, 3, True, None,
     ["a"], {"k": 1.5}, {"bb": "/mission/state"}, {"bb": "not a key"}],
)  # fmt: skip
def test_port_text_reads_back_as_the_same_value(value: object) -> None:
    back = port_value(port_text(value))
    assert back == value and type(back) is type(value)


def write_xml(tmp_path: Path, body: str, header: str = '<root BTCPP_format="4">') -> Path:
    path = tmp_path / "tree.xml"
    path.write_text(f"{header}\n{body}\n</root>\n" if header else body)
    return path


def problems(path: Path) -> list[str]:
    with pytest.raises(TreeLoadError) as caught:
        import_groot2(path)
    return [str(problem) for problem in caught.value.problems]


BILLION_LAUGHS = """<?xml version="1.0"?>
<!DOCTYPE root [<!ENTITY a "aaaaaaaaaa"><!ENTITY b "&a;&a;&a;&a;&a;&a;&a;&a;&a;&a;">]>
<root BTCPP_format="4"><BehaviorTree ID="t"><stop name="&b;"/></BehaviorTree></root>
"""
EXTERNAL_ENTITY = """<?xml version="1.0"?>
<!DOCTYPE root SYSTEM "file:///etc/passwd">
<root BTCPP_format="4"><BehaviorTree ID="t"><stop/></BehaviorTree></root>
"""


@pytest.mark.parametrize(
    ("text", "expected"),
    [
        ('<root BTCPP_format="4">\n  <BehaviorTree ID="t">\n    <stop>\n</root>',
         "4:3: malformed XML: mismatched tag"),
        (BILLION_LAUGHS, "2:16: document type declarations (DTDs, entities) are refused"),
        (EXTERNAL_ENTITY, "2:43: document type declarations (DTDs, entities) are refused"),
        ('<root BTCPP_format="3"><BehaviorTree ID="t"><stop/></BehaviorTree></root>',
         '1:1: Expected BTCPP_format="4" (BehaviorTree.CPP v4), actually: "3"'),
        ('<root>\n<BehaviorTree ID="t"><stop/></BehaviorTree></root>',
         '1:1: Expected BTCPP_format="4" (BehaviorTree.CPP v4), actually: none'),
        ("<tree/>", '1:1: Expected a BehaviorTree.CPP file: <root BTCPP_format="4">, actually: <tree>'),
        ("\x00\x01binary", "1:1: malformed XML: not well-formed (invalid token)"),
    ],
    ids=["unclosed tag", "billion laughs", "external entity", "version 3", "no version", "not a root",
         "binary"],
)  # fmt: skip
def test_bad_xml_is_a_located_error(tmp_path: Path, text: str, expected: str) -> None:
    path = write_xml(tmp_path, text, header="")
    assert problems(path) == [f"{path}:{expected}"]


@pytest.mark.parametrize(
    ("body", "expected"),
    [
        ('<BehaviorTree ID="t">\n  <sequence memory="false">\n    <stpo/>\n  </sequence>\n</BehaviorTree>',
         "4:5: unknown node type 'stpo' (did you mean 'stop'?)"),
        ('<BehaviorTree ID="t">\n  <go_to_waypoint arrival_radius_m="-1"/>\n</BehaviorTree>',
         "3:3: 'arrival_radius_m': Input should be greater than 0, actually: -1"),
        ('<BehaviorTree ID="t">\n  <go_to_waypoint speed="2"/>\n</BehaviorTree>',
         "3:3: unknown parameter 'speed' for 'go_to_waypoint'; known: 'arrival_radius_m', 'max_fix_age_s', "
         "'throttle', 'steering'"),
        ('<BehaviorTree ID="t">\n  <inverter>\n    <stop/>\n    <stop name="B"/>\n  </inverter>\n'
         "</BehaviorTree>",
         "3:3: decorator 'inverter' takes exactly one `child`, not `children` (2)"),
        ('<BehaviorTree ID="t">\n  <sequence memory="false">oops<stop/></sequence>\n</BehaviorTree>',
         "3:3: unexpected text inside <sequence>: nodes hold only attributes and nodes"),
        ('<BehaviorTree ID="a"><stop/></BehaviorTree>\n<BehaviorTree ID="b"><stop/></BehaviorTree>',
         "1:1: 2 BehaviorTrees and no main_tree_to_execute: name the main one"),
        ('<BehaviorTree ID="t">\n  <SubTree ID="t"/>\n</BehaviorTree>', "3:3: SubTree cycle: t -> t"),
        ('<include path="other.xml"/>',
         "2:1: unsupported element <include>; expected <BehaviorTree> or <TreeNodesModel>"),
        ('<BehaviorTree ID="t">\n  <Fallback>\n    <stop/>\n  </Fallback>\n</BehaviorTree>',
         "3:3: 'Fallback' is BehaviorTree.CPP's node type, not bt_nav's (did you mean selector with"
         ' memory="true"?)'),
        ('<BehaviorTree ID="t">\n  <Control ID="ReactiveSequence"><stop/></Control>\n</BehaviorTree>',
         "3:3: 'ReactiveSequence' is BehaviorTree.CPP's node type, not bt_nav's (did you mean sequence with"
         ' memory="false"?)'),
        ('<BehaviorTree ID="t">\n  <go_to_waypoint steering="{&quot;law&quot;: &quot;bang_bang&quot;}"/>\n'
         "</BehaviorTree>",
         """3:3: 'steering': '{"law": "bang_bang"}' names a blackboard entry in BehaviorTree.CPP, and"""
         """ '"law": "bang_bang"' is no blackboard key (/namespace/name); write JSON as json:{...}"""),
        ('<BehaviorTree ID="t">\n  <go_to_waypoint steering="json:{law"/>\n</BehaviorTree>',
         "3:3: 'steering': invalid JSON after `json:`: Expecting property name enclosed in double quotes:"
         " line 1 column 2 (char 1)"),
        ('<BehaviorTree ID="t">\n  <go_to_waypoint sensors_gps="{/sensors/fix}"/>\n</BehaviorTree>',
         "3:3: 'sensors_gps' is blackboard key /sensors/gps, which bt_nav does not remap: write"
         " sensors_gps=\"{/sensors/gps}\" or leave it out, actually: '{/sensors/fix}'"),
    ],
    ids=["unknown type", "bad value", "unknown port", "decorator with two", "text", "no main tree",
         "subtree cycle", "include", "btcpp fallback", "btcpp reactive sequence", "bare json",
         "bad json", "remapped data flow"],
)  # fmt: skip
def test_invalid_trees_are_located_at_their_element(tmp_path: Path, body: str, expected: str) -> None:
    path = write_xml(tmp_path, body)
    assert problems(path) == [f"{path}:{expected}"]


def test_data_flow_ports_at_their_keys_are_read_and_dropped(tmp_path: Path) -> None:
    body = """<BehaviorTree ID="t">
    <go_to_waypoint sensors_gps="{/sensors/gps}" command_motor=" {/command/motor} " throttle="slow"/>
  </BehaviorTree>"""
    spec = import_groot2(write_xml(tmp_path, body))
    assert spec.params.model_dump(exclude_unset=True) == {"throttle": "slow"}


def test_subtrees_and_the_explicit_form_are_read(tmp_path: Path) -> None:
    body = """
  <BehaviorTree ID="Main">
    <sequence name="Main" memory="true">
      <SubTree ID="Finish" name="Done"/>
      <Action ID="choose_shortcut" name="Skip"/>
    </sequence>
  </BehaviorTree>
  <BehaviorTree ID="Finish">
    <sequence name="Finish" memory="false"><mission_complete/><stop/></sequence>
  </BehaviorTree>"""
    path = write_xml(tmp_path, body, header='<root BTCPP_format="4" main_tree_to_execute="Main">')
    spec = import_groot2(path)
    assert [(depth, node.type, node.name) for depth, node in spec.walk()] == [
        (0, "sequence", "Main"),
        (1, "sequence", "Done"),
        (2, "mission_complete", "MissionComplete"),
        (2, "stop", "Stop"),
        (1, "choose_shortcut", "Skip"),
    ]
    assert spec.children[0].node_type.kind is NodeKind.COMPOSITE


def test_cli_import_of_bad_xml_exits_2_without_a_traceback(tmp_path: Path) -> None:
    path = write_xml(tmp_path, "<BehaviorTree ID='t'><stop></BehaviorTree>")
    code, out, err = invoke("tree", "import", str(path))
    assert (code, out) == (2, "")
    assert err == f"{path}:2:30: malformed XML: mismatched tag\n"


def xml_char(character: str) -> bool:
    """The XML 1.0 `Char` production."""
    code = ord(character)
    return code in (0x9, 0xA, 0xD) or 0x20 <= code <= 0xD7FF or 0xE000 <= code <= 0xFFFD or code >= 0x10000


@settings(max_examples=200, deadline=None)
@given(name=st.text(min_size=1).filter(str.strip))
def test_any_node_name_round_trips_or_is_refused_by_name(name: str) -> None:
    registry = default_registry()
    stop_type = registry.get("stop")
    assert stop_type is not None
    spec = NodeSpec(stop_type, name, stop_type.params(), (), SourceLocation("mem", 1, 1))
    try:
        text = export_groot2(spec, "t")
    except ConfigError as error:
        assert "XML 1.0 cannot carry" in str(error)
        assert not all(xml_char(ch) for ch in name)
        return
    root = groot2_document(text.encode(), "mem", registry)
    assert root.data == {"tree": {"type": "stop", "name": name}}
