"""The phone bridge on a hostile network: idle and slow peers, caps, sessions, field checks."""

from __future__ import annotations

import logging
import math
import socket
import struct
import threading
from collections.abc import Iterator

import numpy as np
import py_trees
import pytest
from py_trees.common import Access, Status

from bt_nav.blackboard import keys
from bt_nav.blackboard.command import MotorCommand
from bt_nav.blackboard.mission import MissionState, Waypoint
from bt_nav.blackboard.sensors import SensorSnapshot
from bt_nav.clock import Clock, SimClock, WallClock
from bt_nav.drivers import phone
from bt_nav.drivers.sources import CompassReading
from bt_nav.runner import ControlLoop
from bt_nav.testing.fake_phone import FakeBridgePhone
from bt_nav.testing.polling import wait_for

TOKEN = "s3cret-token"
HELLO = phone.encode_bridge(phone.BridgeHello(TOKEN))


def _bridge(clock: Clock, **limits: float) -> phone.PhoneBridge:
    server = phone.PhoneBridge(phone.PhoneBridgeConfig(token=TOKEN, port=0, **limits), clock=clock)
    server.start()
    return server


@pytest.fixture
def sim_clock() -> SimClock:
    return SimClock(100.0)


@pytest.fixture
def bridge(sim_clock: SimClock) -> Iterator[phone.PhoneBridge]:
    """A bridge on a simulated clock: no deadline passes unless a test advances the clock."""
    server = _bridge(sim_clock)
    yield server
    server.close()


def _messages(caplog: pytest.LogCaptureFixture) -> list[str]:
    return [record.getMessage() for record in caplog.records]


# --- the must-show: a real phone is not delayed by hostile or stuck peers -----------------------


class _BridgeOnly:
    """A `Driver` whose only sensor is the bridge; commands go nowhere."""

    def __init__(self, bridge: phone.PhoneBridge, clock: Clock) -> None:
        self._bridge = bridge
        self._clock = clock

    def setup(self) -> None:
        """The bridge is already serving."""

    def read(self) -> SensorSnapshot:
        return SensorSnapshot(self._clock.now(), gps=self._bridge.latest_gps())

    def command(self, command: MotorCommand) -> None:
        """No motors."""

    def stop(self) -> None:
        """No motors."""

    def close(self) -> None:
        """The test closes the bridge."""


class _FirstFix(py_trees.behaviour.Behaviour):
    """Notes when a GPS fix first appears on the blackboard, and ends the mission then."""

    def __init__(self) -> None:
        super().__init__("FirstFix")
        self.board = self.attach_blackboard_client()
        self.board.register_key(keys.GPS, access=Access.READ)
        self.board.register_key(keys.MISSION, access=Access.WRITE)
        self.seen_s: float | None = None
        self.clock: Clock | None = None

    def setup(self, **kwargs: object) -> None:
        clock = kwargs["clock"]
        assert isinstance(clock, WallClock)
        self.clock = clock

    def update(self) -> Status:
        assert self.clock is not None
        if self.board.get(keys.GPS) is None:
            self.feedback_message = "waiting for the first fix"
            return Status.RUNNING
        mission: MissionState = self.board.get(keys.MISSION)
        if mission.complete:  # the control loop ticks once more at the end of the mission
            return Status.SUCCESS
        self.seen_s = self.clock.now()
        mission.mark_reached(self.seen_s)
        self.feedback_message = "fix on the blackboard"
        return Status.SUCCESS


