"""`bt-nav validate`, `tree show`, `tree dump` and `schema` on a local Typer app."""

from __future__ import annotations

import json
import shutil
import xml.etree.ElementTree as ET
from pathlib import Path

import pydot
import pytest
import typer
from typer.testing import CliRunner

from bt_nav.cli.tree import register
from bt_nav.missions import default_registry, load_tree, mission_json_schema
from bt_nav.missions.graph_export import GRAPHVIZ_HINT

ROOT = Path(__file__).parents[1]
TREES = ROOT / "trees"
BAD = ROOT / "tests" / "data" / "trees" / "bad"


@pytest.fixture
def app() -> typer.Typer:
    app = typer.Typer()
    register(app)
    return app


def invoke(app: typer.Typer, *args: str) -> tuple[int, str, str]:
    result = CliRunner().invoke(app, list(args))
    return result.exit_code, result.stdout, result.stderr


def test_validate_all_shipped_files(app: typer.Typer) -> None:
    files = [str(p) for p in sorted(TREES.rglob("*.yaml"))]
    code, out, err = invoke(app, "validate", *files)
    assert (code, err) == (0, "")
    assert out.splitlines() == [f"{path}: ok" for path in files]


def test_validate_prints_one_line_per_problem_and_exits_2(app: typer.Typer) -> None:
    good, bad = TREES / "encinitas_low.yaml", BAD / "multiple_errors.yaml"
    code, out, err = invoke(app, "validate", str(good), str(bad))
    assert code == 2
    assert out == f"{good}: ok\n"
    assert err.splitlines() == [
        f"{bad}:5:32: 'route.waypoints[0].lon_deg': Input should be greater than or equal to -180, "
        "actually: -217.0",
        f"{bad}:10:13: unknown node type 'stopp' (did you mean 'stop'?)",
        f"{bad}:12:19: 'duration_s': Input should be greater than 0, actually: 0",
        f"{bad}:15:17: 'throttle': Input should be 'slow' or 'fast', actually: 'medium'",
    ]


@pytest.mark.parametrize("target", ["missing.yaml", "."], ids=["missing file", "a folder"])
def test_validate_unreadable_files_without_a_traceback(app: typer.Typer, tmp_path: Path, target: str) -> None:
    path = tmp_path / target
    code, _, err = invoke(app, "validate", str(path))
    assert code == 2
    assert err.startswith(f"{path}:1:1: cannot read file: ")
    assert "Traceback" not in err and len(err.splitlines()) == 1


@pytest.mark.parametrize("name", ["binary_garbage.yaml", "python_tag.yaml", "too_deep.yaml"])
def test_validate_hostile_files_exit_2(app: typer.Typer, name: str) -> None:
    code, out, err = invoke(app, "validate", str(BAD / name))
    assert (code, out) == (2, "")
    assert err.startswith(str(BAD / name) + ":") and "Traceback" not in err


def test_tree_show_draws_without_running(app: typer.Typer) -> None:
    code, out, _ = invoke(app, "tree", "show", str(TREES / "encinitas_low.yaml"))
    assert code == 0
    assert out.splitlines()[0].endswith("Mission")
    assert "GoToWaypoint" in out and "ChooseShortcut" in out and "ObstacleReflex" in out
    code, ascii_out, _ = invoke(app, "tree", "show", "--ascii", str(TREES / "encinitas_low.yaml"))
    assert code == 0 and ascii_out.isascii() and "AdvanceWaypoint" in ascii_out


def test_tree_dump_round_trips(app: typer.Typer, tmp_path: Path) -> None:
    code, dumped, _ = invoke(app, "tree", "dump", str(TREES / "aldrich_high.yaml"))
    assert code == 0 and dumped.startswith("tree:\n  type: selector\n  name: Mission\n")
    (tmp_path / "dumped.yaml").write_text(dumped)
    code, again, _ = invoke(app, "tree", "dump", str(tmp_path / "dumped.yaml"))
    assert (code, again) == (0, dumped)


def test_tree_show_of_a_bad_file_exits_2(app: typer.Typer) -> None:
    path = BAD / "unknown_node_type.yaml"
    code, out, err = invoke(app, "tree", "show", str(path))
    assert (code, out) == (2, "")
    assert err == f"{path}:7:9: unknown node type 'go_to_wayponit' (did you mean 'go_to_waypoint'?)\n"


def test_schema_offers_every_node_type_with_its_parameters(app: typer.Typer) -> None:
    code, out, _ = invoke(app, "schema")
    assert code == 0
    schema = json.loads(out)
    tree = schema["$defs"]["MissionFile"]["properties"]["tree"]
    assert tree["discriminator"]["propertyName"] == "type"
    assert set(tree["discriminator"]["mapping"]) == {*default_registry().names()}
    go_to = schema["$defs"]["GoToWaypointNode"]["properties"]
    assert {"type", "name", "arrival_radius_m", "max_fix_age_s", "throttle", "steering"} <= set(go_to)
    assert schema["$defs"]["SequenceNode"]["required"] == ["memory", "type", "children"]


