"""Every class of bad input, through the CLI's entry point: exit 2, one located line, no traceback, fast.

The corpus is `tests/data/bad_inputs/` (see its README); inputs too big, deep or odd to commit (a 5 GB
sparse file, 100,000 nested arrays, a symlink loop, a FIFO) are made in `tmp_path`. Each case runs
`bt_nav.cli.main.main` in this process under a CPU-time alarm, so a hang fails the test instead of
stalling the suite, and a busy machine does not.
"""

from __future__ import annotations

import contextlib
import os
import shutil
import signal
import subprocess
import sys
import types
import zipfile
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from pathlib import Path

import pytest

from bt_nav.cli.main import main
from bt_nav.sim.world import load_world
from bt_nav.trial import RUN_NAME_CHARS

DATA = Path(__file__).parent / "data"
CORPUS = DATA / "bad_inputs"
STRAIGHT = DATA / "worlds" / "straight"
MISSION = CORPUS / "mission.yaml"
CPU_LIMIT_S = 5.0
WALL_LIMIT_S = 60.0
"""A case must finish within 5 s of CPU; the wall-clock limit only catches a case blocked on I/O."""

RUN_WITH_WORLD = ("run", "{mission}", "--world", "{tmp}/world", "--no-live", "--out", "{tmp}/run")
NOT_UTF8 = "not UTF-8 text (byte 0xe9): save the file as UTF-8"


def _run_mission(name: str) -> tuple[str, ...]:
    return ("run", f"{{corpus}}/{name}", "--no-live", "--out", "{tmp}/run")


def _run_on_robot(phone: str, token: str) -> tuple[str, ...]:
    return ("run", "{mission}", "--driver", "ioio", "--port", "/dev/null", "--phone", phone,
            "--phone-token", token, "--no-live", "--out", "{tmp}/run")  # fmt: skip


def _world_from_corpus(case: str) -> Callable[[Path], None]:
    """A world folder in tmp: the straight test world with the corpus case's file(s) in place."""

    def setup(tmp: Path) -> None:
        shutil.copytree(STRAIGHT, tmp / "world")
        for bad in (CORPUS / case).iterdir():
            shutil.copy(bad, tmp / "world" / bad.name)

    return setup


def _world_with_geojson(write: Callable[[Path], None]) -> Callable[[Path], None]:
    def setup(tmp: Path) -> None:
        shutil.copytree(STRAIGHT, tmp / "world")
        write(tmp / "world" / "world.geojson")

    return setup


def _sparse_5_gb(path: Path) -> None:
    with path.open("r+b") as stream:
        stream.truncate(5 << 30)


def _nested_100k(path: Path) -> None:
    path.write_text("[" * 100_000 + "]" * 100_000)


def _long_number(path: Path) -> None:
    text = STRAIGHT.joinpath("world.geojson").read_text()
    path.write_text(text.replace('"index": 0', '"index": ' + "9" * 5000, 1))


def _symlink_loop(tmp: Path) -> None:
    (tmp / "loop.yaml").symlink_to("loop.yaml")
    (tmp / "top.yaml").write_text("tree:\n  type: subtree\n  file: loop.yaml\n")


def _fifo(tmp: Path) -> None:
    os.mkfifo(tmp / "pipe.yaml")


def _file_in_the_way(tmp: Path) -> None:
    (tmp / "taken").write_text("not a folder\n")


def _unwritable_parent(tmp: Path) -> None:
    (tmp / "locked").mkdir(mode=0o500)


def _not_a_checkpoint_archive(tmp: Path) -> None:
    with zipfile.ZipFile(tmp / "fake.pt", "w") as archive:
        archive.writestr("fake/data.pkl", b"hello")


UNWRITABLE_OUT = "/sys/bt-nav-corpus/run" if os.geteuid() == 0 else "{tmp}/locked/run"
"""A folder that cannot be created: root ignores file modes, so for root one under /sys."""


@dataclass(frozen=True)
class Case:
    """A command line (with {tmp}, {corpus}, {mission} filled in) and the one line it must print."""

    args: tuple[str, ...]
    line: str
    setup: Callable[[Path], None] | None = None
    env: dict[str, str] = field(default_factory=dict)
    prefix: bool = False
    """`line` is only the start of the line (the rest is the operating system's or torch's wording)."""