def test_real_phone_reaches_the_tree_within_1s_past_idle_slow_and_silent_peers(
    caplog: pytest.LogCaptureFixture,
) -> None:
    clock = WallClock()
    server = _bridge(clock, max_pending=64, hello_timeout_s=10.0, silence_timeout_s=10.0)
    idle = [socket.create_connection(server.address) for _ in range(50)]
    slow = FakeBridgePhone(server.address, None)
    slow.trickle(HELLO, interval_s=1.5)
    silent = FakeBridgePhone(server.address, TOKEN)
    assert wait_for(lambda: server.connected)
    root = _FirstFix()
    loop = ControlLoop(_BridgeOnly(server, clock), root, clock, [Waypoint(33.0, -117.0)], rate_hz=100.0,
                       time_limit_s=5.0)  # fmt: skip
    real: list[FakeBridgePhone] = []
    started_s = clock.now()

    def real_phone() -> None:
        real.append(FakeBridgePhone(server.address, TOKEN))
        real[0].send_gps(33.6456, -117.8428, 4.0)

    threading.Thread(target=real_phone, daemon=True).start()
    try:
        with caplog.at_level(logging.INFO):
            result = loop.run()
        assert result.complete and root.seen_s is not None
        assert root.seen_s - started_s < 1.0
        assert server.errors == 0  # every hostile peer was still held while the phone got through
        assert silent.closed_by_peer()  # the newest phone replaced the silent session
    finally:
        for sock in idle:
            sock.close()
        for client in (slow, silent, *real):
            client.close()
        server.close()
    assert any("replaced by a newer session" in message for message in _messages(caplog))


# --- handshake deadline and caps ------------------------------------------------------------------


def test_handshake_deadline_covers_the_whole_handshake(caplog: pytest.LogCaptureFixture) -> None:
    server = _bridge(WallClock(), hello_timeout_s=0.3)
    slow = FakeBridgePhone(server.address, None)
    slow.trickle(HELLO, interval_s=0.05)  # every byte within any per-read timeout, the whole too late
    try:
        with caplog.at_level(logging.ERROR):
            assert slow.closed_by_peer(timeout_s=2.0)
            assert wait_for(lambda: server.errors == 1)
    finally:
        slow.close()
        server.close()
    assert not server.connected
    assert any("no valid HELLO within 0.3 s" in message for message in _messages(caplog))


def test_oldest_unauthenticated_connection_makes_way_for_a_new_one(caplog: pytest.LogCaptureFixture) -> None:
    server = _bridge(SimClock(), max_pending=3)
    peers = [FakeBridgePhone(server.address, None) for _ in range(5)]
    try:
        with caplog.at_level(logging.ERROR):
            assert wait_for(lambda: server.errors == 2)
            assert [peer.closed_by_peer(timeout_s=0.5) for peer in peers[:2]] == [True, True]
            assert not peers[4].closed_by_peer(timeout_s=0.05)
            phone_ = FakeBridgePhone(server.address, TOKEN)  # a real phone still gets in
            assert wait_for(lambda: server.connected)
            phone_.close()
    finally:
        for peer in peers:
            peer.close()
        server.close()
    assert sum("more than 3 unauthenticated connections" in m for m in _messages(caplog)) == 3


def test_bytes_before_hello_are_capped(bridge: phone.PhoneBridge, caplog: pytest.LogCaptureFixture) -> None:
    client = FakeBridgePhone(bridge.address, None)
    camera_header = b"BTNV\x01\x04\x00\x00" + (1 << 20).to_bytes(4, "big")  # within max_payload_bytes
    try:
        with caplog.at_level(logging.ERROR):
            client.send_raw(camera_header + b"\x00" * 500)
            assert client.closed_by_peer()
            assert wait_for(lambda: bridge.errors == 1)
    finally:
        client.close()
    assert any(f"no valid HELLO in the first {phone.HELLO_LIMIT_BYTES} bytes" in m for m in _messages(caplog))


# --- sessions -------------------------------------------------------------------------------------


def test_connect_and_disconnect_are_logged(
    bridge: phone.PhoneBridge, caplog: pytest.LogCaptureFixture
) -> None:
    with caplog.at_level(logging.INFO):
        client = FakeBridgePhone(bridge.address, TOKEN)
        client.send_heading(10.0)
        assert wait_for(lambda: bridge.latest_heading() is not None)
        client.close()
        assert wait_for(lambda: not bridge.connected)
    messages = _messages(caplog)
    assert any("connected (session 1)" in m for m in messages)
    assert any("disconnected: closed by the phone" in m and "1 messages, 0 rejected" in m for m in messages)
    assert bridge.errors == 0


