"""NMEA GPS: real receiver captures (gpsd regression logs, tests/data/nmea), headings, gpsd, faults."""

from __future__ import annotations

import datetime as dt
import json
import logging
import socket
import threading
from collections.abc import Iterator
from pathlib import Path

import pytest
from pynmeagps import NMEAReader

from bt_nav.blackboard.sensors import GpsFix
from bt_nav.clock import SimClock, WallClock
from bt_nav.drivers.nmea import GPSD_WATCH, MAX_JSON_BYTES, UERE_M, NmeaFixParser, NmeaGpsReader
from bt_nav.drivers.sources import CompassReading
from bt_nav.errors import DriverError
from bt_nav.testing import fake_nmea
from bt_nav.testing.fake_nmea import FakeNmeaStream
from bt_nav.testing.polling import wait_for

DATA = Path(__file__).parent / "data" / "nmea"
GGA_BODY = "GPGGA,1,4807.038,N,01131.000,E,1,8,1.0,,M,,M,,"


def capture(name: str) -> bytes:
    """A capture's receiver bytes: gpsd's '#' comment lines stripped, everything else untouched."""
    lines = (DATA / name).read_bytes().splitlines(keepends=True)
    return b"".join(line for line in lines if not line.startswith(b"#"))


def with_checksum(body: str) -> bytes:
    checksum = 0
    for char in body.encode():
        checksum ^= char
    return f"${body}*{checksum:02X}\r\n".encode()


@pytest.mark.parametrize(
    ("name", "fixes", "first", "accuracy_m"),
    [
        # GGA checksums in this capture are broken: only the RMCs count, with the default HDOP
        ("firefly-II.log", 23, (37.2610267, -121.9611817), 5.0 * 2.0),
        ("gp-320fw-2019-04-07-coldboot.log", 2, (48.1499883, 11.5846633), 5.0 * 1.4),
        ("gpsdf.log", 51, (44.0687833, -121.3140691), 5.0 * 0.4),
        ("rx210.log", 40, (50.0023863, 8.6439525), 5.0 * 28.64),
    ],
)
def test_real_captures_give_their_fixes(
    name: str, fixes: int, first: tuple[float, float], accuracy_m: float
) -> None:
    parser = NmeaFixParser(SimClock(12.5))
    result = parser.feed(capture(name))
    assert len(result) == fixes
    assert (result[0].lat_deg, result[0].lon_deg) == pytest.approx(first, abs=1e-6)
    assert result[0].accuracy_m == pytest.approx(accuracy_m)
    assert all(fix.time_s == 12.5 and fix.fresh for fix in result)
    assert all((fix.lat_deg, fix.lon_deg) != (0.0, 0.0) for fix in result)


def test_cold_boot_rejects_spliced_and_corrupt_lines_with_reasons(
    caplog: pytest.LogCaptureFixture,
) -> None:
    parser = NmeaFixParser(SimClock())
    with caplog.at_level(logging.WARNING):
        parser.feed(capture("gp-320fw-2019-04-07-coldboot.log"))
    messages = [record.getMessage() for record in caplog.records]
    assert any("spliced" in message for message in messages)
    assert any("invalid checksum" in message for message in messages)
    assert parser.rejected == len(messages) > 0
    assert parser.no_fix > 0  # quality-0 GGA and void RMC: no fix, never a position at 0,0


def test_void_and_no_fix_sentences_give_no_fix() -> None:
    parser = NmeaFixParser(SimClock())
    lines = [
        with_checksum("GNRMC,184040.00,V,,,,,,,030416,,,N"),
        with_checksum("GNGGA,184041.00,,,,,0,04,28.92,,,,,,"),
        with_checksum("GPGGA,184042.00,0000.0000,N,00000.0000,E,1,04,1.0,,M,,M,,"),
        with_checksum("GPRMC,184043.00,A,4807.038,N,01131.000,E,,,230394,,,N"),
    ]
    assert parser.feed(b"".join(lines)) == []
    assert parser.no_fix == 4


