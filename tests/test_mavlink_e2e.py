"""ArduPilot rovers over MAVLink: `bt-nav run` drives missions on a simulated vehicle, faults end neutral.

The vehicle is `FakeArduPilotRover`, written from the MAVLink specification and ArduPilot's documented
behaviour with pymavlink's ardupilotmega dialect (it shares no code with the driver), its body bt_nav's
simulator; or the same played by `bt-nav mavlink-sim` in its own process. Its log of received messages
shows what bt_nav sent.
"""

from __future__ import annotations

import json
import re
import subprocess
import sys
import threading
import time
from collections.abc import Iterator
from pathlib import Path

import pytest

from bt_nav import geo
from bt_nav.cli.errors import ExitCode
from bt_nav.clock import WallClock
from bt_nav.drivers.sim import SimDriver
from bt_nav.missions.loader import dump_tree, load_mission
from bt_nav.testing.fake_ardupilot import FakeArduPilotRover
from bt_nav.testing.fake_ardupilot_body import SimulatorBody
from bt_nav.testing.fake_ardupilot_model import RoverAutopilot

ROOT = Path(__file__).parents[1]
AHEAD_M = 26.0
"""The waypoint lies this far ahead of the robot's start: 6 m to drive before the 20 m arrival radius."""
MANUAL, HOLD, GUIDED = 0, 4, 15
"""ArduPilot Rover's mode numbers."""
ARM_DISARM, DO_SET_MODE = 400, 176
"""MAV_CMD_COMPONENT_ARM_DISARM and MAV_CMD_DO_SET_MODE."""


def _mission(tmp_path: Path, sim: SimDriver, time_limit_s: float = 60.0) -> Path:
    """One inline waypoint `AHEAD_M` ahead of the simulated robot's start, with the shipped tree."""
    pose = sim.simulation.pose
    lat, lon = geo.destination(*sim.simulation.world.frame.to_geodetic(pose.east_m, pose.north_m),
                               pose.heading_deg, AHEAD_M)  # fmt: skip
    tree = dump_tree(load_mission(ROOT / "trees" / "encinitas_low.yaml").tree_spec)
    path = tmp_path / "rover_test.yaml"
    path.write_text(
        f"mission: {{name: rover_test}}\nworld: encinitas\n"
        f"route: {{waypoints: [{{lat_deg: {lat}, lon_deg: {lon}, name: Gate}}]}}\n"
        f"control: {{rate_hz: 10.0, time_limit_s: {time_limit_s}}}\n" + tree
    )
    return path


def _bt_nav(args: list[str], timeout_s: float = 90.0) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-m", "bt_nav", *args], capture_output=True, text=True, cwd=ROOT,
                          timeout=timeout_s)  # fmt: skip


def _sim() -> SimDriver:
    return SimDriver.for_world("encinitas", seed=0, clock=WallClock())


@pytest.fixture
def vehicle(request: pytest.FixtureRequest) -> Iterator[tuple[FakeArduPilotRover, RoverAutopilot, SimDriver]]:
    sim = _sim()
    rover = RoverAutopilot(SimulatorBody(sim), heartbeat_hz=getattr(request, "param", 1.0))
    rover.force_mode(HOLD)  # as a rover waiting on the field is: bt_nav must set MANUAL itself
    fake = FakeArduPilotRover(rover)
    fake.start()
    yield fake, rover, sim
    fake.stop()


def _hardware(tmp_path: Path, url: str, options: str = "") -> Path:
    path = tmp_path / "rover.yaml"
    sensors = "gps: mavlink\nheading: mavlink\nsonar: mavlink\n"
    path.write_text(f'motors: {{mavlink: "{url}"{options}}}\n' + sensors)
    return path


def _run(tmp_path: Path, hardware: Path, mission: Path) -> subprocess.CompletedProcess[str]:
    return _bt_nav(
        ["run", str(mission), "--hardware", str(hardware), "--no-live", "--out", str(tmp_path / "run")]
    )


def _overrides(fake: FakeArduPilotRover) -> list[tuple[float, int, int]]:
    """(time, throttle ch3, steering ch1) of every RC_CHANNELS_OVERRIDE received."""
    return [
        (m.time_s, m.fields["chan3_raw"], m.fields["chan1_raw"])
        for m in fake.received("RC_CHANNELS_OVERRIDE")
    ]


def _commands(fake: FakeArduPilotRover, command: int) -> list[list[float]]:
    return [
        [m.fields[f"param{i}"] for i in range(1, 3)]
        for m in fake.received("COMMAND_LONG")
        if m.fields["command"] == command
    ]


def _events(tmp_path: Path) -> list[dict[str, object]]:
    lines = (tmp_path / "run" / "events.jsonl").read_text().splitlines()
    return [json.loads(line) for line in lines]


