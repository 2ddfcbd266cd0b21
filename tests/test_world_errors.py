"""Malformed world files are rejected with every problem located as ``path:line:col: message``."""

from pathlib import Path

import pytest

from bt_nav.errors import ConfigError, WorldLoadError
from bt_nav.sim.world import load_world

WORLDS = Path(__file__).parent / "data" / "worlds"

CASES = {
    "bad_yaml_syntax": [
        "world.yaml:4:2: invalid YAML: expected <block end>, but found '<block mapping start>'"
        " (while parsing a block mapping)",
    ],
    "bad_yaml_schema": [
        "world.yaml:8:31: 'terrain_classes.grass.rolling_resistance': Input should be greater than"
        " or equal to 0, actually: -0.08",
        "world.yaml:9:56: 'terrain_classes.sidewalk.max_speed_mps': Input should be a valid number,"
        " unable to parse string as a number, actually: 'fast'",
        "world.yaml:11:54: unknown key 'gps.colour'; known: 'sigma_m', 'tau_s', 'white_sigma_m',"
        " 'dropout_rate_hz', 'hold_prob'",
        "world.yaml:14:9: missing required key 'starts.line.heading_deg'",
    ],
    "bad_yaml_names": [
        "world.yaml:4:18: 'default_terrain': unknown terrain class 'gravel'; known: 'grass', 'sidewalk'",
    ],
    "bad_json_syntax": [
        "world.geojson:3:2: invalid JSON: expecting ',' delimiter, found '\"'",
    ],
    "bad_features": [
        "world.geojson:2:35: 'features[0].properties': kind 'sidewalk' needs a LineString geometry,"
        " actually: Polygon",
        "world.geojson:4:44: 'features[1].properties.kind': unknown kind 'fountain'; known: 'sidewalk',"
        " 'terrain', 'obstacle', 'gps_zone', 'waypoint'",
        "world.geojson:6:35: 'features[2].properties': a Point obstacle needs property 'radius_m'",
        "world.geojson:8:67: 'features[3].properties.width_m': Input should be a valid number,"
        " actually: 'wide'",
        "world.geojson:10:67: 'features[4].properties.width_m': Input should be greater than 0,"
        " actually: -2.0",
        "world.geojson:12:66: 'features[5].properties.terrain': unknown terrain class 'lava';"
        " known: 'grass', 'sidewalk'",
        "world.geojson:16:101: 'features[7].properties.hold_prob': Input should be less than or equal"
        " to 1, actually: 1.5",
        "world.geojson:17:50: 'features[7].geometry.coordinates[0]': List should have at least 4 items"
        " after validation, not 3",
    ],
}


@pytest.mark.parametrize("case", sorted(CASES))
def test_malformed_world_is_rejected_with_locations(case: str) -> None:
    folder = (WORLDS / case).resolve()
    with pytest.raises(WorldLoadError) as raised:
        load_world(folder)
    expected = [f"{folder}/{line}" for line in CASES[case]]
    assert [str(p) for p in raised.value.problems] == expected


def _straight_with(
    tmp_path: Path, yaml_text: str | None = None, geojson_text: str | None = None
) -> list[str]:
    """The problems of the straight test world with either file replaced, paths relative to `tmp_path`."""
    straight = WORLDS / "straight"
    (tmp_path / "world.yaml").write_text(yaml_text or (straight / "world.yaml").read_text())
    (tmp_path / "world.geojson").write_text(geojson_text or (straight / "world.geojson").read_text())
    with pytest.raises(WorldLoadError) as raised:
        load_world(tmp_path)
    return [str(p).removeprefix(f"{tmp_path.resolve()}/") for p in raised.value.problems]


def test_route_problems_are_located_in_the_yaml(tmp_path: Path) -> None:
    text = (
        (WORLDS / "straight" / "world.yaml").read_text().replace("default_route: line", "default_route: loop")
    )
    assert _straight_with(tmp_path, yaml_text=text.replace("  line: {", "  lane: {")) == [
        "world.yaml:14:16: 'default_route': unknown route 'loop'; known: 'line'",
        "world.yaml:16:3: 'starts.lane': unknown route 'lane'; known: 'line'",
        "world.yaml:15:1: 'starts': missing a start pose for route 'line'",
    ]


def test_waypoint_indices_must_run_0_to_n_minus_1_once_each(tmp_path: Path) -> None:
    text = (WORLDS / "straight" / "world.geojson").read_text().replace('"index": 1', '"index": 0')
    point = '{"type": "Feature", "properties": {"kind": "waypoint", "route": "line", "index": 3},'
    text = text.replace(
        "\n]}", f',\n{point} "geometry": {{"type": "Point", "coordinates": [-117.0, 33.0]}}}}\n]}}'
    )
    assert _straight_with(tmp_path, geojson_text=text) == [
        "world.geojson:4:82: 'features[2].properties.index': route 'line' has waypoint index 0 twice",
        "world.geojson:5:82: 'features[3].properties.index': route 'line': waypoint indices must run"
        " 0..n-1, missing [1, 2]",
    ]


def test_a_folder_without_both_files_is_a_config_error(tmp_path: Path) -> None:
    (tmp_path / "world.yaml").write_text("name: x\n")
    with pytest.raises(ConfigError, match=r"missing: \['world.geojson'\]"):
        load_world(tmp_path)
