"""Mission files load into validated missions that build the same trees as the Python factory."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import py_trees
import pytest
from pydantic import Field

from bt_nav.behaviours import GoToWaypoint, PatienceTimeout
from bt_nav.blackboard.mission import Waypoint
from bt_nav.errors import ConfigError, TreeLoadError
from bt_nav.missions import (
    BlackboardRef,
    BuildContext,
    NodeKind,
    NodeType,
    builtin_registry,
    dump_tree,
    load_mission,
    load_tree,
    tree_signature,
)
from bt_nav.missions.registry import NoParams, Params
from bt_nav.patience import PatienceModel
from bt_nav.tree import create_mission_tree

TREES = Path(__file__).parents[1] / "trees"
SHIPPED = sorted(TREES.glob("*.yaml"))
HEADER = "mission: {name: t}\nroute:\n  waypoints: [{lat_deg: 33.0, lon_deg: -117.0}]\n"


def write(folder: Path, name: str, text: str) -> Path:
    path = folder / name
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(text)
    return path


def test_shipped_missions_are_the_papers() -> None:
    assert [path.name for path in SHIPPED] == [
        "aldrich_high.yaml",
        "aldrich_learning.yaml",  # road following learned online from scratch, as the paper trained it
        "aldrich_road_following.yaml",
        "encinitas_high.yaml",
        "encinitas_low.yaml",
    ]


@pytest.mark.parametrize("path", [*SHIPPED, TREES / "subtrees" / "reflex.yaml"], ids=lambda p: p.name)
def test_every_shipped_file_validates_builds_and_carries_the_schema_comment(path: Path) -> None:
    spec = load_tree(path)
    assert isinstance(spec.build(), py_trees.behaviour.Behaviour)
    depth = 2 if path.parent.name == "subtrees" else 1
    schema = "../" * depth + "docs/mission.schema.json"
    assert path.read_text().splitlines()[0] == f"# yaml-language-server: $schema={schema}"


@pytest.mark.parametrize(
    ("name", "world", "route", "reward_prior"),
    [
        ("encinitas_low", "encinitas", "encinitas_community_park", 0.50),
        ("encinitas_high", "encinitas", "encinitas_community_park", 0.95),
        ("aldrich_high", "aldrich", "aldrich_road_following", 0.95),
        ("aldrich_road_following", "aldrich", "aldrich_road_following", 0.95),
    ],
)
def test_shipped_mission_settings(name: str, world: str, route: str, reward_prior: float) -> None:
    mission = load_mission(TREES / f"{name}.yaml")
    assert (mission.name, mission.world, mission.route_name, mission.waypoints) == (name, world, route, None)
    assert mission.patience.reward_prior == pytest.approx(reward_prior)
    assert (mission.rate_hz, mission.time_limit_s) == (10.0, 1800.0)


def test_yaml_default_tree_matches_the_python_factory() -> None:
    mission = load_mission(TREES / "encinitas_low.yaml")
    assert tree_signature(mission.build_tree()) == tree_signature(create_mission_tree(mission.patience))


def test_build_tree_gives_fresh_behaviours_with_the_mission_patience() -> None:
    mission = load_mission(TREES / "encinitas_high.yaml")
    first, second = mission.build_tree(), mission.build_tree()
    assert first is not second
    patience = [node for node in first.iterate() if isinstance(node, PatienceTimeout)]
    assert [node.model for node in patience] == [PatienceModel.for_serotonin("high")]


@pytest.mark.parametrize("path", SHIPPED, ids=lambda p: p.name)
def test_round_trip_dump_load_keeps_the_structure(path: Path, tmp_path: Path) -> None:
    spec = load_tree(path)
    dumped = write(tmp_path, "dumped.yaml", dump_tree(spec))
    again = load_tree(dumped)
    assert tree_signature(again.build()) == tree_signature(spec.build())
    assert dump_tree(again) == dump_tree(spec)


def test_round_trip_quotes_strings_that_would_read_back_otherwise(tmp_path: Path) -> None:
    text = 'tree:\n  type: sequence\n  name: "on"\n  memory: true\n'
    text += '  children:\n    - {type: stop, name: "010"}\n'
    spec = load_tree(write(tmp_path, "quoted.yaml", text))
    again = load_tree(write(tmp_path, "again.yaml", dump_tree(spec)))
    assert [node.name for _, node in again.walk()] == ["on", "010"]


def test_inline_waypoints_pulses_and_control(tmp_path: Path) -> None:
    text = (
        "mission: {name: inline, description: two points}\n"
        "route:\n  waypoints:\n    - {lat_deg: 33.1, lon_deg: -117.2, name: Gate}\n"
        "    - {lat_deg: 33.2, lon_deg: -117.3}\n"
        "patience: {serotonin: 0.5, decision_interval_s: 2.0}\n"
        "control: {rate_hz: 5, time_limit_s: 120}\n"
        "robot:\n  pulses: {throttle_slow_us: 1580}\n"
        "tree: {type: go_to_waypoint, throttle: fast, steering: {law: proportional, gain_us_per_deg: 4.0}}\n"
    )
    mission = load_mission(write(tmp_path, "inline.yaml", text))
    assert mission.waypoints == (Waypoint(33.1, -117.2, "Gate"), Waypoint(33.2, -117.3, "WP2"))
    assert mission.route_name is None
    assert mission.patience.reward_prior == pytest.approx(0.725)
    assert mission.patience.decision_interval_s == 2.0
    assert (mission.rate_hz, mission.time_limit_s, mission.pulses.throttle_slow_us) == (5.0, 120.0, 1580)
    drive = mission.build_tree()
    assert isinstance(drive, GoToWaypoint)
    assert drive.throttle_us == 1700 and drive.steering.gain_us_per_deg == 4.0  # type: ignore[union-attr]


def test_subtree_name_overrides_the_included_root(tmp_path: Path) -> None:
    write(tmp_path, "parts/drive.yaml", "tree: {type: go_to_waypoint, name: Drive}\n")
    path = write(
        tmp_path,
        "m.yaml",
        HEADER + "tree: {type: inverter, child: {type: subtree, file: parts/drive.yaml, name: Go}}\n",
    )
    assert tree_signature(load_mission(path).build_tree()) == [
        (0, "Inverter", "Inverter"),
        (1, "GoToWaypoint", "Go"),
    ]


def test_problems_in_an_included_file_are_located_there(tmp_path: Path) -> None:
    write(tmp_path, "parts/bad.yaml", "tree:\n  type: stop\n  colour: red\n")
    path = write(tmp_path, "m.yaml", HEADER + "tree: {type: subtree, file: parts/bad.yaml}\n")
    with pytest.raises(TreeLoadError) as caught:
        load_mission(path)
    assert (
        str(caught.value)
        == f"{tmp_path}/parts/bad.yaml:3:3: unknown parameter 'colour' for 'stop'; known: none"
    )


def test_configured_root_allows_includes_above_the_file(tmp_path: Path) -> None:
    write(tmp_path, "common/stop.yaml", "tree: {type: stop}\n")
    path = write(tmp_path, "missions/m.yaml", HEADER + "tree: {type: subtree, file: ../common/stop.yaml}\n")
    with pytest.raises(TreeLoadError, match="outside the trees' root folder"):
        load_mission(path)
    assert load_mission(path, root=tmp_path).tree_spec.type == "stop"


def test_parallel_policies(tmp_path: Path) -> None:
    text = (
        "tree:\n  type: parallel\n  policy: success_on_selected\n  synchronise: true\n  selected: [A]\n"
        "  children: [{type: stop, name: A}, {type: mission_complete, name: B}]\n"
    )
    root = load_tree(write(tmp_path, "p.yaml", text)).build()
    assert isinstance(root, py_trees.composites.Parallel)
    bad = write(tmp_path, "q.yaml", text.replace("selected: [A]", "selected: [C]"))
    with pytest.raises(TreeLoadError, match=r"q.yaml:2:3: `selected` names no child called 'C'"):
        load_tree(bad)


class ReadsKey(Params):
    """A plugin node's parameters: a blackboard key to read."""

    source: BlackboardRef = Field(description="Where to read.")


