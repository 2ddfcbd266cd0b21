"""`bt-nav world route` and naming an imported world: a GPX track becomes a mission that runs to the end.

The world is `tests/data/osm/park.osm` imported once; the track runs along the south and east sides of
its loop walk, a few metres off it, as a hand-drawn line or a phone's GPS track would.
"""

from __future__ import annotations

import os
import re
from pathlib import Path

import numpy as np
import pytest

from bt_nav.errors import ConfigError, WorldLoadError
from bt_nav.missions.loader import load_mission, tree_signature
from bt_nav.patience import PatienceModel
from bt_nav.plots import plot_trial
from bt_nav.settings import RunSettings, unknown_variables
from bt_nav.sim.gpx_route import snap_to_sidewalks
from bt_nav.sim.osm_import import read_osm
from bt_nav.sim.simulation import Simulation
from bt_nav.sim.world import WORLDS_VARIABLE, World, load_world
from bt_nav.sim.world_writer import write_world
from bt_nav.tree import create_mission_tree
from bt_nav.trial import TrialLog, plan_trial, run_trial
from tests.test_bad_inputs import run_cli

PARK = Path(__file__).parent / "data" / "osm" / "park.osm"
TRACK_EN = [(-39.0, -31.0), (0.0, -33.5), (39.0, -31.0), (41.0, 0.0), (39.5, 30.0)]
"""East/north metres from the park's middle: along the loop's south side, then up its east side."""