def test_a_mission_completes_on_the_test_vehicle_which_logs_arm_manual_overrides_and_disarm(
    tmp_path: Path, vehicle: tuple[FakeArduPilotRover, RoverAutopilot, SimDriver]
) -> None:
    fake, rover, sim = vehicle
    done = _run(tmp_path, _hardware(tmp_path, fake.url), _mission(tmp_path, sim))
    assert done.returncode == 0, done.stdout[-3000:] + done.stderr[-3000:]
    assert "rover_test: complete" in done.stdout
    assert [1.0] in [p[:1] for p in _commands(fake, ARM_DISARM)]  # armed
    assert _commands(fake, ARM_DISARM)[-1][:1] == [0.0]  # and disarmed at the end
    assert any(p[1] == MANUAL for p in _commands(fake, DO_SET_MODE))
    overrides = _overrides(fake)
    driving = [t for t, throttle, _ in overrides if throttle > 1500]
    assert driving, "the tree drove the rover"
    rate_hz = (len(driving) - 1) / (driving[-1] - driving[0])
    assert 7.0 <= rate_hz <= 13.0, f"overrides at {rate_hz:.1f} Hz while driving"
    neutral_then_released = [(throttle, steering) for _, throttle, steering in overrides[-2:]]
    assert neutral_then_released == [(1500, 1500), (0, 0)]  # neutral, then released: none left standing
    assert not rover.armed
    distance_m, _ = sim.simulation.odometry
    assert distance_m > 3.0


def test_arming_refused_is_one_line_exit_4_and_no_override_is_sent(
    tmp_path: Path, vehicle: tuple[FakeArduPilotRover, RoverAutopilot, SimDriver]
) -> None:
    fake, rover, sim = vehicle
    rover.refuse_arming = "Throttle below failsafe"
    done = _run(tmp_path, _hardware(tmp_path, fake.url), _mission(tmp_path, sim))
    assert done.returncode == ExitCode.FAULT
    errors = [line for line in done.stderr.splitlines() if line.startswith("error:")]
    assert len(errors) == 1 and "Throttle below failsafe" in errors[0], done.stderr
    assert "Traceback" not in done.stderr
    assert _overrides(fake) == []


SILENCE_HEARTBEAT_HZ = 10.0
"""The silence tests hurry the vehicle's HEARTBEAT and shorten the driver's timeout to 0.5 s, so that a
1 s silence is always a drop: at ArduPilot's 1 Hz and the default 1.5 s, a 1 s silence is a drop only
when it happens to span two heartbeats. The pause, resume and `link_lost` rules are the same."""


@pytest.mark.parametrize("vehicle", [SILENCE_HEARTBEAT_HZ], indirect=True)
@pytest.mark.parametrize(("silence_s", "reason"), [(1.0, "complete"), (5.0, "link_lost")])
def test_a_silent_vehicle_pauses_the_mission_or_ends_it_link_lost(
    tmp_path: Path,
    vehicle: tuple[FakeArduPilotRover, RoverAutopilot, SimDriver],
    silence_s: float,
    reason: str,
) -> None:
    fake, _, sim = vehicle
    outcome: list[subprocess.CompletedProcess[str]] = []
    mission, hardware = _mission(tmp_path, sim), _hardware(tmp_path, fake.url, ", heartbeat_timeout_s: 0.5")
    runner = threading.Thread(target=lambda: outcome.append(_run(tmp_path, hardware, mission)))
    runner.start()
    deadline = time.monotonic() + 60.0
    while not any(throttle > 1500 for _, throttle, _ in _overrides(fake)) and time.monotonic() < deadline:
        time.sleep(0.02)  # until the robot drives
    fake.go_silent(silence_s)
    runner.join(timeout=90.0)
    done = outcome[0]
    names = [event["event"] for event in _events(tmp_path)]
    summary = json.loads((tmp_path / "run" / "summary.json").read_text())
    assert summary["reason"] == reason, done.stdout[-2000:] + done.stderr[-2000:]
    if reason == "complete":
        assert done.returncode == 0 and {"link_paused", "link_resumed"} <= set(names)
    else:
        assert done.returncode == ExitCode.LINK_LOST and "link_lost" in names
        overrides = [(throttle, steering) for _, throttle, steering in _overrides(fake)]
        assert overrides[-2:] == [(1500, 1500), (0, 0)]  # neutral, then released: none left standing


def test_guided_navigation_hands_the_targets_to_the_autopilot(
    tmp_path: Path, vehicle: tuple[FakeArduPilotRover, RoverAutopilot, SimDriver]
) -> None:
    fake, _, sim = vehicle
    done = _run(tmp_path, _hardware(tmp_path, fake.url, ", navigation: autopilot"), _mission(tmp_path, sim))
    assert done.returncode == 0, done.stdout[-3000:] + done.stderr[-3000:]
    assert any(p[1] == GUIDED for p in _commands(fake, DO_SET_MODE))
    targets = fake.received("SET_POSITION_TARGET_GLOBAL_INT")
    assert targets, "GoToWaypoint's target went to the autopilot"
    assert not [o for o in _overrides(fake) if o[1] > 1500]  # bt_nav never drove it with pulses


def test_a_mission_completes_through_mavlink_sim(tmp_path: Path) -> None:
    command = [sys.executable, "-m", "bt_nav", "mavlink-sim", "--port", "0", "--duration-s", "80"]
    sim = subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, cwd=ROOT)
    try:
        assert sim.stdout is not None
        url = None
        while url is None:
            line = sim.stdout.readline()
            assert line, "mavlink-sim ended before serving"
            match = re.search(r"--port (tcp:127\.0\.0\.1:\d+)", line)
            url = match[1] if match else None
        mission = _mission(tmp_path, _sim())  # mavlink-sim's robot starts where this one does
        done = _bt_nav(["run", str(mission), "--driver", "mavlink", "--port", url, "--no-live", "--out",
                        str(tmp_path / "run")])  # fmt: skip
    finally:
        sim.terminate()
        sim.wait(timeout=10)
    assert done.returncode == 0, done.stdout[-3000:] + done.stderr[-3000:]
    assert "rover_test: complete" in done.stdout