def reads_key_type() -> NodeType[Any]:
    def build(p: ReadsKey, name: str, _: Any, __: BuildContext) -> py_trees.behaviour.Behaviour:
        return py_trees.behaviours.CheckBlackboardVariableExists(name=name, variable_name=p.source.bb)

    return NodeType("reads_key", ReadsKey, build, NodeKind.LEAF, "ReadsKey", "Check a key exists.")


def test_blackboard_references_parse_into_typed_references(tmp_path: Path) -> None:
    registry = builtin_registry()
    registry.register(reads_key_type())
    spec = load_tree(
        write(tmp_path, "bb.yaml", "tree: {type: reads_key, source: {bb: /mission/state}}\n"),
        registry=registry,
    )
    assert spec.params == ReadsKey(source=BlackboardRef(bb="/mission/state"))
    assert "source:\n    bb: /mission/state" in dump_tree(spec)


def test_blackboard_reference_where_none_is_taken(tmp_path: Path) -> None:
    path = write(tmp_path, "bb.yaml", "tree: {type: obstacle_ahead, threshold_m: {bb: /sensors/sonar}}\n")
    with pytest.raises(TreeLoadError) as caught:
        load_tree(path)
    assert str(caught.value).endswith(
        ":1:43: parameter 'threshold_m' for 'obstacle_ahead' does not take a blackboard reference"
    )


def test_registry_raises_on_duplicate_and_reserved_names() -> None:
    registry = builtin_registry()
    stop = registry.get("stop")
    assert stop is not None
    with pytest.raises(ConfigError, match="node type 'stop' is already registered"):
        registry.register(stop)
    with pytest.raises(ConfigError, match="node type 'subtree' is already registered"):
        registry.register(NodeType("subtree", NoParams, stop.build, NodeKind.LEAF, "X", "x"))
    with pytest.raises(ConfigError, match="lower_snake_case"):
        registry.register(NodeType("GoTo", NoParams, stop.build, NodeKind.LEAF, "X", "x"))


def test_builtin_registry_holds_the_paper_behaviours_and_py_trees_decorators() -> None:
    registry = builtin_registry()
    kinds = {node_type.name: node_type.kind for node_type in registry}
    for leaf in ("go_to_waypoint", "choose_shortcut", "obstacle_ahead", "avoid_obstacle", "advance_waypoint",
                 "mission_complete", "stop"):  # fmt: skip
        assert kinds[leaf] is NodeKind.LEAF
    for decorator in ("patience_timeout", "timeout", "retry", "inverter", "success_is_failure",
                      "failure_is_success", "running_is_failure"):  # fmt: skip
        assert kinds[decorator] is NodeKind.DECORATOR
    assert {kinds["sequence"], kinds["selector"], kinds["parallel"]} == {NodeKind.COMPOSITE}
