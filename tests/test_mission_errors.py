"""Every class of malformed mission file gives its exact message at its exact line and column."""

from __future__ import annotations

import tracemalloc
from pathlib import Path

import pytest

from bt_nav.errors import TreeLoadError
from bt_nav.missions import load_mission, load_tree
from bt_nav.missions.yaml_source import MAX_BYTES

BAD = Path(__file__).parent / "data" / "trees" / "bad"

EXPECTED: list[tuple[str, list[str]]] = [
    (
        "bad_blackboard_reference.yaml",
        [
            "bad_blackboard_reference.yaml:8:21: malformed blackboard reference ('mission target'): "
            "write {bb: /namespace/key}",
        ],
    ),
    (
        "billion_laughs.yaml",
        [
            "billion_laughs.yaml:8:36: more than 16 aliases: write the values out",
        ],
    ),
    (
        "binary_garbage.yaml",
        [
            "binary_garbage.yaml:3:1: binary file (NUL byte): expected UTF-8 YAML text",
        ],
    ),
    (
        "composite_without_children.yaml",
        [
            "composite_without_children.yaml:9:13: composite 'selector' needs `children`: a list of "
            "at least one node",
        ],
    ),
    (
        "custom_tag.yaml",
        [
            "custom_tag.yaml:6:7: tag '!include' is not allowed: write plain values",
        ],
    ),
    (
        "decorator_no_child.yaml",
        [
            "decorator_no_child.yaml:7:3: decorator 'inverter' needs exactly one `child`, got none",
        ],
    ),
    (
        "decorator_two_children.yaml",
        [
            "decorator_two_children.yaml:8:3: decorator 'inverter' takes exactly one `child`, not "
            "`children` (2)",
        ],
    ),
    (
        "duplicate_key.yaml",
        [
            "duplicate_key.yaml:9:3: duplicate key 'memory' (first at line 8, column 3)",
        ],
    ),
    (
        "duplicate_node_names.yaml",
        [
            "duplicate_node_names.yaml:11:7: duplicate node name 'Drive' (first at line 7, column 3):"
            " give one another `name`",
        ],
    ),
    (
        "empty.yaml",
        [
            "empty.yaml:1:1: the file is empty: expected a mapping: a mission (`mission`, `route`, "
            "`tree`, ...) or a subtree (`tree`)",
        ],
    ),
    (
        "include_cycle.yaml",
        [
            "subtrees/cycle_b.yaml:3:9: include cycle: subtrees/cycle_a.yaml -> subtrees/cycle_b.yaml"
            " -> subtrees/cycle_a.yaml",
        ],
    ),
    (
        "include_outside_root.yaml",
        [
            "include_outside_root.yaml:8:9: include '../../../../trees/subtrees/reflex.yaml' is "
            "outside the trees' root folder",
        ],
    ),
    (
        "latitude_out_of_range.yaml",
        [
            "latitude_out_of_range.yaml:6:17: 'route.waypoints[1].lat_deg': Input should be less than"
            " or equal to 90, actually: 133.0",
        ],
    ),
    (
        "leaf_with_children.yaml",
        [
            "leaf_with_children.yaml:8:3: leaf 'stop' takes no `children`",
        ],
    ),
    (
        "missing_include.yaml",
        [
            "missing_include.yaml:8:9: include 'subtrees/nowhere.yaml' not found",
        ],
    ),
    (
        "missing_memory.yaml",
        [
            "missing_memory.yaml:7:3: missing required parameter 'memory' for 'sequence'",
        ],
    ),
    (
        "missing_route.yaml",
        [
            "missing_route.yaml:1:1: missing required key 'route'",
        ],
    ),
    (
        "misspelt_parameter.yaml",
        [
            "misspelt_parameter.yaml:8:3: unknown parameter 'arival_radius_m' for 'go_to_waypoint' "
            "(did you mean 'arrival_radius_m'?); known: 'arrival_radius_m', 'max_fix_age_s', "
            "'throttle', 'steering'",
        ],
    ),
    (
        "multiple_documents.yaml",
        [
            "multiple_documents.yaml:8:1: invalid YAML: but found another document (expected a single"
            " document in the stream)",
        ],
    ),
    (
        "multiple_errors.yaml",
        [
            "multiple_errors.yaml:5:32: 'route.waypoints[0].lon_deg': Input should be greater than or"
            " equal to -180, actually: -217.0",
            "multiple_errors.yaml:10:13: unknown node type 'stopp' (did you mean 'stop'?)",
            "multiple_errors.yaml:12:19: 'duration_s': Input should be greater than 0, actually: 0",
            "multiple_errors.yaml:15:17: 'throttle': Input should be 'slow' or 'fast', actually: 'medium'",
        ],
    ),
    (
        "negative_duration.yaml",
        [
            "negative_duration.yaml:8:15: 'duration_s': Input should be greater than 0, actually: -5",
        ],
    ),
    (
        "node_without_type.yaml",
        [
            "node_without_type.yaml:7:3: node needs a `type`; known: advance_waypoint, "
            "avoid_obstacle, choose_shortcut, failure_is_running, failure_is_success, follow_sidewalk,"
            " go_to_waypoint,"
            " inverter, mission_complete, obstacle_ahead, one_shot, parallel, pass_through, "
            "patience_timeout, repeat, retry, running_is_failure, running_is_success, selector, "
            "sequence, stop, subtree, success_is_failure, success_is_running, timeout",
        ],
    ),
    (
        "non_mapping_root.yaml",
        [
            "non_mapping_root.yaml:1:1: Expected a mapping: a mission (`mission`, `route`, `tree`, "
            "...) or a subtree (`tree`), actually: a list",
        ],
    ),
    (
        "not_utf8.yaml",
        [
            "not_utf8.yaml:2:12: not UTF-8 text (byte 0xe9): save the file as UTF-8",
        ],
    ),
    (
        "octal_number.yaml",
        [
            "octal_number.yaml:8:17: plain '010' is ambiguous (YAML 1.1 reads a leading 0 as octal): "
            'quote it ("010") for text, or write 10',
        ],
    ),
    (
        "parallel_without_synchronise.yaml",
        [
            "parallel_without_synchronise.yaml:7:3: policy 'success_on_all' needs `synchronise: true`"
            " or `synchronise: false`",
        ],
    ),
    (
        "python_tag.yaml",
        [
            "python_tag.yaml:6:7: tag '!!python/object/apply:os.system' is not allowed: write plain values",
        ],
    ),
    (
        "route_without_waypoints.yaml",
        [
            "route_without_waypoints.yaml:4:14: 'route.waypoints': List should have at least 1 item "
            "after validation, not 0",
        ],
    ),
    (
        "sexagesimal.yaml",
        [
            "sexagesimal.yaml:2:9: plain '12:30' is ambiguous (YAML 1.1 reads it as a base-60 "
            'number): quote it ("12:30") for text',
        ],
    ),
    (
        "syntax_error.yaml",
        [
            "syntax_error.yaml:9:1: invalid YAML: expected ',' or ']', but got '<stream end>' (while "
            "parsing a flow sequence)",
        ],
    ),
    (
        "tab_indentation.yaml",
        [
            "tab_indentation.yaml:7:1: tab character in indentation: indent with spaces",
        ],
    ),
    (
        "too_deep.yaml",
        [
            "too_deep.yaml:8:68: nested deeper than 64 levels",
        ],
    ),
    (
        "unknown_node_type.yaml",
        [
            "unknown_node_type.yaml:7:9: unknown node type 'go_to_wayponit' (did you mean 'go_to_waypoint'?)",
        ],
    ),
    (
        "unknown_serotonin_preset.yaml",
        [
            "unknown_serotonin_preset.yaml:7:14: 'patience.serotonin': unknown serotonin preset "
            "'medium'; known: 'low', 'high', or a number in [0, 1]",
        ],
    ),
    (
        "unknown_top_key.yaml",
        [
            "unknown_top_key.yaml:1:1: missing required key 'route'",
            "unknown_top_key.yaml:3:1: unknown key 'rout' (did you mean 'route'?); known: 'mission', "
            "'world', 'route', 'start', 'patience', 'control', 'robot'",
        ],
    ),
    (
        "unknown_world_route.yaml",
        [
            "unknown_world_route.yaml:5:16: world 'encinitas' has no route 'encinitas_comunity_park' "
            "(did you mean 'encinitas_community_park'?); known: 'encinitas_community_park', "
            "'encinitas_community_park_paper_spacing'",
        ],
    ),
    (
        "wrong_parameter_type.yaml",
        [
            "wrong_parameter_type.yaml:8:21: 'arrival_radius_m': Input should be a valid number, "
            "actually: 'near'",
        ],
    ),
    (
        "yaml11_boolean.yaml",
        [
            "yaml11_boolean.yaml:8:11: plain 'no' is ambiguous (YAML 1.1 reads it as false): quote it"
            ' ("no") for text, or write false',
        ],
    ),
]
"""(file, its problems as `path:line:column: message` with paths relative to the bad-trees folder)."""


