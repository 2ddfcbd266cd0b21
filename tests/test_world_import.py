"""`bt-nav world import`: an OpenStreetMap extract becomes a world folder that loads, the same every time.

The fixture `tests/data/osm/park.osm` is a hand-made park of about 120 x 100 m with one object of every
tag class the importer reads (`bt_nav.sim.osm_tags`) and a few it leaves out (a pond, steps, a kerb).
"""

from __future__ import annotations

import json
from collections import Counter
from pathlib import Path

import numpy as np
import pytest
import shapely

from bt_nav.sim import osm_tags
from bt_nav.sim.box_clip import Box, clip_line, clip_polygon
from bt_nav.sim.world import load_world
from tests.test_bad_inputs import run_cli

PARK = Path(__file__).parent / "data" / "osm" / "park.osm"


def _import(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str], *extra: str
) -> Path:
    out = tmp_path / "worlds" / "park"
    code = run_cli(["world", "import", str(PARK), "--out", str(out), *extra], monkeypatch, capsys)
    assert code == 0, capsys.readouterr().err
    return out


def _features(folder: Path) -> list[dict[str, object]]:
    features: list[dict[str, object]] = json.loads((folder / "world.geojson").read_text())["features"]
    return features


def test_the_fixture_becomes_a_world_with_every_tag_class(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    folder = _import(tmp_path, monkeypatch, capsys)
    world = load_world(folder)
    assert (world.name, world.default_route, world.routes, world.starts) == ("park", None, {}, {})
    props = [f["properties"] for f in _features(folder)]
    by_osm: dict[str, list[dict[str, object]]] = {}
    for p in props:
        if isinstance(p, dict) and "osm" in p:
            by_osm.setdefault(str(p["osm"]), []).append(p)
    assert {
        osm: [p["width_m"] for p in found] for osm, found in by_osm.items() if found[0]["kind"] == "sidewalk"
    } == {
        "way/102": [2.0],  # width=2 m on a closed footway: a loop, not an area
        "way/103": [1.5],  # footway=sidewalk, no width: the default
        "way/104": [2.5],  # width=2.5
        "way/105": [3.0],  # a cycleway's default
        "way/106": [1.981],  # width=6'6"
    }
    terrain = {osm: found[0]["terrain"] for osm, found in by_osm.items() if found[0]["kind"] == "terrain"}
    assert terrain == {"way/101": "grass", "way/108": "grass", "relation/501": "rough", "way/111": "rough",
                       "way/107": "sidewalk", "way/112": "sidewalk"}  # fmt: skip
    obstacles = Counter(str(p["name"]) for p in props if isinstance(p, dict) and p["kind"] == "obstacle")
    assert obstacles == {"tree": 9, "building": 1, "wall": 1, "fence": 1, "hedge": 1, "bench": 2,
                         "waste basket": 1, "bollard": 1}  # fmt: skip
    assert len(by_osm["way/114"]) == 6  # a 40 m tree row: a tree every 8 m, both ends
    assert by_osm["node/91"][0]["radius_m"] == round(2.5 / (2 * np.pi), 3)  # circumference=2.5
    assert by_osm["way/118"][0]["thickness_m"] == 1.2  # the hedge's width
    assert not {"way/113", "way/119", "way/125"} & set(by_osm)  # the pond, the kerb, the steps
    zones = [str(p["name"]) for p in props if isinstance(p, dict) and p["kind"] == "gps_zone"]
    assert "beside a building" in zones and any(z.startswith("tree canopy") for z in zones)
    box = Box(-105.0007026, 39.9995497, -104.9992974, 40.0004503)  # the file's <bounds>
    south_walk = next(f for f in _features(folder) if f["properties"]["osm"] == "way/103")  # type: ignore[index]
    assert box.contains(np.array(south_walk["geometry"]["coordinates"])).all()  # type: ignore[index]
    mapped = np.concatenate([np.array(f["geometry"]["coordinates"]).reshape(-1, 2) for f in _features(folder)
                             if f["properties"]["kind"] != "gps_zone"])  # type: ignore[index]  # fmt: skip
    middle = (mapped.min(axis=0) + mapped.max(axis=0)) / 2.0
    assert (world.frame.lon0_deg, world.frame.lat0_deg) == pytest.approx(tuple(middle), abs=1e-6)


def test_importing_twice_writes_the_same_bytes(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    first = _import(tmp_path, monkeypatch, capsys)
    files = {name: (first / name).read_bytes() for name in ("world.yaml", "world.geojson")}
    again = _import(tmp_path, monkeypatch, capsys, "--force")
    assert {name: (again / name).read_bytes() for name in files} == files
    other = tmp_path / "elsewhere" / "park"
    assert run_cli(["world", "import", str(PARK), "--out", str(other)], monkeypatch, capsys) == 0
    assert {name: (other / name).read_bytes() for name in files} == files


def test_a_box_cuts_the_map(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    folder = _import(
        tmp_path, monkeypatch, capsys, "--bbox", "39.9995,-105.0001,40.0005,-104.999"
    )  # east half
    kept = [f for f in _features(folder) if f["properties"]["kind"] != "gps_zone"]  # type: ignore[index]
    west = min(float(np.array(f["geometry"]["coordinates"]).reshape(-1, 2)[:, 0].min()) for f in kept)  # type: ignore[index]
    assert west == pytest.approx(-105.0001, abs=1e-7)  # lines and areas end at the box's west edge
    assert {"way/101", "way/102", "way/104", "way/111"} <= {f["properties"]["osm"] for f in kept}  # type: ignore[index]
    assert "way/114" not in {f["properties"]["osm"] for f in kept}  # type: ignore[index]  # the tree row, west


def test_an_existing_world_is_replaced_only_when_asked(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    folder = _import(tmp_path, monkeypatch, capsys)
    assert run_cli(["world", "import", str(PARK), "--out", str(folder)], monkeypatch, capsys) == 2
    assert capsys.readouterr().err.splitlines() == [
        f"error: {folder}: already holds a world (world.yaml, world.geojson): pass --force to replace it"
    ]


def _spread_3_km(path: Path) -> None:
    lines = [line for line in PARK.read_text().splitlines() if "<bounds" not in line]  # no box to cut to
    corner = 'lat="40.0002882" lon="-104.9995316"'  # the loop's north-east corner, moved 3 km north-east
    path.write_text("\n".join(lines).replace(corner, 'lat="40.0302882" lon="-104.9595316"'))


def _too_large(path: Path) -> None:
    with path.open("wb") as stream:
        stream.truncate((64 << 20) + 1)  # sparse: no disk used


def _no_paths(path: Path) -> None:
    path.write_text(PARK.read_text().replace('k="highway"', 'k="was_highway"'))


def _truncated(path: Path) -> None:
    path.write_text(PARK.read_text()[:3000])


BAD_MAPS = {
    "malformed": ('<?xml version="1.0"?>\n<osm version="0.6">\n <node id="1" lat="40" lon=-105"/>\n</osm>\n',
                  "{file}:3:28: not well-formed (invalid token)"),
    "truncated": (_truncated, "{file}:45:3: unclosed token"),
    "empty": ("", "{file}:1:1: no element found"),
    "not OSM": ('<?xml version="1.0"?>\n<gpx version="1.1"/>\n', "error: {file}: not OpenStreetMap XML"),
    "not a map's name": (PARK.read_text(), "error: {file}: not an OpenStreetMap file name"),
    "not PBF": ("PK\x03\x04 a zip, not PBF", "error: {file}: PBF error"),
    "nothing walkable": (_no_paths, "error: {file}: no way tagged highway=footway, highway=path"),
    "too wide": (_spread_3_km, "error: {file}: the map's features and their GPS zones span 3,"),
    "too large": (_too_large, "error: {file}: 64.0 MiB is more than a park's map (at most 64 MiB of .osm)"),
}  # fmt: skip
"""Case: the file's text (or what makes it) and how its one line starts."""


@pytest.mark.parametrize("case", sorted(BAD_MAPS))
def test_a_bad_map_is_one_line_and_exit_2(
    case: str, tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    make, expected = BAD_MAPS[case]
    suffix = {"not a map's name": ".txt", "not PBF": ".osm.pbf"}.get(case, ".osm")
    path = tmp_path / f"map{suffix}"
    if isinstance(make, str):
        path.write_text(make)
    else:
        make(path)
    code = run_cli(["world", "import", str(path), "--out", str(tmp_path / "w")], monkeypatch, capsys)
    err = capsys.readouterr().err
    assert (code, len(err.splitlines())) == (2, 1), err
    assert "Traceback" not in err and err.startswith(expected.format(file=path)), err
    assert not (tmp_path / "w").exists()


def test_nothing_walkable_inside_the_box_names_the_box(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    args = ["world", "import", str(PARK), "--out", str(tmp_path / "w"), "--bbox", "41,-105,41.001,-104.999"]
    assert run_cli(args, monkeypatch, capsys) == 2
    assert "inside the box 41,-105,41.001,-104.999 (S,W,N,E)" in capsys.readouterr().err


@pytest.mark.parametrize("text", ["1,2,3", "40,-105,39,-104", "north,-105,41,-104"])
def test_a_bad_box_is_one_line(
    text: str, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    assert (
        run_cli(["world", "import", str(PARK), "--out", "unused", "--bbox", text], monkeypatch, capsys) == 2
    )
    expected = "error: Expected `--bbox` to be S,W,N,E in degrees (south < north, west < east), actually: "
    assert capsys.readouterr().err == f"{expected}{text!r}\n"


@pytest.mark.parametrize(
    ("text", "metres"),
    [("2", 2.0), ("2.5", 2.5), ("2 m", 2.0), ("3m", 3.0), ("0.01 km", 10.0), ("16'3\"", 4.953),
     ("7'", 2.1336), ("narrow", None), ("2,5", None), ("0", None), ("-1", None), ("1000", None)],
)  # fmt: skip
def test_widths_read_as_the_wiki_writes_them(text: str, metres: float | None) -> None:
    assert osm_tags.parse_length_m(text) == (None if metres is None else pytest.approx(metres))


@pytest.mark.parametrize(
    ("tags", "terrain"),
    [({"leisure": "park"}, "grass"), ({"leisure": "park", "surface": "gravel"}, "rough"),
     ({"natural": "wood"}, "rough"), ({"amenity": "parking"}, "sidewalk"),
     ({"amenity": "parking", "surface": "grass"}, "grass"),
     ({"highway": "footway", "surface": "asphalt"}, None),
     ({"highway": "pedestrian", "area": "yes"}, "sidewalk"), ({"area:highway": "footway"}, "sidewalk"),
     ({"building": "yes", "surface": "concrete"}, None), ({"natural": "water"}, None),
     ({"barrier": "fence", "landuse": "grass"}, None)],
)  # fmt: skip
def test_areas_take_a_terrain_class_by_surface_first(tags: dict[str, str], terrain: str | None) -> None:
    found = osm_tags.terrain_class(tags)
    assert (None if found is None else found[0]) == terrain


def test_lines_and_rings_are_cut_to_the_box() -> None:
    box = Box(0.0, 0.0, 1.0, 1.0)
    out_and_back = np.array([[-1.0, 0.5], [0.5, 0.5], [0.5, 2.0], [0.7, 0.5], [0.8, 0.5]])
    pieces = clip_line(out_and_back, box)
    assert [p.round(3).tolist() for p in pieces] == [[[0.0, 0.5], [0.5, 0.5], [0.5, 1.0]],
                                                     [[0.633, 1.0], [0.7, 0.5], [0.8, 0.5]]]  # fmt: skip
    corner = clip_polygon([np.array([[-1.0, -1.0], [0.5, -1.0], [0.5, 0.5], [-1.0, 0.5], [-1.0, -1.0]])], box)
    assert len(corner) == 1 and shapely.Polygon(corner[0][0]).equals(shapely.box(0.0, 0.0, 0.5, 0.5))
    assert clip_polygon([np.array([[2.0, 2.0], [3.0, 2.0], [3.0, 3.0], [2.0, 2.0]])], box) == []
    u_shape = np.array([[-1, 0.2], [2, 0.2], [2, 0.8], [0.9, 0.8], [0.9, 1.5], [0.1, 1.5], [0.1, 0.8],
                        [-1, 0.8], [-1, 0.2]], dtype=float)  # fmt: skip
    assert len(clip_polygon([u_shape], Box(0.0, 0.0, 1.0, 0.9))) == 1
    two_arms = np.array([[0.2, -1], [0.4, -1], [0.4, 2], [0.6, 2], [0.6, -1], [0.8, -1], [0.8, 3], [0.2, 3],
                         [0.2, -1]], dtype=float)  # fmt: skip
    assert len(clip_polygon([two_arms], Box(0.0, 0.0, 1.0, 1.0))) == 2  # the box cuts it in two pieces
