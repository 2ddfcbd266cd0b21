"""MAVLink framing: bytes in, pymavlink ardupilotmega messages out, corrupt frames dropped; no I/O.

`MavlinkDecoder` parses MAVLink 1 and 2 frames with pymavlink's ardupilotmega dialect in its robust
mode, feeding the parser only the bytes its next stage needs (as pymavlink's own readers do), so its
buffer never holds more than one frame. A frame with a bad CRC or length, an unknown message id, or
whatever else pymavlink's parser rejects is dropped and parsing goes on; nothing is raised.
"""

from __future__ import annotations

from typing import Any

from pymavlink.dialects.v20 import ardupilotmega as mavlink

_MAX_FRAMES_PER_CHUNK = 1024
"""Bound on the frames one fed piece completes (a piece is at most one frame's bytes)."""


def enum_name(enum: str, value: int, prefix: str = "") -> str:
    """The dialect's name of an enum value (`MAV_RESULT_FAILED`), less `prefix`; the number if unknown."""
    entry = mavlink.enums.get(enum, {}).get(value)
    name = entry.name if entry is not None else f"{enum} {value}"
    return str(name).removeprefix(prefix)


def mode_name(custom_mode: int) -> str:
    """ArduPilot Rover's name of a mode number (`MANUAL`, `HOLD`, `GUIDED`, ...)."""
    return enum_name("ROVER_MODE", custom_mode, "ROVER_MODE_")


class MavlinkDecoder:
    """Bytes in, MAVLink messages out (ardupilotmega dialect); corrupt frames are dropped."""

    def __init__(self) -> None:
        self._parser = self._new_parser()

    @staticmethod
    def _new_parser() -> Any:
        parser = mavlink.MAVLink(None)
        parser.robust_parsing = True  # corrupt frames come out as BAD_DATA instead of raising
        return parser

    @property
    def buffered(self) -> int:
        """Bytes held for an incomplete frame (at most one frame's)."""
        return int(self._parser.buf_len())

    def feed(self, data: bytes) -> list[Any]:
        """The messages `data` completed, in order; BAD_DATA and unknown message ids left out."""
        messages: list[Any] = []
        offset = 0
        while offset < len(data):
            needed = int(self._parser.bytes_needed())
            message = self._parse(data[offset : offset + needed])
            offset += needed
            for _ in range(_MAX_FRAMES_PER_CHUNK):
                if message is None:
                    break
                if message.get_msgId() >= 0:  # BAD_DATA is -1, an unknown message id -2
                    messages.append(message)
                message = self._parse(b"")
        return messages

    def _parse(self, data: bytes) -> Any:
        try:
            return self._parser.parse_char(data)
        except Exception:  # pymavlink's parser is not ours: whatever it raises, drop its buffer, go on
            self._parser = self._new_parser()
            return None
