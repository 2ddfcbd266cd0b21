"""Own routes: where the simulated robot starts (`start:`), and waypoints kept on the world's map."""

from __future__ import annotations

from pathlib import Path

import py_trees
import pytest

from bt_nav.clock import SimClock
from bt_nav.drivers.sim import SimDriver
from bt_nav.errors import ConfigError, TreeLoadError
from bt_nav.experiments.protocol import Overrides, TrialSpec
from bt_nav.experiments.runner import run_one
from bt_nav.geo import bearing_deg, destination
from bt_nav.missions.loader import load_mission
from bt_nav.settings import RunSettings
from bt_nav.sim.world import MAP_MARGIN_M, load_world
from bt_nav.trial import make_sim_driver, plan_trial

WORLD = load_world("encinitas")
ROUTE = WORLD.routes["encinitas_community_park"]
NORTH_EDGE_LAT = destination(WORLD.frame.lat0_deg, WORLD.frame.lon0_deg, 0.0, WORLD.mapped_box_m[3])[0]


def mission_file(tmp_path: Path, start: str | None, waypoints: tuple[str, ...] = ()) -> Path:
    """A mission on the Encinitas route, or on `waypoints` (from line 5, column 7, with no start)."""
    items = "".join(f"\n    - {waypoint}" for waypoint in waypoints)
    route = f"\n  waypoints:{items}" if waypoints else " {world_route: encinitas_community_park}"
    start_line = "" if start is None else f"start: {start}\n"
    text = f"mission: {{name: own}}\nworld: encinitas\n{start_line}route:{route}\ntree: {{type: stop}}\n"
    path = tmp_path / "own.yaml"
    path.write_text(text)
    return path


def start_of(path: Path) -> tuple[float, float, float]:
    plan = plan_trial(load_mission(path), RunSettings(seed=1))
    driver = make_sim_driver(plan, SimClock(), py_trees.behaviours.Success(name="Tree"))
    assert isinstance(driver, SimDriver)
    pose = driver.simulation.pose
    return pose.east_m, pose.north_m, pose.heading_deg


def test_the_default_start_is_the_world_routes_start_pose(tmp_path: Path) -> None:
    route_start = WORLD.starts["encinitas_community_park"]
    expected = pytest.approx((route_start.east_m, route_start.north_m, route_start.heading_deg))
    assert start_of(mission_file(tmp_path, None)) == expected
    assert start_of(mission_file(tmp_path, "route_start")) == expected


def test_first_waypoint_starts_on_it_facing_the_second(tmp_path: Path) -> None:
    first, second = ROUTE[:2]
    east, north = WORLD.frame.to_enu(first.lat_deg, first.lon_deg)
    heading = bearing_deg(first.lat_deg, first.lon_deg, second.lat_deg, second.lon_deg)
    assert start_of(mission_file(tmp_path, "first_waypoint")) == pytest.approx((east, north, heading))


def test_an_explicit_start_pose_is_where_the_robot_stands(tmp_path: Path) -> None:
    wp = ROUTE[4]
    path = mission_file(tmp_path, f"{{lat_deg: {wp.lat_deg}, lon_deg: {wp.lon_deg}, heading_deg: 90.0}}")
    east, north = WORLD.frame.to_enu(wp.lat_deg, wp.lon_deg)
    assert start_of(path) == pytest.approx((east, north, 90.0))


def test_experiments_start_their_trials_where_the_mission_says(tmp_path: Path) -> None:
    path = mission_file(tmp_path, "first_waypoint")
    spec = TrialSpec("own", path, "encinitas", "low", 0, 0, 1, Overrides(time_limit_s=0.5), record_track=True)
    outcome = run_one(spec)
    east, north = WORLD.frame.to_enu(ROUTE[0].lat_deg, ROUTE[0].lon_deg)
    assert (outcome.track_east_m[0], outcome.track_north_m[0]) == pytest.approx((east, north))


def test_a_start_off_the_map_of_the_command_lines_world_is_refused(tmp_path: Path) -> None:
    wp = ROUTE[0]
    path = tmp_path / "anywhere.yaml"  # no `world:`, so the loader has no map to check the start against
    path.write_text(
        f"mission: {{name: anywhere}}\nstart: {{lat_deg: 33.1, lon_deg: {wp.lon_deg}, heading_deg: 0}}\n"
        f"route: {{waypoints: [{{lat_deg: {wp.lat_deg}, lon_deg: {wp.lon_deg}}}]}}\ntree: {{type: stop}}\n"
    )
    plan = plan_trial(load_mission(path), RunSettings(seed=1, world="encinitas"))
    with pytest.raises(
        ConfigError, match=r"anywhere.yaml: `start` with --world encinitas: position \(lat 33"
    ):
        make_sim_driver(plan, SimClock(), py_trees.behaviours.Success(name="Tree"))


def problems_of(path: Path) -> list[str]:
    with pytest.raises(TreeLoadError) as caught:
        load_mission(path)
    return [str(problem) for problem in caught.value.problems]


def test_a_waypoint_off_the_map_is_a_located_error_with_its_name_and_distance(tmp_path: Path) -> None:
    lon = WORLD.frame.lon0_deg
    far_lat = destination(NORTH_EDGE_LAT, lon, 0.0, 1_100.0)[0]
    inside = f"{{lat_deg: {ROUTE[0].lat_deg}, lon_deg: {ROUTE[0].lon_deg}}}"
    path = mission_file(tmp_path, None, (inside, f"{{lat_deg: {far_lat}, lon_deg: {lon}, name: Pier}}"))
    assert problems_of(path) == [
        f"{path}:6:7: 'route.waypoints[1]' (Pier) is outside world 'encinitas': position (lat {far_lat:.6f},"
        f" lon {lon:.6f}) is 1,100 m outside the area world 'encinitas' maps (the box around its features);"
        f" it may lie at most {MAP_MARGIN_M:g} m outside"
    ]


def test_waypoints_within_the_margin_of_the_map_validate(tmp_path: Path) -> None:
    near_lat = destination(NORTH_EDGE_LAT, WORLD.frame.lon0_deg, 0.0, MAP_MARGIN_M - 1.0)[0]
    path = mission_file(tmp_path, None, (f"{{lat_deg: {near_lat}, lon_deg: {WORLD.frame.lon0_deg}}}",))
    assert load_mission(path).waypoints is not None


@pytest.mark.parametrize(
    ("start", "expected"),
    [
        ("nowhere", "3:8: 'start': unknown start 'nowhere'; known: 'route_start', 'first_waypoint' or a pose"
                    " {lat_deg, lon_deg, heading_deg}"),
        ("{lat_deg: 33.0343, lon_deg: -117.2817}", "3:8: missing required key 'start.heading_deg'"),
        ("{lat_deg: 33.0343, lon_deg: -117.2817, heading_deg: 360}",
         "3:60: 'start.heading_deg': Input should be less than 360, actually: 360"),
        ("{lat_deg: 33.1, lon_deg: -117.2817, heading_deg: 0}",
         "3:8: 'start' is outside world 'encinitas': position (lat 33.100000, lon -117.281700) is"),
    ],
    ids=["unknown rule", "no heading", "heading out of range", "off the map"],
)  # fmt: skip
def test_bad_starts_are_located_errors(tmp_path: Path, start: str, expected: str) -> None:
    path = mission_file(tmp_path, start)
    (problem,) = problems_of(path)
    assert problem.startswith(f"{path}:{expected}")