def test_one_fix_per_epoch_with_gga_hdop_and_quality() -> None:
    parser = NmeaFixParser(SimClock())
    stream = (
        with_checksum("GPGGA,123519,4807.038,N,01131.000,E,2,08,0.9,545.4,M,46.9,M,,")
        + with_checksum("GPRMC,123519,A,4807.038,N,01131.000,E,022.4,084.4,230394,003.1,W")
        + with_checksum("GPRMC,123520,A,4807.040,N,01131.000,E,022.4,084.4,230394,003.1,W")
    )
    fixes = parser.feed(stream)
    assert len(fixes) == 2
    assert fixes[0].accuracy_m == pytest.approx(UERE_M[2] * 0.9)
    assert fixes[1].accuracy_m == pytest.approx(UERE_M[1] * 0.9)  # RMC: last GGA's HDOP


def test_vendor_blank_and_other_sentences_are_skipped_silently(
    caplog: pytest.LogCaptureFixture,
) -> None:
    parser = NmeaFixParser(SimClock())
    with caplog.at_level(logging.WARNING):
        fixes = parser.feed(
            b"\r\n\r\n$PGLOR,1,SPS,280930179,0,-1,0,0,12,,*37\r\n"
            + with_checksum("GPGSA,A,3,20,,,,13,31,,04,,,,,02.7,01.4,02.3")
            + with_checksum("GPGGA,123519,4807.038,N,01131.000,E,1,08,0.9,545.4,M,46.9,M,,")
        )
    assert len(fixes) == 1
    assert caplog.records == []


def test_bytes_split_anywhere_give_the_same_fixes() -> None:
    data = capture("gpsdf.log")[:4000]
    whole = NmeaFixParser(SimClock()).feed(data)
    parser = NmeaFixParser(SimClock())
    pieces = [parser.feed(data[i : i + 7]) for i in range(0, len(data), 7)]
    assert [fix for piece in pieces for fix in piece] == whole


def test_over_long_line_is_dropped_and_parsing_continues() -> None:
    parser = NmeaFixParser(SimClock())
    fixes = parser.feed(b"$GPGGA," + b"9" * 500)
    assert parser.buffered <= 160
    fixes += parser.feed(b"\r\n" + with_checksum(GGA_BODY))
    assert len(fixes) == 1
    assert parser.rejected == 1


def test_reader_over_a_gpsd_socket_marks_stale_fixes() -> None:
    server = socket.create_server(("127.0.0.1", 0))
    received: list[bytes] = []

    def gpsd() -> None:
        conn, _ = server.accept()
        with conn:
            received.append(conn.recv(100))
            conn.sendall(b'{"class":"VERSION"}\r\n' + with_checksum(GGA_BODY))
            conn.recv(1)  # hold the connection until the reader closes it

    thread = threading.Thread(target=gpsd, daemon=True)
    thread.start()
    clock = SimClock()
    port = server.getsockname()[1]
    reader = NmeaGpsReader(f"socket://127.0.0.1:{port}", clock=clock, gpsd_watch=True)
    reader.start()
    try:
        deadline = WallClock()
        pause = threading.Event()
        while reader.latest_gps() is None and deadline.now() < 2.0:
            pause.wait(0.005)
        fix = reader.latest_gps()
        assert fix is not None and fix.fresh
        assert received == [GPSD_WATCH]
        clock.advance(2.5)
        stale = reader.latest_gps()
        assert stale is not None and not stale.fresh
        assert reader.latest_heading() is None and reader.latest_camera() is None
    finally:
        reader.close()
        thread.join(timeout=2.0)
        server.close()


def test_reader_reports_an_unopenable_port() -> None:
    with pytest.raises(DriverError, match="/dev/nonexistent-gps: cannot open"):
        NmeaGpsReader("/dev/nonexistent-gps").start()


# --- true headings: HDT and THS -------------------------------------------------------------------


def headings(readings: list[GpsFix | CompassReading]) -> list[float]:
    return [r.heading_deg for r in readings if isinstance(r, CompassReading)]