WORLD_YAML, WORLD_GEOJSON = "{tmp}/world/world.yaml", "{tmp}/world/world.geojson"
CASES: dict[str, Case] = {
    # world files
    "world_alias_bomb": Case(
        RUN_WITH_WORLD, f"{WORLD_YAML}:20:47: more than 16 aliases: write the values out"
    ),
    "world_latin1_byte": Case(RUN_WITH_WORLD, f"{WORLD_GEOJSON}:4:97: {NOT_UTF8}"),
    "world_unhashable_key": Case(
        RUN_WITH_WORLD, f"{WORLD_YAML}:8:3: a mapping key must be a plain name, not a collection"
    ),
    "world_bad_date": Case(
        RUN_WITH_WORLD,
        f"{WORLD_YAML}:6:7: 'date': Input should be a valid date or datetime, month value is outside"
        " expected range of 1-12, actually: '2025-13-45'",
    ),
    "world_fine_raster": Case(
        RUN_WITH_WORLD,
        f"{WORLD_YAML}:8:22: 'raster_resolution_m': 0.001 m cells over the world's 90 x 10 m (east x north)"
        " make 90,000 x 10,000 cells, more than the 67,108,864 allowed: use larger cells",
    ),
    "world_far_obstacle": Case(
        RUN_WITH_WORLD,
        f"{WORLD_GEOJSON}:5:119: 'features[3].geometry.coordinates': position (lat -33.856800,"
        " lon 151.215300) is 12,108 km from"
        " the world's reference point; a world reaches at most 5 km from it",
    ),
    "world_duplicate_key": Case(
        RUN_WITH_WORLD, f"{WORLD_YAML}:8:1: duplicate key 'margin_m' (first at line 7, column 1)"
    ),
    "world_not_finite": Case(
        RUN_WITH_WORLD,
        f"{WORLD_YAML}:12:34: 'elevation.base_m': Input should be a finite number, actually: nan",
    ),
    "world_huge_index": Case(
        RUN_WITH_WORLD,
        f"{WORLD_GEOJSON}:4:82: 'features[2].properties.index': Input should be less than 10000,"
        " actually: 99999999",
    ),
    "world_too_many_terrain_classes": Case(
        RUN_WITH_WORLD,
        f"{WORLD_YAML}:10:3: 'terrain_classes': Dictionary should have at most 256 items after validation,"
        " not more",
    ),
    "world_geojson_geometry_type": Case(
        RUN_WITH_WORLD,
        f"{WORLD_GEOJSON}:2:94: 'features[0].geometry.type': unknown type 'MultiLineString' (did you mean"
        " 'LineString'?); known: 'Point', 'LineString', 'Polygon'",
    ),
    "world_geojson_missing_property": Case(
        RUN_WITH_WORLD, f"{WORLD_GEOJSON}:2:35: missing required key 'features[0].properties.width_m'"
    ),
    "world_geojson_coordinate_arity": Case(
        RUN_WITH_WORLD,
        f"{WORLD_GEOJSON}:4:131: 'features[2].geometry.coordinates': List should have at least 2 items"
        " after validation, not 1",
    ),
    "world_geojson_duplicate_key": Case(
        RUN_WITH_WORLD, f"{WORLD_GEOJSON}:3:85: duplicate key 'route' (first at line 3, column 56)"
    ),
    "world_sparse_5_gb": Case(
        RUN_WITH_WORLD,
        f"{WORLD_GEOJSON}:1:1: file is larger than the 8 MiB limit",
        _world_with_geojson(_sparse_5_gb),
    ),
    "world_nested_100k": Case(
        RUN_WITH_WORLD,
        f"{WORLD_GEOJSON}:1:65: nested deeper than 64 levels",
        _world_with_geojson(_nested_100k),
    ),
    "world_long_number": Case(
        RUN_WITH_WORLD,
        f"{WORLD_GEOJSON}:3:82: number longer than 100 characters",
        _world_with_geojson(_long_number),
    ),
    # mission files
    "mission_decision_interval": Case(
        _run_mission("mission_decision_interval.yaml"),
        "{corpus}/mission_decision_interval.yaml:5:49: 'patience.decision_interval_s': Input should be"
        " greater than or equal to 0.1, actually: 1e-09",
    ),
    "mission_rate": Case(
        _run_mission("mission_rate.yaml"),
        "{corpus}/mission_rate.yaml:5:20: 'control.rate_hz': Input should be less than or equal to 1000,"
        " actually: 1000000000000.0",
    ),
    "mission_steering_gain": Case(
        _run_mission("mission_steering_gain.yaml"),
        "{corpus}/mission_steering_gain.yaml:7:50: 'steering.gain_us_per_deg': Input should be a finite"
        " number, actually: inf",
    ),
    "mission_pulse_string": Case(
        _run_mission("mission_pulse_string.yaml"),
        "{corpus}/mission_pulse_string.yaml:6:30: 'robot.pulses.throttle_slow_us': Input should be a valid"
        " integer, actually: '1600'",
    ),
    "mission_pulse_range": Case(
        _run_mission("mission_pulse_range.yaml"),
        "{corpus}/mission_pulse_range.yaml:6:30: 'robot.pulses.throttle_fast_us': Input should be less than"
        " or equal to 2000, actually: 2500",
    ),
    "mission_far_waypoint": Case(
        _run_mission("mission_far_waypoint.yaml"),
        "{corpus}/mission_far_waypoint.yaml:6:7: 'route.waypoints[1]' (WP2) is outside world 'encinitas':"
        " position (lat -33.856800, lon 151.215300) is 12,086 km from the world's reference point; a world"
        " reaches at most 5 km from it",
    ),
    "mission_far_from_command_line_world": Case(
        ("run", "{mission}", "--world", "encinitas", "--no-live", "--out", "{tmp}/run"),
        "error: {mission}: waypoint 'WP1' with --world encinitas: position (lat 33.000000,"
        " lon -116.999900) is",
        prefix=True,
    ),
    "mission_duplicate_waypoints": Case(
        _run_mission("mission_duplicate_waypoints.yaml"),
        "{corpus}/mission_duplicate_waypoints.yaml:5:49: duplicate waypoint name 'Gate' (first at line 4,"
        " column 49): give each waypoint its own `name`",
    ),
    "mission_world_name_too_long": Case(
        _run_mission("mission_world_name_too_long.yaml"),
        "{corpus}/mission_world_name_too_long.yaml:2:8: world '" + "w" * 300 + "': not a usable folder name"
        " (File name too long)",
    ),
    "include_symlink_loop": Case(
        ("validate", "{tmp}/top.yaml"),
        "{tmp}/top.yaml:3:9: include 'loop.yaml' is a symbolic link loop or not a valid path",
        _symlink_loop,
    ),
    "mission_is_a_fifo": Case(
        ("validate", "{tmp}/pipe.yaml"),
        "{tmp}/pipe.yaml:1:1: cannot read file: not a regular file (a folder, pipe or device)",
        _fifo,
    ),
    # options, environment, run folder
    "env_rate_inf": Case(
        ("run", "{mission}", "--world", "{straight}", "--no-live", "--out", "{tmp}/run"),
        "error: run settings.rate_hz: Input should be a finite number (got 'inf')",
        env={"BT_NAV_RATE_HZ": "inf"},
    ),
    "phone_token_too_short": Case(
        _run_on_robot("127.0.0.1:5760", "abc"),
        "error: --phone-token: Expected a token of 8..64 bytes, actually: 3",
    ),
    "phone_port_out_of_range": Case(
        _run_on_robot("127.0.0.1:99999", "abcdefgh"),
        "error: --phone: Expected HOST:PORT with a port in 0..65535, actually: '127.0.0.1:99999'",
    ),
    "replay_from_negative": Case(
        ("replay", "{tmp}", "--from", "-5"), "error: Expected `--from` to be a log time >= 0 s, actually: -5"
    ),
    "out_is_a_file": Case(
        ("run", "{mission}", "--world", "{straight}", "--no-live", "--out", "{tmp}/taken"),
        "error: run folder '{tmp}/taken': a file is in the way (--out names a folder)",
        _file_in_the_way,
    ),
    "out_unwritable": Case(
        ("run", "{mission}", "--world", "{straight}", "--no-live", "--out", UNWRITABLE_OUT),
        f"error: run folder '{UNWRITABLE_OUT}': cannot create it: ",
        _unwritable_parent,
        prefix=True,
    ),
    # checkpoints
    "checkpoint_not_a_model": Case(
        ("validate", "{corpus}/not_a_model.pt"),
        "error: checkpoint '{corpus}/not_a_model.pt': not a readable torch checkpoint (not an archive"
        " written by torch.save)",
    ),
    "checkpoint_bad_pickle": Case(
        ("validate", "{tmp}/fake.pt"),
        "error: checkpoint '{tmp}/fake.pt': not a readable torch checkpoint (",
        _not_a_checkpoint_archive,
        prefix=True,
    ),
}