def test_newest_phone_replaces_the_older_session(bridge: phone.PhoneBridge) -> None:
    older = FakeBridgePhone(bridge.address, TOKEN)
    assert wait_for(lambda: bridge.sessions == 1)
    newer = FakeBridgePhone(bridge.address, TOKEN)
    try:
        assert wait_for(lambda: bridge.sessions == 2)
        assert older.closed_by_peer()
        newer.send_gps(33.0, -117.0)
        assert wait_for(lambda: bridge.latest_gps() is not None)
    finally:
        older.close()
        newer.close()
    assert bridge.errors == 0


def test_silent_session_times_out_and_is_logged(
    sim_clock: SimClock, bridge: phone.PhoneBridge, caplog: pytest.LogCaptureFixture
) -> None:
    client = FakeBridgePhone(bridge.address, TOKEN)
    try:
        assert wait_for(lambda: bridge.connected)
        with caplog.at_level(logging.WARNING):
            sim_clock.advance(4.9)  # the default silence timeout is 5 s
            assert not client.closed_by_peer(timeout_s=0.1)
            sim_clock.advance(0.2)
            assert client.closed_by_peer()
        assert not bridge.connected
        again = FakeBridgePhone(bridge.address, TOKEN)  # the phone can come back
        assert wait_for(lambda: bridge.sessions == 2)
        again.close()
    finally:
        client.close()
    assert any("went quiet: nothing for 5 s" in m for m in _messages(caplog))


# --- a session's end drops its readings -----------------------------------------------------------


def _stream_everything(client: FakeBridgePhone, bridge: phone.PhoneBridge) -> None:
    client.send_gps(33.5, -117.5, 4.0)
    client.send_heading(90.0)
    client.send_camera(np.zeros((4, 6, 3), dtype=np.uint8))
    assert wait_for(lambda: None not in _readings(bridge))


def _readings(bridge: phone.PhoneBridge) -> tuple[object, object, object]:
    return bridge.latest_gps(), bridge.latest_heading(), bridge.latest_camera()


@pytest.mark.parametrize("how", ["closed by the phone", "connection reset", "bad input"])
def test_a_session_that_ends_drops_fix_heading_and_frame_within_0_2_s(
    bridge: phone.PhoneBridge, how: str
) -> None:
    sock = socket.create_connection(bridge.address)
    try:
        messages = [
            phone.BridgeHello(TOKEN),
            phone.BridgeGps(33.5, -117.5, 4.0),
            phone.BridgeHeading(90.0),
            phone.BridgeCamera(2, 1, bytes(6)),
        ]
        sock.sendall(b"".join(phone.encode_bridge(message) for message in messages))
        assert wait_for(lambda: None not in _readings(bridge))
        wall = WallClock()
        if how == "closed by the phone":
            sock.close()
        elif how == "connection reset":
            sock.setsockopt(socket.SOL_SOCKET, socket.SO_LINGER, struct.pack("ii", 1, 0))
            sock.close()  # linger 0: an RST, the bridge's recv fails
        else:
            sock.sendall(phone.encode_bridge(phone.BridgeHello(TOKEN)))  # a second HELLO: dropped
        assert wait_for(lambda: _readings(bridge) == (None, None, None), timeout_s=0.2)
        assert wall.now() < 0.2 and not bridge.connected
    finally:
        sock.close()


def test_a_silent_session_drops_its_readings_when_it_times_out(
    sim_clock: SimClock, bridge: phone.PhoneBridge
) -> None:
    client = FakeBridgePhone(bridge.address, TOKEN)
    try:
        _stream_everything(client, bridge)
        sim_clock.advance(5.1)  # past silence_timeout_s: the fix is stale, then gone with the session
        assert wait_for(lambda: _readings(bridge) == (None, None, None), timeout_s=0.2)
    finally:
        client.close()


def test_a_newer_session_keeps_the_readings_of_the_one_it_replaces(bridge: phone.PhoneBridge) -> None:
    older = FakeBridgePhone(bridge.address, TOKEN)
    newer: FakeBridgePhone | None = None
    try:
        _stream_everything(older, bridge)
        held = _readings(bridge)
        newer = FakeBridgePhone(bridge.address, TOKEN)
        assert wait_for(lambda: bridge.sessions == 2) and older.closed_by_peer()
        assert _readings(bridge) == held  # the phone carries on in its new session
    finally:
        older.close()
        if newer is not None:
            newer.close()