def problems_of(path: Path) -> list[str]:
    """Load `path` expecting failure; its problems with paths relative to `BAD`."""
    with pytest.raises(TreeLoadError) as caught:
        load_tree(path)
    return [
        f"{p.location.path[len(str(BAD)) + 1 :]}:{p.location.line}:{p.location.column}: {p.message}"
        for p in caught.value.problems
    ]


@pytest.mark.parametrize(("name", "expected"), EXPECTED, ids=[name for name, _ in EXPECTED])
def test_malformed_file_reports_exact_problems(name: str, expected: list[str]) -> None:
    assert problems_of(BAD / name) == expected


def test_every_bad_file_has_an_expectation() -> None:
    assert sorted(path.name for path in BAD.glob("*.yaml")) == sorted(name for name, _ in EXPECTED)
    assert len(EXPECTED) >= 25


def test_load_mission_reports_the_same_problems() -> None:
    with pytest.raises(TreeLoadError) as caught:
        load_mission(BAD / "multiple_errors.yaml")
    assert len(caught.value.problems) == 4
    assert str(caught.value).splitlines()[1].endswith("unknown node type 'stopp' (did you mean 'stop'?)")


def test_missing_file_is_a_located_problem(tmp_path: Path) -> None:
    with pytest.raises(TreeLoadError) as caught:
        load_mission(tmp_path / "nowhere.yaml")
    assert (
        str(caught.value) == f"{tmp_path / 'nowhere.yaml'}:1:1: cannot read file: No such file or directory"
    )