class _TooLong(BaseException):
    """Raised by the timer signal in the middle of a case that runs too long.

    A BaseException, as KeyboardInterrupt is: the control loop turns an Exception into a fault.
    """


def _stop(signum: int, frame: types.FrameType | None) -> None:
    raise _TooLong(f"no answer within {CPU_LIMIT_S} s of CPU ({WALL_LIMIT_S} s of wall clock)")


@contextlib.contextmanager
def _time_limits() -> Iterator[None]:
    handlers = {sig: signal.signal(sig, _stop) for sig in (signal.SIGPROF, signal.SIGALRM)}
    signal.setitimer(signal.ITIMER_PROF, CPU_LIMIT_S)
    signal.setitimer(signal.ITIMER_REAL, WALL_LIMIT_S)
    try:
        yield
    finally:
        signal.setitimer(signal.ITIMER_PROF, 0.0)
        signal.setitimer(signal.ITIMER_REAL, 0.0)
        for sig, handler in handlers.items():
            signal.signal(sig, handler)


def run_cli(args: list[str], monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]) -> int:
    """`bt-nav ARGS` through `main`, as the console script runs it; returns the exit status."""
    monkeypatch.setattr(sys, "argv", ["bt-nav", *args])
    sigterm = signal.getsignal(signal.SIGTERM)
    capsys.readouterr()
    try:
        with _time_limits():
            main()
    except SystemExit as exit_:
        return exit_.code if isinstance(exit_.code, int) else 1
    finally:
        signal.signal(signal.SIGTERM, sigterm)
    return 0