@pytest.mark.parametrize(
    ("sentence", "expected"),
    [
        (b"$GPHDT,274.07,T*03\r\n", [274.07]),  # a receiver's own line
        (fake_nmea.hdt(12.5), [12.5]),
        (fake_nmea.hdt(360.0), [0.0]),
        (fake_nmea.hdt(None), []),  # empty heading field: no heading
        (fake_nmea.ths(123.45, "A"), [123.45]),  # autonomous
        (fake_nmea.ths(123.45, "E"), [123.45]),  # estimated (dead reckoning)
        (fake_nmea.ths(123.45, "M"), []),  # manual input
        (fake_nmea.ths(123.45, "S"), []),  # simulator
        (fake_nmea.ths(123.45, "V"), []),  # not valid
        (fake_nmea.ths(None, "A"), []),
        (b"$GNTHS,77.0*74\r\n", []),  # no status field at all
    ],
)
def test_hdt_and_ths_give_true_headings_only_when_valid(sentence: bytes, expected: list[float]) -> None:
    parser = NmeaFixParser(SimClock(7.0))
    readings = parser.feed(sentence)
    assert headings(readings) == pytest.approx(expected)
    assert all(isinstance(r, CompassReading) and (r.north, r.time_s) == ("true", 7.0) for r in readings)
    assert (parser.no_heading, parser.rejected) == (1 - len(expected), 0)


@pytest.mark.parametrize(
    ("line", "reason"),
    [
        (fake_nmea.hdt(12.5).replace(b"12.50", b"12.60"), "invalid checksum"),
        (fake_nmea.hdt(400.0), "not in [0, 360]"),
        (fake_nmea.hdt(-5.0), "not in [0, 360]"),
        (fake_nmea.hdt(float("nan")), "not in [0, 360]"),
        (fake_nmea.ths(float("inf"), "A"), "not in [0, 360]"),
        (fake_nmea.nmea_sentence("GNHDT,north,T"), "Incorrect type"),
        (fake_nmea.hdt(12.5)[:9] + fake_nmea.hdt(13.0), "spliced"),
        (fake_nmea.hdt(12.5).replace(b"*", b""), "no checksum"),
    ],
)
def test_corrupted_heading_sentences_are_rejected_with_a_reason(
    line: bytes, reason: str, caplog: pytest.LogCaptureFixture
) -> None:
    parser = NmeaFixParser(SimClock())
    with caplog.at_level(logging.WARNING):
        assert parser.feed(line) == []
        after = parser.feed(fake_nmea.hdt(45.0))  # the stream goes on
    assert headings(after) == [45.0]
    assert parser.rejected == 1
    assert [record.levelno for record in caplog.records] == [logging.WARNING]
    assert reason in caplog.records[0].getMessage()


def test_fixes_and_headings_come_out_in_line_order() -> None:
    parser = NmeaFixParser(SimClock())
    utc = dt.datetime(2026, 6, 1, 12, 0, 1)
    readings = parser.feed(
        fake_nmea.hdt(10.0) + fake_nmea.gga(33.0, -117.0, utc.time()) + fake_nmea.rmc(33.0, -117.0, utc)
        + fake_nmea.ths(20.0)
    )  # fmt: skip
    assert [type(r) for r in readings] == [CompassReading, GpsFix, CompassReading]
    assert headings(readings) == [10.0, 20.0]


# --- gpsd: JSON reports between the NMEA lines -----------------------------------------------------

GPSD_SESSION = (
    b'{"class":"VERSION","release":"3.25","rev":"3.25","proto_major":3,"proto_minor":15}\r\n'
    b'{"class":"DEVICES","devices":[{"class":"DEVICE","path":"/dev/ttyACM0","driver":"u-blox"}]}\r\n'
    b'{"class":"WATCH","enable":true,"json":true,"nmea":true}\r\n'
    b'{"class":"TPV","device":"/dev/ttyACM0","mode":3,"lat":48.1173,"lon":11.5167,"track":10.0}\r\n'
)


