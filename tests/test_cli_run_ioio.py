"""`bt-nav run --driver ioio`: the command line drives a (fake) IOIO board with a (fake) phone's sensors."""

from __future__ import annotations

import socket
import subprocess
import sys
import threading
from pathlib import Path

from bt_nav.missions.loader import dump_tree, load_mission
from bt_nav.testing.fake_ioio import FakeIoioBoard
from bt_nav.testing.fake_phone import FakeBridgePhone
from tests.geometry import ORIGIN, offset

ROOT = Path(__file__).parents[1]
TOKEN = "test-token-123"


def _free_port() -> int:
    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        return int(probe.getsockname()[1])


def _bt_nav(args: list[str], timeout_s: float) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-m", "bt_nav", *args], capture_output=True, text=True, cwd=ROOT,
                          timeout=timeout_s)  # fmt: skip


def _mission(tmp_path: Path) -> Path:
    """One inline waypoint 30 m north of ORIGIN, with the shipped default tree."""
    tree = dump_tree(load_mission(ROOT / "trees" / "encinitas_low.yaml").tree_spec)
    lat, lon = offset(*ORIGIN, 0.0, 30.0)
    path = tmp_path / "field_test.yaml"
    path.write_text(
        "mission: {name: field_test}\n"
        f"route: {{waypoints: [{{lat_deg: {lat}, lon_deg: {lon}, name: Gate}}]}}\n"
        "patience: {serotonin: high}\n"
        "control: {rate_hz: 10.0, time_limit_s: 30.0}\n" + tree
    )
    return path


def _walk_the_phone_north(port: int, stop: threading.Event) -> None:
    """The phone reports a position that walks north toward the waypoint, and a north heading."""
    phone = None
    while phone is None and not stop.is_set():
        try:
            phone = FakeBridgePhone(("127.0.0.1", port), TOKEN)
        except OSError:
            stop.wait(0.05)
    metres = 0.0
    while phone is not None and not stop.is_set():
        try:
            phone.send_gps(*offset(*ORIGIN, 0.0, metres))
            phone.send_heading(349.0)  # magnetic; the robot adds about +11.4 deg of declination
        except OSError:
            break
        metres += 1.0
        stop.wait(0.1)


def test_run_drives_the_board_from_phone_sensors_and_ends_neutral(tmp_path: Path) -> None:
    board = FakeIoioBoard()
    port = board.start()
    for sonar_pin in (42, 43, 44):
        board.set_sonar_inches(sonar_pin, 254.0)  # nothing in range
    bridge_port = _free_port()
    stop = threading.Event()
    walker = threading.Thread(target=_walk_the_phone_north, args=(bridge_port, stop), daemon=True)
    walker.start()
    try:
        args = [
            "run",
            str(_mission(tmp_path)),
            "--driver",
            "ioio",
            "--port",
            port,
            "--phone",
            f"127.0.0.1:{bridge_port}",
            "--phone-token",
            TOKEN,
            "--out",
            str(tmp_path / "run"),
        ]
        done = _bt_nav(args, timeout_s=90)
    finally:
        stop.set()
        walker.join(timeout=5)
        board.stop()
    assert done.returncode == 0, done.stdout[-2000:] + done.stderr[-2000:]
    assert "field_test: complete" in done.stdout
    duty_commands = [c for c in board.received if c.opcode == 0x09]
    assert duty_commands, "the board received PWM duty cycles"
    assert board.sessions == 1


def test_ioio_without_a_port_is_a_plain_error(tmp_path: Path) -> None:
    args = ["run", str(_mission(tmp_path)), "--driver", "ioio"]
    done = _bt_nav(args, timeout_s=60)
    assert done.returncode == 2
    assert "needs the board's serial URL" in done.stderr and "Traceback" not in done.stderr