@pytest.mark.parametrize("name", sorted(CASES))
def test_bad_input_exits_2_with_one_located_line(
    name: str, tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    case = CASES[name]
    tmp = tmp_path.resolve()
    if case.setup is not None:
        case.setup(tmp)
    elif (CORPUS / name).is_dir():
        _world_from_corpus(name)(tmp)
    for key, value in case.env.items():
        monkeypatch.setenv(key, value)
    fill = {"tmp": str(tmp), "corpus": str(CORPUS), "mission": str(MISSION), "straight": str(STRAIGHT)}
    code = run_cli([arg.format(**fill) for arg in case.args], monkeypatch, capsys)
    err = capsys.readouterr().err
    assert "Traceback" not in err
    lines = err.splitlines()
    expected = case.line.format(**fill)
    assert code == 2, err
    assert len(lines) == 1, err
    assert lines[0].startswith(expected) if case.prefix else lines[0] == expected, lines[0]


def test_every_corpus_file_has_a_case() -> None:
    corpus = {p.stem for p in CORPUS.iterdir()} - {"README", "mission", "world_bom"}
    assert corpus - {"not_a_model"} <= set(CASES)


def test_a_world_with_byte_order_marks_loads_like_a_mission(tmp_path: Path) -> None:
    _world_from_corpus("world_bom")(tmp_path)
    assert (tmp_path / "world" / "world.yaml").read_bytes().startswith(b"\xef\xbb\xbf")
    assert load_world(tmp_path / "world").routes["line"][0].name == "WP1"


@pytest.mark.parametrize(
    ("name", "folder_part"),
    [
        ("../../x", "x"),
        ('"a\\0b"', "a_b"),
        ("n" * 300, "n" * RUN_NAME_CHARS),
        ("/etc/cron.d/..", "etc_cron.d"),
    ],
    ids=["dot-dot", "NUL", "300 characters", "absolute"],
)
def test_the_default_run_folder_stays_one_folder_under_runs(
    name: str,
    folder_part: str,
    tmp_path: Path,
    monkeypatch: pytest.MonkeyPatch,
    capsys: pytest.CaptureFixture[str],
) -> None:
    mission = tmp_path / "named.yaml"
    mission.write_text(MISSION.read_text().replace("name: corpus", f"name: {name}"))
    monkeypatch.chdir(tmp_path)
    code = run_cli(["run", str(mission), "--world", str(STRAIGHT), "--no-live"], monkeypatch, capsys)
    assert code == 1, capsys.readouterr().err  # the stop tree does not complete the mission
    assert sorted(p.name for p in tmp_path.iterdir()) == ["named.yaml", "runs"]
    (run,) = (tmp_path / "runs").iterdir()
    assert run.name.endswith(f"-{folder_part}-seed0")
    assert (run / "summary.json").is_file()


def test_an_unknown_environment_variable_is_warned_with_the_closest_name(tmp_path: Path) -> None:
    env = {**os.environ, "BT_NAV_SEEED": "3"}
    done = subprocess.run(
        [sys.executable, "-m", "bt_nav", "run", str(MISSION), "--world", str(STRAIGHT), "--no-live",
         "--out", str(tmp_path / "run")],
        capture_output=True, text=True, env=env, timeout=120,
    )  # fmt: skip
    assert done.returncode == 1, done.stderr
    assert done.stderr.splitlines() == [
        "environment variable BT_NAV_SEEED is not a bt-nav setting (did you mean 'BT_NAV_SEED'?); ignored"
    ]
