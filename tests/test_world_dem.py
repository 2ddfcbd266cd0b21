"""`bt-nav world import --dem`: an elevation grid becomes the imported world's ground, checked and copied.

The grids are written here: a plane over the fixture `tests/data/osm/park.osm`'s box (about 120 x 100 m),
rising 2 m per 0.0002 degrees of latitude (about 1 m per 11 m north) and 1 m per 0.0002 degrees of
longitude. Bilinear interpolation is exact on a plane, so the world's heights are the plane's.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from bt_nav.errors import WorldLoadError
from bt_nav.sim.batch import BatchSimulation
from bt_nav.sim.world import Pose, World, load_world
from tests.test_bad_inputs import run_cli
from tests.test_world_import import PARK

CELL_DEG = 0.0002
WEST_DEG, SOUTH_DEG = -105.0010, 39.9992  # the grid's lower-left corner, outside the park's box
COLS, ROWS = 10, 7  # to lon -104.9990, lat 40.0006: the park's box and some


def _plane(lon: np.ndarray, lat: np.ndarray) -> np.ndarray:
    return 100.0 + 10_000.0 * (lat - 40.0) + 5_000.0 * (lon + 105.0)


def _grid_text(west_deg: float = WEST_DEG, rows: int = ROWS, header: str = "cellsize") -> str:
    lon = west_deg + CELL_DEG * (np.arange(COLS) + 0.5)
    lat = SOUTH_DEG + CELL_DEG * (np.arange(ROWS) + 0.5)[::-1]  # north row first
    heights = _plane(lon[None, :], lat[:, None])
    lines = [f"ncols {COLS}", f"nrows {ROWS}", f"xllcorner {west_deg}", f"yllcorner {SOUTH_DEG}",
             f"{header} {CELL_DEG}", "NODATA_value -9999"]  # fmt: skip
    lines += [" ".join(f"{h:.4f}" for h in row) for row in heights[:rows]]
    return "\n".join(lines) + "\n"


def _import(
    folder: Path, dem: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> int:
    return run_cli(
        ["world", "import", str(PARK), "--out", str(folder), "--dem", str(dem)], monkeypatch, capsys
    )


def _imported(
    tmp_path: Path,
    monkeypatch: pytest.MonkeyPatch,
    capsys: pytest.CaptureFixture[str],
    parent: str = "worlds",
) -> Path:
    dem = tmp_path / "park.asc"
    dem.write_text(_grid_text())
    folder = tmp_path / parent / "park"
    assert _import(folder, dem, monkeypatch, capsys) == 0, capsys.readouterr().err
    return folder


def test_the_world_has_the_grids_heights(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    world = load_world(_imported(tmp_path, monkeypatch, capsys))
    east, north = np.array([0.0, -40.0, 35.0, 10.0]), np.array([0.0, 25.0, -30.0, 45.0])
    lat, lon = world.frame.to_geodetic(east, north)
    assert world.elevation_at(east, north) == pytest.approx(_plane(lon, lat), abs=1e-6)
    far_north = world.elevation_at(0.0, 1_000.0)  # beyond the grid: its northernmost centres' height
    top_lat = SOUTH_DEG + CELL_DEG * (ROWS - 0.5)
    assert far_north == pytest.approx(_plane(world.frame.to_geodetic(0.0, 0.0)[1], np.array(top_lat)))


def _climb(world: World) -> tuple[float, float]:
    """Grade and energy of a robot driving north (uphill on the plane) from the frame's origin for 3 s."""
    sim = BatchSimulation(world, start=Pose(0.0, 0.0, 0.0))
    sim.run(round(3.0 / sim.sensors.physics_dt_s), 1700, 1500)
    return float(sim.state.grade[0]), float(sim.state.energy_j[0])


def test_a_robot_driving_uphill_feels_the_grade(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    sloped = load_world(_imported(tmp_path, monkeypatch, capsys))
    flat_folder = tmp_path / "flat"
    assert run_cli(["world", "import", str(PARK), "--out", str(flat_folder)], monkeypatch, capsys) == 0
    grade, energy = _climb(sloped)
    flat_grade, flat_energy = _climb(load_world(flat_folder))
    assert flat_grade == 0.0
    assert grade > 0.05  # the plane rises about 0.09 m per m north
    assert energy > flat_energy


def test_importing_twice_with_a_dem_writes_the_same_bytes(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    first = _imported(tmp_path, monkeypatch, capsys)
    again = _imported(tmp_path, monkeypatch, capsys, parent="elsewhere")
    files = ("world.yaml", "world.geojson", "elevation.asc")
    assert {f: (first / f).read_bytes() for f in files} == {f: (again / f).read_bytes() for f in files}
    assert (first / "elevation.asc").read_bytes() == (tmp_path / "park.asc").read_bytes()
    assert "elevation:\n  model: grid\n  file: elevation.asc\n" in (first / "world.yaml").read_text()


def test_a_missing_elevation_file_is_located_in_world_yaml(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    folder = _imported(tmp_path, monkeypatch, capsys)
    (folder / "elevation.asc").unlink()
    with pytest.raises(WorldLoadError, match=r"world\.yaml:\d+:\d+: 'elevation.file': no elevation file"):
        load_world(folder)


BAD_GRIDS = {
    "bad header": (_grid_text(header="celsize"), "{file}:5:1: unknown header key 'celsize'"),
    "a row short": (_grid_text(rows=ROWS - 1), "{file}:12:1: expected nrows = 7 rows of heights, found 6"),
    "a bad number": (_grid_text().replace("101.5000", "1o1", 1), "not a number: '1o1'"),
    "a NODATA cell": (_grid_text().replace("101.5000", "-9999", 1), "a NODATA cell (-9999)"),
    "west of the park": (_grid_text(west_deg=WEST_DEG - 0.001), "error: {file}: the elevation grid covers"),
}


@pytest.mark.parametrize("name", sorted(BAD_GRIDS))
def test_a_bad_grid_is_one_line_and_exit_2(
    name: str, tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    text, expected = BAD_GRIDS[name]
    dem = tmp_path / "bad.asc"
    dem.write_text(text)
    folder = tmp_path / "park"
    assert _import(folder, dem, monkeypatch, capsys) == 2
    lines = capsys.readouterr().err.splitlines()
    assert len(lines) == 1 and expected.format(file=dem) in lines[0], lines
    assert not folder.exists()  # nothing written