def test_closing_the_bridge_drops_the_readings(bridge: phone.PhoneBridge) -> None:
    client = FakeBridgePhone(bridge.address, TOKEN)
    try:
        _stream_everything(client, bridge)
        bridge.close()
        assert _readings(bridge) == (None, None, None)
    finally:
        client.close()


# --- field checks -----------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("message", "reason"),
    [
        (phone.BridgeGps(0.0, 0.0, 5.0), "(0, 0)"),
        (phone.BridgeGps(33.0, -117.0, 3.4e38), "accuracy"),
        (phone.BridgeGps(33.0, -117.0, 1000.5), "accuracy"),
        (phone.BridgeGps(33.0, -117.0, -1.0), "accuracy"),
        (phone.BridgeGps(33.0, -117.0, math.nan), "non-finite"),
        (phone.BridgeGps(math.inf, -117.0, 3.0), "non-finite"),
        (phone.BridgeGps(90.5, -117.0, 3.0), "out of range"),
        (phone.BridgeGps(33.0, -180.5, 3.0), "out of range"),
        (phone.BridgeHeading(1e30), "out of range"),
        (phone.BridgeHeading(-361.0), "out of range"),
        (phone.BridgeHeading(math.nan), "not finite"),
    ],
)
def test_field_problem_names_the_bad_value(message: phone.BridgeMessage, reason: str) -> None:
    problem = phone.field_problem(message)
    assert problem is not None and reason in problem


@pytest.mark.parametrize(
    "message",
    [
        phone.BridgeGps(90.0, 180.0, 0.0),
        phone.BridgeGps(-90.0, -180.0, 1000.0),
        phone.BridgeGps(0.0, 1e-6, 3.0),  # near (0, 0) is a place; exactly (0, 0) is "no fix"
        phone.BridgeHeading(-360.0),
        phone.BridgeHeading(360.0),
        phone.BridgeCamera(1, 1, b"\x00\x00\x00"),
    ],
)
def test_field_problem_accepts_the_boundaries(message: phone.BridgeMessage) -> None:
    assert phone.field_problem(message) is None


def test_rejected_values_are_logged_once_per_run_and_never_reach_the_robot(
    bridge: phone.PhoneBridge, caplog: pytest.LogCaptureFixture
) -> None:
    client = FakeBridgePhone(bridge.address, TOKEN)
    try:
        with caplog.at_level(logging.WARNING):
            for _ in range(3):
                client.send_gps(0.0, 0.0, 5.0)
            client.send_heading(1e30)
            assert wait_for(lambda: bridge.rejected == 4)
            assert bridge.latest_gps() is None and bridge.latest_heading() is None
            client.send_gps(33.5, -117.5, 4.0)  # the session goes on
            client.send_heading(-90.0)
            assert wait_for(lambda: bridge.latest_heading() is not None)
            fix, heading = bridge.latest_gps(), bridge.latest_heading()
    finally:
        client.close()
    assert fix is not None and (fix.lat_deg, fix.lon_deg) == (33.5, -117.5)
    assert heading == CompassReading(270.0, "magnetic", 100.0)
    rejections = [m for m in _messages(caplog) if "rejected a message" in m]
    assert len(rejections) == 2 and "(0, 0)" in rejections[0] and "1e+30" in rejections[1]
    assert bridge.errors == 0


def test_token_rules_are_checked_in_bytes() -> None:
    with pytest.raises(ValueError, match=r"8\.\.64 bytes"):
        phone.PhoneBridgeConfig(token="short")
    with pytest.raises(ValueError, match=r"8\.\.64 bytes"):
        phone.PhoneBridgeConfig(token="é" * 40)  # 40 characters, 80 bytes
    assert phone.PhoneBridgeConfig(token="é" * 32).token == "é" * 32


def test_close_ends_every_connection_promptly(bridge: phone.PhoneBridge) -> None:
    clients = [FakeBridgePhone(bridge.address, TOKEN), FakeBridgePhone(bridge.address, None)]
    assert wait_for(lambda: bridge.connected)
    bridge.close()
    try:
        assert all(client.closed_by_peer(timeout_s=1.0) for client in clients)
    finally:
        for client in clients:
            client.close()