def test_shipped_schema_is_up_to_date() -> None:
    shipped = json.loads((ROOT / "docs" / "mission.schema.json").read_text())
    assert shipped == mission_json_schema(default_registry()), (
        "regenerate: bt-nav schema > docs/mission.schema.json"
    )


def test_tree_show_detail_lists_every_parameter_with_defaults(app: typer.Typer) -> None:
    code, out, _ = invoke(app, "tree", "show", "--detail", str(TREES / "encinitas_low.yaml"))
    assert code == 0
    lines = out.splitlines()
    assert len(lines) == len(list(load_tree(TREES / "encinitas_low.yaml").walk()))
    go_to = next(line for line in lines if "GoToWaypoint" in line)
    assert go_to.endswith(
        "GoToWaypoint  (arrival_radius_m=20.0, max_fix_age_s=3.0, throttle=fast, steering=null)"
    )
    assert "AvoidObstacle  (threshold_m=0.254, clear_hold_s=2.0, escape_after_s=3.0, reverse_s=2.0)" in out
    assert next(line for line in lines if "Stop" in line).endswith("Stop")


def test_tree_show_detail_gives_patience_timeout_the_patience(app: typer.Typer, tmp_path: Path) -> None:
    patience = "mu_s=40.0, sigma_s=20.0, beta=50.0, reward_prior={}, serotonin={}, decision_interval_s=1.0"
    code, out, _ = invoke(app, "tree", "show", "--detail", str(TREES / "encinitas_high.yaml"))
    assert code == 0
    line = next(line for line in out.splitlines() if "PatienceTimeout" in line)
    assert line.endswith(f"PatienceTimeout  ({patience.format(0.95, 1.0)}, mode=paper)")
    (tmp_path / "sub.yaml").write_text("tree:\n  type: patience_timeout\n  child: {type: go_to_waypoint}\n")
    code, out, _ = invoke(app, "tree", "show", "--detail", "--format", "mermaid", str(tmp_path / "sub.yaml"))
    assert code == 0 and "<br/>".join(patience.format(0.5, "null").split(", ")) in out  # defaults: low


@pytest.mark.filterwarnings("ignore::DeprecationWarning")  # pyparsing, inside pydot's DOT reader
def test_tree_show_dot_is_a_graph_of_every_node(app: typer.Typer) -> None:
    spec = load_tree(TREES / "encinitas_low.yaml")
    code, out, _ = invoke(
        app, "tree", "show", "--format", "dot", "--detail", str(TREES / "encinitas_low.yaml")
    )
    assert code == 0
    (graph,) = pydot.graph_from_dot_data(out)
    nodes = {node.get_name().strip('"'): node for node in graph.get_nodes() if node.get("label")}
    assert set(nodes) == {node.name for _, node in spec.walk()}
    edges = {(edge.get_source(), edge.get_destination()) for edge in graph.get_edges()}
    assert edges == {(parent.name, child.name) for _, parent in spec.walk() for child in parent.children}
    assert "arrival_radius_m=20.0" in nodes["GoToWaypoint"].get("label")


def test_tree_show_mermaid_is_a_flowchart_of_every_node(app: typer.Typer) -> None:
    spec = load_tree(TREES / "encinitas_low.yaml")
    code, out, _ = invoke(app, "tree", "show", "--format", "mermaid", str(TREES / "encinitas_low.yaml"))
    assert code == 0
    lines = out.splitlines()
    assert lines[0] == "flowchart TD"
    count = len(list(spec.walk()))
    assert len([line for line in lines if "-->" in line]) == count - 1
    assert '    n0["Mission<br/><i>selector</i>"]' in lines
    assert '    n9[/"PatienceTimeout<br/><i>patience_timeout</i>"/]' in lines
    assert "    n9 --> n10" in lines and '    n10(["GoToWaypoint<br/><i>go_to_waypoint</i>"])' in lines


@pytest.mark.skipif(
    shutil.which("dot") is None, reason="Graphviz's `dot` is not installed (apt install graphviz)"
)
def test_tree_show_svg_lays_out_every_node(app: typer.Typer, tmp_path: Path) -> None:
    target = tmp_path / "tree.svg"
    code, _, err = invoke(
        app, "tree", "show", "--format", "svg", str(TREES / "encinitas_low.yaml"), "-o", str(target)
    )
    assert (code, err) == (0, "")
    svg = ET.parse(target).getroot()
    assert svg.tag == "{http://www.w3.org/2000/svg}svg"
    titles = {title.text for title in svg.iter("{http://www.w3.org/2000/svg}title")}
    assert {"Mission", "GoToWaypoint", "ChooseShortcut"} <= titles


def test_tree_show_svg_without_graphviz_says_how_to_install_it(
    app: typer.Typer, monkeypatch: pytest.MonkeyPatch, tmp_path: Path
) -> None:
    monkeypatch.setenv("PATH", str(tmp_path))  # an empty folder: no `dot` on the PATH
    code, out, err = invoke(app, "tree", "show", "--format", "svg", str(TREES / "encinitas_low.yaml"))
    assert (code, out) == (2, "")
    assert err == f"error: {GRAPHVIZ_HINT}\n" and "apt install graphviz" in err