def test_gpsd_att_reports_give_true_headings_and_other_reports_are_skipped(
    caplog: pytest.LogCaptureFixture,
) -> None:
    parser = NmeaFixParser(SimClock(3.0), gpsd_json=True)
    with caplog.at_level(logging.WARNING):
        readings = parser.feed(
            GPSD_SESSION
            + b'{"class":"ATT","device":"/dev/ttyACM0","time":"2026-06-01T12:00:00.000Z","heading":123.4}\r\n'
            + fake_nmea.gpsd_att(200.0, mag_st="N")
            + fake_nmea.gpsd_att(210.0, mag_st="M")  # a low warning: still a heading
            + fake_nmea.gpsd_att(220.0, mag_st="C")  # a calibration alarm: none
            + fake_nmea.gpsd_att(None)  # an attitude without heading (pitch and roll only)
            + with_checksum(GGA_BODY)
        )
    assert readings[:3] == [
        CompassReading(123.4, "true", 3.0),
        CompassReading(200.0, "true", 3.0),
        CompassReading(210.0, "true", 3.0),
    ]
    assert isinstance(readings[3], GpsFix) and len(readings) == 4  # fixes still come from the NMEA lines
    assert (parser.no_heading, parser.rejected) == (2, 0)
    assert caplog.records == []


@pytest.mark.parametrize(
    ("line", "reason"),
    [
        (b'{"class":"ATT","heading":12', "malformed JSON"),  # cut short
        (b'{"class":"ATT","heading":12.0,}', "malformed JSON"),
        (b'{"class":"ATT","heading":"north"}', "heading 'north'"),
        (b'{"class":"ATT","heading":true}', "heading True"),
        (b'{"class":"ATT","heading":720.0}', "not in [0, 360]"),
        (b'{"class":"ATT","heading":NaN}', "not in [0, 360]"),
        (b'{"class":"ATT","heading":\xff}', "malformed JSON"),
        (b"{" * 5000 + b"}" * 5000, "malformed JSON"),  # nested past the recursion limit
        (b'{"class":"ATT","pad":"' + b"x" * MAX_JSON_BYTES + b'"}', f"longer than {MAX_JSON_BYTES}"),
    ],
)
def test_malformed_gpsd_json_is_a_logged_rejection(
    line: bytes, reason: str, caplog: pytest.LogCaptureFixture
) -> None:
    parser = NmeaFixParser(SimClock(), gpsd_json=True)
    with caplog.at_level(logging.WARNING):
        assert parser.feed(line + b"\r\n") == []
    assert parser.rejected == 1
    assert reason in caplog.records[0].getMessage()
    assert len(caplog.records[0].getMessage()) < 400  # a long line is logged cut short
    assert headings(parser.feed(fake_nmea.gpsd_att(5.0))) == [5.0]


