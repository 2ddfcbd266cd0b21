"""NMEA GPS: real receiver captures (gpsd regression logs, tests/data/nmea) and edge cases."""

from __future__ import annotations

import logging
import socket
import threading
from pathlib import Path

import pytest

from bt_nav.clock import SimClock, WallClock
from bt_nav.drivers.nmea import GPSD_WATCH_NMEA, UERE_M, NmeaFixParser, NmeaGpsReader
from bt_nav.errors import DriverError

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
        assert received == [GPSD_WATCH_NMEA]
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