@pytest.mark.parametrize(
    "payload",
    [
        '!!python/object/apply:os.system ["touch {marker}"]',
        '!!python/object/new:subprocess.Popen [["touch", "{marker}"]]',
        "!!python/name:os.system",
        "{{k: !!python/object/apply:builtins.exec [\"open(r'{marker}', 'w')\"]}}",
    ],
)
def test_loading_never_executes_code(tmp_path: Path, payload: str) -> None:
    marker = tmp_path / "executed"
    path = tmp_path / "evil.yaml"
    path.write_text("tree: " + payload.format(marker=marker) + "\n")
    with pytest.raises(TreeLoadError, match="is not allowed: write plain values"):
        load_tree(path)
    assert not marker.exists()


def test_ten_megabyte_file_is_rejected_without_reading_it(tmp_path: Path) -> None:
    path = tmp_path / "huge.yaml"
    path.write_bytes(b"tree:\n  type: stop\n" + b"# padding padding padding padding\n" * 300_000)
    assert path.stat().st_size > 10_000_000
    tracemalloc.start()
    with pytest.raises(TreeLoadError) as caught:
        load_tree(path)
    _, peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    assert str(caught.value) == f"{path}:1:1: file is larger than the 512 KiB limit"
    assert peak < 4 * MAX_BYTES


def test_alias_expansion_is_bounded(tmp_path: Path) -> None:
    levels = ["a0: &a0 [" + ", ".join(["x"] * 100) + "]"]
    levels += [f"a{i}: &a{i} [*a{i - 1}, *a{i - 1}, *a{i - 1}]" for i in range(1, 6)]
    path = tmp_path / "laughs.yaml"
    path.write_text("\n".join(levels) + "\ntree: {type: stop}\n")
    with pytest.raises(TreeLoadError, match=r"file expands to more than 20000 values \(aliases\)"):
        load_tree(path)