def test_gpsd_json_split_anywhere_and_without_a_line_end_is_bounded() -> None:
    att = fake_nmea.gpsd_att(33.0) * 3
    parser = NmeaFixParser(SimClock(), gpsd_json=True)
    pieces = [parser.feed(att[i : i + 5]) for i in range(0, len(att), 5)]
    assert headings([r for piece in pieces for r in piece]) == [33.0, 33.0, 33.0]
    parser.feed(b'{"class":"SKY","satellites":[' + b"{}," * (MAX_JSON_BYTES // 3))
    assert parser.buffered <= MAX_JSON_BYTES and parser.rejected == 1


def test_json_lines_are_corrupt_lines_in_a_raw_nmea_stream(caplog: pytest.LogCaptureFixture) -> None:
    parser = NmeaFixParser(SimClock())  # not told gpsd_json: the NMEA path exactly as before
    with caplog.at_level(logging.WARNING):
        assert parser.feed(fake_nmea.gpsd_att(90.0)) == []
    assert parser.rejected == 1 and "does not start with '$'" in caplog.records[0].getMessage()


# --- the fake receiver: written from NMEA 0183, checked against it and against pynmeagps -----------


def test_fake_sentences_follow_nmea_0183() -> None:
    # the GGA example of the NMEA 0183 standard, checksum and all
    example = b"$GPGGA,123519,4807.038,N,01131.000,E,1,08,0.9,545.4,M,46.9,M,,*47\r\n"
    assert fake_nmea.nmea_sentence("GPGGA,123519,4807.038,N,01131.000,E,1,08,0.9,545.4,M,46.9,M,,") == example
    utc = dt.datetime(2026, 6, 1, 23, 59, 59, 990000)
    gga = fake_nmea.gga(-33.8688, 151.2093, utc.time(), quality=4, hdop=0.8)
    assert gga.startswith(b"$GNGGA,235959.99,3352.12800,S,15112.55800,E,4,10,0.80,")
    rmc = fake_nmea.rmc(48.1173, -11.51666667, utc, quality=2)
    assert rmc.startswith(b"$GNRMC,235959.99,A,4807.03800,N,01131.00000,W,") and b",010626," in rmc
    assert fake_nmea.gga(59.99999999999, 0.0, utc.time())[17:29] == b"6000.00000,N"  # never 60 minutes
    for sentence in (gga, rmc, fake_nmea.hdt(1.5), fake_nmea.ths(2.5, "E")):
        message = NMEAReader.parse(sentence.strip(), validate=1)  # an independent parser agrees
        assert message is not None


# --- the reader against the fake receiver over socket:// --------------------------------------------


@pytest.fixture
def receiver() -> Iterator[FakeNmeaStream]:
    stream = FakeNmeaStream().start()
    yield stream
    stream.stop()


def _reader(stream: FakeNmeaStream, clock: SimClock, gpsd: bool = False) -> NmeaGpsReader:
    reader = NmeaGpsReader(stream.url, clock=clock, gpsd_watch=gpsd)
    reader.start()
    assert stream.wait_for_clients()
    return reader


def test_reader_end_to_end_gives_fixes_and_true_headings(receiver: FakeNmeaStream) -> None:
    clock = SimClock(50.0)
    reader = _reader(receiver, clock)
    try:
        receiver.send_fix(33.0337, -117.281, hdop=0.9, quality=2)
        receiver.send_heading(271.5, sentence="THS", status="A")
        assert wait_for(lambda: reader.latest_gps() is not None and reader.latest_heading() is not None)
        fix = reader.latest_gps()
        assert fix is not None and fix.fresh and fix.time_s == 50.0
        assert (fix.lat_deg, fix.lon_deg) == pytest.approx((33.0337, -117.281), abs=1e-7)
        assert fix.accuracy_m == pytest.approx(UERE_M[2] * 0.9)
        assert reader.latest_heading() == CompassReading(271.5, "true", 50.0)
        receiver.send_fix(33.0338, -117.281)
        assert wait_for(lambda: (fix2 := reader.latest_gps()) is not None and fix2.lat_deg > 33.03375)
        assert reader.latest_camera() is None
    finally:
        reader.close()


def test_reader_heading_is_gone_once_stale_and_the_fix_is_marked(receiver: FakeNmeaStream) -> None:
    clock = SimClock()
    reader = _reader(receiver, clock)
    try:
        receiver.send_fix(33.0, -117.0)
        receiver.send_heading(90.0)
        assert wait_for(lambda: reader.latest_heading() is not None and reader.latest_gps() is not None)
        clock.advance(2.0)  # the default stale_after_s
        assert reader.latest_heading() == CompassReading(90.0, "true", 0.0)
        clock.advance(0.01)
        assert reader.latest_heading() is None  # a heading has no fresh flag: absent
        fix = reader.latest_gps()
        assert fix is not None and not fix.fresh  # a fix keeps its rule: held, marked stale
        receiver.send_heading(91.0)
        assert wait_for(lambda: reader.latest_heading() == CompassReading(91.0, "true", 2.01))
    finally:
        reader.close()


def _messages(caplog: pytest.LogCaptureFixture, level: int) -> list[str]:
    return [r.getMessage() for r in caplog.records if r.levelno == level and r.name == "bt_nav.drivers.nmea"]


def test_a_lost_stream_drops_fix_and_heading_at_once_then_the_reader_reconnects(
    receiver: FakeNmeaStream, caplog: pytest.LogCaptureFixture
) -> None:
    reader = _reader(receiver, SimClock())
    wall = WallClock()
    try:
        with caplog.at_level(logging.INFO):
            receiver.send_fix(33.0, -117.0)
            receiver.send_heading(45.0, sentence="THS")
            assert wait_for(lambda: reader.latest_heading() is not None and reader.latest_gps() is not None)
            dropped_s = wall.now()
            receiver.drop_connections()
            assert wait_for(lambda: reader.latest_gps() is None and reader.latest_heading() is None, 0.2)
            assert wall.now() - dropped_s < 0.2
            assert wait_for(lambda: receiver.clients == 1)  # reopened after 0.5 s
            assert wall.now() - dropped_s >= 0.5
            assert reader.latest_gps() is None  # nothing held over the gap
            receiver.send_fix(33.1, -117.0)
            assert wait_for(lambda: reader.latest_gps() is not None)
    finally:
        reader.close()
    lost = _messages(caplog, logging.ERROR)
    assert len(lost) == 1 and "GPS stream lost" in lost[0] and "dropped" in lost[0]
    assert len([m for m in _messages(caplog, logging.INFO) if "GPS stream back after" in m]) == 1


def test_a_receiver_away_for_a_while_is_retried_with_backoff(caplog: pytest.LogCaptureFixture) -> None:
    first = FakeNmeaStream().start()
    port = first.port
    reader = _reader(first, SimClock())
    wall = WallClock()
    second: FakeNmeaStream | None = None
    try:
        with caplog.at_level(logging.DEBUG):
            first.stop()  # the receiver's process ends: nothing listens on the port
            stopped_s = wall.now()
            assert wait_for(lambda: any("still lost" in m for m in _messages(caplog, logging.DEBUG)))
            second = FakeNmeaStream(port=port).start()  # it comes back on the same port
            assert second.wait_for_clients(timeout_s=5.0)
            back_s = wall.now() - stopped_s
            second.send_fix(33.2, -117.0)
            assert wait_for(lambda: reader.latest_gps() is not None)
    finally:
        reader.close()
        if second is not None:
            second.stop()
    # the first attempt failed at 0.5 s; the next waits twice as long, to 1.5 s
    assert 1.4 <= back_s < 3.0
    assert len(_messages(caplog, logging.ERROR)) == 1
    assert len([m for m in _messages(caplog, logging.INFO) if "GPS stream back" in m]) == 1


def test_close_while_the_stream_is_lost_ends_the_retries() -> None:
    stream = FakeNmeaStream().start()
    reader = _reader(stream, SimClock())
    stream.stop()
    wall = WallClock()
    reader.close()
    assert wall.now() < 1.1
    assert not any(thread.name == f"nmea {stream.url}" for thread in threading.enumerate())


def test_reader_over_fake_gpsd_reads_att_headings_and_watches_again_after_a_reconnect() -> None:
    with FakeNmeaStream(gpsd=True) as gpsd:
        clock = SimClock(4.0)
        reader = _reader(gpsd, clock, gpsd=True)
        try:
            gpsd.send_fix(48.1173, 11.5167)
            gpsd.send_att(350.5, mag_st="N")
            assert wait_for(lambda: reader.latest_heading() is not None and reader.latest_gps() is not None)
            assert reader.latest_heading() == CompassReading(350.5, "true", 4.0)
            gpsd.drop_connections()
            assert wait_for(lambda: reader.latest_heading() is None, 0.2)
            assert gpsd.wait_for_clients(timeout_s=2.0)  # WATCH sent again on the new connection
            gpsd.send_att(10.0)
            assert wait_for(lambda: reader.latest_heading() == CompassReading(10.0, "true", 4.0))
        finally:
            reader.close()
        assert gpsd.commands == [GPSD_WATCH.strip()] * 2
        assert gpsd.connections == 2


def test_fake_gpsd_greets_and_answers_watch_as_gpsd_does() -> None:
    with FakeNmeaStream(gpsd=True) as gpsd, socket.create_connection(("127.0.0.1", gpsd.port)) as client:
        client.settimeout(2.0)
        lines = client.makefile("rb")
        assert json.loads(lines.readline())["class"] == "VERSION"
        client.sendall(GPSD_WATCH)
        assert [json.loads(lines.readline())["class"] for _ in range(2)] == ["DEVICES", "WATCH"]
        assert gpsd.wait_for_clients()
        gpsd.send_heading(1.0)
        assert lines.readline() == fake_nmea.hdt(1.0)
