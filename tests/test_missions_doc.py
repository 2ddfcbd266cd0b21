"""docs/missions.md against the code: every node type and parameter in its tables, its example shipped."""

from __future__ import annotations

import re
import shutil
from pathlib import Path

from pydantic import BaseModel

from bt_nav.missions import default_registry, dump_tree, load_mission
from bt_nav.missions.registry import SUBTREE
from bt_nav.missions.schema import MissionHeader

ROOT = Path(__file__).parents[1]
DOC = (ROOT / "docs" / "missions.md").read_text()
_CODE = re.compile(r"`([^`]+)`")


def table(section: str) -> list[list[str]]:
    """The cells of each body row of the first table under `## {section}`."""
    body = DOC.split(f"\n## {section}\n", 1)[1].split("\n## ", 1)[0]
    rows = [line for line in body.splitlines() if line.startswith("| `")]
    return [[cell.strip() for cell in re.split(r"(?<!\\)\|", row)[1:-1]] for row in rows]


def node_rows() -> dict[str, tuple[str, str]]:
    """(kind, parameters cell) of every node type the Nodes table names."""
    rows: dict[str, tuple[str, str]] = {}
    for type_cell, kind, parameters in table("Nodes"):
        for name in _CODE.findall(type_cell):
            rows[name] = (kind, parameters)
    return rows


def test_every_registered_node_type_and_parameter_is_in_the_nodes_table() -> None:
    rows = node_rows()
    missing: list[str] = []
    for node_type in default_registry():
        if node_type.name not in rows:
            missing.append(node_type.name)
            continue
        kind, parameters = rows[node_type.name]
        assert kind == node_type.kind.value, node_type.name
        documented = set(_CODE.findall(parameters)) | {
            word for code in _CODE.findall(parameters) for word in re.findall(r"\w+", code)
        }
        missing += [
            f"{node_type.name}.{field}" for field in node_type.params.model_fields if field not in documented
        ]
    assert missing == [], "docs/missions.md `## Nodes` misses these; add them to the table"


def test_the_nodes_table_names_only_registered_types() -> None:
    assert set(node_rows()) == {*default_registry().names()} | {SUBTREE}


def test_every_section_and_its_keys_are_in_the_sections_table() -> None:
    rows = {_CODE.findall(key)[0]: meaning for key, _, meaning in table("Sections")}
    assert set(rows) == {*MissionHeader.model_fields, "tree"}
    for section, field in MissionHeader.model_fields.items():
        model = field.annotation
        if isinstance(model, type) and issubclass(model, BaseModel):  # `world` is a plain name
            assert set(model.model_fields) <= set(re.findall(r"\w+", rows[section])), section


def test_the_full_example_is_the_shipped_encinitas_low(tmp_path: Path) -> None:
    example = DOC.split("## A full example", 1)[1].split("```yaml\n", 1)[1].split("```", 1)[0]
    (tmp_path / "example.yaml").write_text(example)
    shutil.copytree(ROOT / "trees" / "subtrees", tmp_path / "subtrees")
    documented = load_mission(tmp_path / "example.yaml")
    shipped = load_mission(ROOT / "trees" / "encinitas_low.yaml")
    fields = ("name", "description", "world", "route_name", "waypoints", "patience", "rate_hz",
              "time_limit_s", "pulses")  # fmt: skip
    assert {f: getattr(documented, f) for f in fields} == {f: getattr(shipped, f) for f in fields}
    assert dump_tree(documented.tree_spec) == dump_tree(shipped.tree_spec)


def test_the_shipped_missions_sentence_names_every_shipped_mission() -> None:
    sentence = DOC.split("The shipped missions are ", 1)[1].split(";", 1)[0]
    assert set(_CODE.findall(sentence)) == {f"trees/{path.name}" for path in (ROOT / "trees").glob("*.yaml")}