@pytest.fixture(scope="module")
def worlds(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A folder of worlds holding the imported park, `park`."""
    folder = tmp_path_factory.mktemp("worlds")
    write_world(read_osm(PARK), folder / "park", "park", PARK)
    return folder


def _gpx(path: Path, world: World, points_en: list[tuple[float, float]]) -> Path:
    lat, lon = world.frame.to_geodetic(*np.array(points_en).T)
    points = "".join(f'<trkpt lat="{a:.7f}" lon="{o:.7f}"/>' for a, o in zip(lat, lon, strict=True))
    track = f"<trk><trkseg>{points}</trkseg></trk>"
    path.write_text(f'<?xml version="1.0"?>\n<gpx version="1.1" creator="test">{track}</gpx>\n')
    return path


def test_a_track_becomes_a_mission_on_the_sidewalks_that_runs_to_completion(
    worlds: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    world = load_world(worlds / "park")
    track = _gpx(tmp_path / "walk.gpx", world, TRACK_EN)
    mission_file = tmp_path / "missions" / "walk.yaml"
    mission_file.parent.mkdir()
    args = ["world", "route", "--from-gpx", str(track), "--world", str(worlds / "park"), "--spacing", "30",
            "--out", str(mission_file)]  # fmt: skip
    assert run_cli(args, monkeypatch, capsys) == 0, capsys.readouterr().err
    assert run_cli(["validate", str(mission_file)], monkeypatch, capsys) == 0, capsys.readouterr().err
    mission = load_mission(mission_file)
    assert mission.world == str(worlds / "park") and mission.start == "first_waypoint"
    assert tree_signature(mission.build_tree()) == tree_signature(create_mission_tree(PatienceModel()))
    waypoints = mission.waypoints or ()
    east, north = world.frame.to_enu([w.lat_deg for w in waypoints], [w.lon_deg for w in waypoints])
    points = np.stack([east, north], axis=1)
    _, off_path = snap_to_sidewalks(world, points)
    assert len(waypoints) == 6 and off_path.max() < 0.01  # 145 m of track in legs of about 30 m, on the paths
    legs = np.hypot(*np.diff(points, axis=0).T)
    assert legs.min() > 20.0 and legs.max() < 35.0
    plan = plan_trial(mission, RunSettings(seed=1, time_limit_s=900.0))
    log = TrialLog(tmp_path / "run", plan)
    try:
        summary = log.finish(run_trial(plan, log.observers))
    finally:
        log.close()
    assert (summary["reason"], summary["reached"]) == ("complete", 6)
    assert plot_trial(tmp_path / "run", tmp_path / "trial.png").is_file()  # `bt-nav plot trial` draws it


def test_a_mission_names_a_world_folder_relative_to_itself(
    worlds: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    world = load_world(worlds / "park")
    lat, lon = world.frame.to_geodetic(np.array([-39.0, 39.0]), np.array([-32.0, -32.0]))
    relative = Path(os.path.relpath(worlds / "park", tmp_path / "missions")).as_posix()
    mission_file = _mission(tmp_path / "missions" / "own.yaml", relative, lat, lon)
    monkeypatch.chdir(worlds)  # any folder but the mission's
    assert run_cli(["validate", str(mission_file)], monkeypatch, capsys) == 0, capsys.readouterr().err
    mission = load_mission(mission_file)
    assert mission.world == os.path.normpath(worlds / "park")
    assert plan_trial(mission, RunSettings()).world == mission.world


def test_a_world_on_bt_nav_worlds_is_found_by_name(
    worlds: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    monkeypatch.setenv(WORLDS_VARIABLE, os.pathsep.join([str(tmp_path / "none"), str(worlds)]))
    assert unknown_variables(os.environ) == []  # not warned about as a misspelt setting
    world = load_world("park")
    assert world.name == "park" and load_world("encinitas").name == "encinitas"  # shipped worlds still found
    lat, lon = world.frame.to_geodetic(np.array([-39.0, 39.0]), np.array([-32.0, -32.0]))
    mission_file = _mission(tmp_path / "by_name.yaml", "park", lat, lon)
    assert run_cli(["validate", str(mission_file)], monkeypatch, capsys) == 0, capsys.readouterr().err
    assert load_mission(mission_file).world == "park"
    monkeypatch.delenv(WORLDS_VARIABLE)
    assert run_cli(["validate", str(mission_file)], monkeypatch, capsys) == 2
    assert "unknown world 'park'; known: aldrich, encinitas" in capsys.readouterr().err


def test_a_world_without_routes_has_no_route_start(
    worlds: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    world = load_world(worlds / "park")
    lat, lon = world.frame.to_geodetic(np.array([-39.0, 39.0]), np.array([-32.0, -32.0]))
    mission_file = _mission(tmp_path / "no_start.yaml", str(worlds / "park"), lat, lon, start=None)
    assert run_cli(["validate", str(mission_file)], monkeypatch, capsys) == 2
    assert capsys.readouterr().err.splitlines() == [
        f"{mission_file}:2:8: world '{worlds / 'park'}' has no routes, so no route start pose (`start:"
        " route_start`, the default): set `start: first_waypoint` or a pose {lat_deg, lon_deg, heading_deg}"
    ]


def test_a_track_off_the_world_or_malformed_is_one_line(
    worlds: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    world = load_world(worlds / "park")
    far = _gpx(tmp_path / "far.gpx", world, [(-39.0, -31.0), (0.0, 90.0)])
    args = [
        "world",
        "route",
        "--from-gpx",
        str(far),
        "--world",
        str(worlds / "park"),
        "--out",
        str(tmp_path / "m.yaml"),
    ]
    assert run_cli(args, monkeypatch, capsys) == 2
    err = capsys.readouterr().err
    expected = (
        r": point 2 \(lat .*\) is 57 m from the nearest sidewalk of world 'park'; a track may stray at most"
    )
    assert re.fullmatch(rf"error: {re.escape(str(far))}{expected} 25 m from them\n", err), err
    broken = tmp_path / "broken.gpx"
    broken.write_text(
        '<?xml version="1.0"?>\n<gpx version="1.1">\n<trk><trkseg><trkpt lat="1" lon="2"></trkseg>\n'
    )
    args[3] = str(broken)
    assert run_cli(args, monkeypatch, capsys) == 2
    lines = capsys.readouterr().err.splitlines()
    assert len(lines) == 1 and lines[0].startswith(f"{broken}:3:"), lines
    assert not (tmp_path / "m.yaml").exists()


def _mission(
    path: Path, world: str, lat: np.ndarray, lon: np.ndarray, start: str | None = "first_waypoint"
) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    waypoints = "\n".join(
        f"    - {{lat_deg: {a:.7f}, lon_deg: {o:.7f}}}" for a, o in zip(lat, lon, strict=True)
    )
    start_line = "" if start is None else f"start: {start}\n"
    path.write_text(
        f"mission: {{name: own}}\nworld: {world}\nroute:\n  waypoints:\n{waypoints}\n{start_line}"
        "tree: {type: stop}\n"
    )
    return path


def test_a_simulation_of_a_world_without_routes_needs_a_start(worlds: Path) -> None:
    world = load_world(worlds / "park")
    with pytest.raises(
        ConfigError, match="world 'park' has no routes, so no route start pose: start the robot at"
    ):
        Simulation(world)
    assert (
        Simulation(world, start=world.pose_at(world.frame.lat0_deg, world.frame.lon0_deg, 90.0)).route_name
        is None
    )


def test_a_world_with_routes_names_its_default(worlds: Path, tmp_path: Path) -> None:
    folder = tmp_path / "routed"
    folder.mkdir()
    (folder / "world.yaml").write_text(
        (worlds / "park" / "world.yaml").read_text()
        + "starts:\n  r: {lat_deg: 40.0, lon_deg: -105.0, heading_deg: 0.0}\n"
    )
    text = (worlds / "park" / "world.geojson").read_text()
    point = '{"type": "Feature", "properties": {"kind": "waypoint", "route": "r", "index": 0},'
    point += ' "geometry": {"type": "Point", "coordinates": [-105.0, 40.0]}}'
    (folder / "world.geojson").write_text(text.replace('"features": [\n', f'"features": [\n{point},\n', 1))
    with pytest.raises(WorldLoadError) as raised:
        load_world(folder)
    assert [p.message for p in raised.value.problems] == [
        "'default_route': missing: the world has routes ('r'); name the one missions take by default"
    ]
