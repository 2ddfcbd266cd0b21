"""Hardware files: one YAML file names a robot's motor board and the source of each of its sensors.

```yaml
motors: {ioio: "socket://127.0.0.1:4545"}            # any pyserial URL; pins and pulses beside it
sonar: ioio                                          # the board's three sonars (default) or none
gps: {sensorserver: "ws://192.168.1.20:8080"}
heading: {sensorserver: "ws://192.168.1.20:8080", mount: upright}
camera: {opencv: "http://192.168.1.20:8081/video"}   # optional
```

The motors entry names its board (`ioio`, or `mavlink` for an ArduPilot autopilot, whose own GPS,
compass and rangefinders are then `gps: mavlink`, `heading: mavlink`, `sonar: mavlink`). Each sensor
entry is a mapping whose first key names the kind of source and holds its address (`sensorserver`,
`nmea`, `gpsd`, `bridge`, `opencv`); the other keys are that kind's options. The file is read by the
located reader mission files use, so every problem is one ``file:line:col: message`` with a
did-you-mean for a misspelt key or kind. The `--driver ioio|mavlink --port --phone --gps` flags are
shorthands that build the same model (`shorthand_hardware`).
"""

from __future__ import annotations

import urllib.parse
from collections.abc import Mapping
from pathlib import Path
from typing import Annotated, Any, ClassVar, Literal

from pydantic import (
    BaseModel,
    ConfigDict,
    Discriminator,
    Field,
    Tag,
    ValidationInfo,
    field_validator,
    model_validator,
)

from bt_nav.drivers.ioio_config import IoioWiring
from bt_nav.drivers.mavlink_config import MavlinkOptions, parse_url
from bt_nav.drivers.phone.protocol import MAX_TOKEN_BYTES, MIN_TOKEN_BYTES, BridgeToken
from bt_nav.errors import ConfigError, FileLoadError, HardwareLoadError, LocatedProblem, did_you_mean
from bt_nav.missions.located_validation import validate_located
from bt_nav.missions.yaml_source import read_source

Mount = Literal["upright", "flat"]
"""How the phone sits on the robot: `upright` (portrait, back camera looking forward, the paper's
robot) or `flat` (screen up, top of the phone forward)."""
DEFAULT_STALE_AFTER_S = 2.0
"""A fix (or frame) older than this is stale, seconds; the tree stops at its own `max_fix_age_s`."""
StaleAfter = Annotated[float, Field(gt=0, le=60, description="Age at which a reading is stale, s.")]
"""A source's `stale_after_s` (default `DEFAULT_STALE_AFTER_S`)."""
HeadingOffset = Annotated[
    float,
    Field(ge=-180, le=180, description="Robot heading minus the sensor's (a sensor mounted askew), degrees."),
]
"""A heading source's `offset_deg` (default 0)."""


class Entry(BaseModel):
    """A sensor entry of a hardware file: its kind's key holds the address, the other keys are options."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    KIND: ClassVar[str]
    """The key that names this kind of entry and holds its address."""


class IoioMotors(IoioWiring):
    """An IOIO-OTG board driving the RC throttle and steering (and reading the sonars)."""

    KIND: ClassVar[str] = "ioio"
    ioio: str = Field(
        min_length=1, description="pyserial URL: /dev/rfcomm0, /dev/ttyACM0, socket://, loop://"
    )


class MavlinkMotors(MavlinkOptions):
    """An ArduPilot autopilot (Rover) taking bt_nav's pulses as RC overrides; its sensors can be used too."""

    KIND: ClassVar[str] = "mavlink"
    mavlink: str = Field(description="tcp:HOST:PORT, udpin:0.0.0.0:14550, udpout:HOST:PORT or /dev/ttyACM0.")
    navigation: Literal["tree", "autopilot"] = Field(
        "tree",
        description="tree: bt_nav steers (RC overrides in MANUAL); autopilot: GoToWaypoint hands each target "
        "to the autopilot's own navigation (GUIDED), the rest of the tree unchanged.",
    )

    @field_validator("mavlink")
    @classmethod
    def _connection(cls, url: str) -> str:
        parse_url(url)
        return url


class SensorServerStream(Entry):
    """SensorServer (an Android app on F-Droid): the phone's GPS over WebSocket."""

    KIND: ClassVar[str] = "sensorserver"

    sensorserver: str = Field(description="The app's WebSocket address, ws://PHONE:8080.")
    stale_after_s: StaleAfter = DEFAULT_STALE_AFTER_S

    @field_validator("sensorserver")
    @classmethod
    def _websocket_url(cls, url: str) -> str:
        parts = urllib.parse.urlsplit(url)
        if parts.scheme not in ("ws", "wss") or not parts.hostname:
            raise ValueError(f"Expected a ws:// or wss:// address with a host, actually: {url!r}")
        try:
            parts.port  # noqa: B018  (raises ValueError on a port that is not a number in range)
        except ValueError:
            raise ValueError(f"Expected a port number in 0..65535, actually: {url!r}") from None
        return url


class SensorServerCompass(SensorServerStream):
    """SensorServer's rotation vector turned into a magnetic azimuth for the phone's mount."""

    mount: Mount = Field("upright", description="upright: portrait, camera forward; flat: screen up.")
    offset_deg: HeadingOffset = 0.0


class NmeaStream(Entry):
    """An NMEA 0183 receiver: fixes from GGA/RMC, a true heading from HDT/THS (dual-antenna GNSS)."""

    KIND: ClassVar[str] = "nmea"

    nmea: str = Field(min_length=1, description="pyserial URL: /dev/ttyUSB0, socket://HOST:PORT.")
    baudrate: int = Field(4800, gt=0, le=4_000_000, description="Serial speed (ignored by sockets).")
    stale_after_s: StaleAfter = DEFAULT_STALE_AFTER_S


class NmeaCompass(NmeaStream):
    """A GNSS compass's true heading (HDT or THS sentences)."""

    offset_deg: HeadingOffset = 0.0


class GpsdStream(Entry):
    """gpsd: fixes from the NMEA it relays, a true heading from its ATT reports."""

    KIND: ClassVar[str] = "gpsd"

    gpsd: str = Field(
        "socket://127.0.0.1:2947", min_length=1, description="gpsd's address as a pyserial URL."
    )
    stale_after_s: StaleAfter = DEFAULT_STALE_AFTER_S


class GpsdCompass(GpsdStream):
    """gpsd's ATT heading (true)."""

    offset_deg: HeadingOffset = 0.0


class BridgeStream(Entry):
    """bt_nav's own phone bridge (docs/phone_protocol.md), served for an app that speaks it."""

    KIND: ClassVar[str] = "bridge"

    bridge: str = Field(description="HOST:PORT to listen on, e.g. 0.0.0.0:5760.")
    token: BridgeToken = Field(
        description=f"The shared secret, {MIN_TOKEN_BYTES}..{MAX_TOKEN_BYTES} bytes of UTF-8."
    )

    @field_validator("bridge")
    @classmethod
    def _host_port(cls, address: str) -> str:
        host, _, port = address.rpartition(":")
        if not host or not port.isdigit() or not 0 <= int(port) <= 65535:
            raise ValueError(f"Expected HOST:PORT with a port in 0..65535, actually: {address!r}")
        return address


class OpenCvCamera(Entry):
    """Any camera OpenCV opens: a device index, an MJPEG or RTSP URL, a video file."""

    KIND: ClassVar[str] = "opencv"

    opencv: str | int = Field(description="0 (first webcam), http://PHONE:8080/video, rtsp://..., a file.")
    stale_after_s: StaleAfter = DEFAULT_STALE_AFTER_S

    @field_validator("opencv")
    @classmethod
    def _source(cls, source: str | int) -> str | int:
        if (isinstance(source, int) and source < 0) or source == "":
            raise ValueError(f"Expected a device index >= 0, a URL or a file, actually: {source!r}")
        return source


def _by_kind(*models: type[Entry | IoioMotors | MavlinkMotors], autopilot: bool = False) -> Any:
    """A discriminator picking the model whose kind key the entry has (`autopilot`: or the word mavlink)."""
    kinds = {model.KIND: model.__name__ for model in models}

    def tag(value: object) -> str | None:
        if autopilot and value == AUTOPILOT:
            return AUTOPILOT
        if isinstance(value, Mapping):
            return next((kinds[key] for key in value if key in kinds), None)
        return None

    listing = ", ".join(f"{{{kind}: ...}}" for kind in kinds) + (f" or {AUTOPILOT}" if autopilot else "")
    return Discriminator(
        tag, custom_error_type="source_kind", custom_error_message=f"Expected one of {listing}"
    )


def _kind_problem(value: object, kinds: tuple[str, ...], autopilot: bool) -> str | None:
    """Why an entry names no kind of source, with the closest kind to what it says.

    `autopilot`: the entry may also be the word `mavlink` (the autopilot's own sensor).
    """
    if isinstance(value, str) and autopilot:
        if value == AUTOPILOT:
            return None
        return f"Expected a mapping that names a kind of source or '{AUTOPILOT}', actually: {value!r}"
    if not isinstance(value, Mapping) or any(key in kinds for key in value):
        return None
    listing = ", ".join(kinds)
    for key in value:
        hint = did_you_mean(str(key), kinds)
        if hint:
            return f"unknown source kind '{key}'{hint}; known: {listing}"
    return f"Expected a mapping that names a kind of source ({listing}), actually: {list(value)}"


AUTOPILOT = "mavlink"
"""The word a `gps` or `heading` entry (and `sonar`) says to use the autopilot's own sensor."""
Autopilot = Literal["mavlink"]

Motors = Annotated[
    Annotated[IoioMotors, Tag("IoioMotors")] | Annotated[MavlinkMotors, Tag("MavlinkMotors")],
    _by_kind(IoioMotors, MavlinkMotors),
]
GpsSource = Annotated[
    Annotated[SensorServerStream, Tag("SensorServerStream")]
    | Annotated[NmeaStream, Tag("NmeaStream")]
    | Annotated[GpsdStream, Tag("GpsdStream")]
    | Annotated[BridgeStream, Tag("BridgeStream")]
    | Annotated[Autopilot, Tag(AUTOPILOT)],
    _by_kind(SensorServerStream, NmeaStream, GpsdStream, BridgeStream, autopilot=True),
]
HeadingSource = Annotated[
    Annotated[SensorServerCompass, Tag("SensorServerCompass")]
    | Annotated[NmeaCompass, Tag("NmeaCompass")]
    | Annotated[GpsdCompass, Tag("GpsdCompass")]
    | Annotated[BridgeStream, Tag("BridgeStream")]
    | Annotated[Autopilot, Tag(AUTOPILOT)],
    _by_kind(SensorServerCompass, NmeaCompass, GpsdCompass, BridgeStream, autopilot=True),
]
CameraSource = Annotated[
    Annotated[OpenCvCamera, Tag("OpenCvCamera")] | Annotated[BridgeStream, Tag("BridgeStream")],
    _by_kind(OpenCvCamera, BridgeStream),
]

SOURCE_KINDS = {
    "motors": ("ioio", "mavlink"),
    "gps": ("sensorserver", "nmea", "gpsd", "bridge"),
    "heading": ("sensorserver", "nmea", "gpsd", "bridge"),
    "camera": ("opencv", "bridge"),
}
"""The kinds each entry may name: the first key of its mapping."""
AUTOPILOT_SENSORS = frozenset({"gps", "heading"})
"""The entries that may also be the word `mavlink`: the autopilot's own sensor."""


class HardwareFile(Entry):
    """A robot: its motor board, sonars, and the source of each sensor reading."""

    description: str = Field("", description="What robot this is, for people.")
    motors: Motors = Field(
        description="The motor board: {ioio: URL, ...its pins and pulses} or {mavlink: URL, ...options}."
    )
    sonar: Literal["ioio", "mavlink", "none"] | None = Field(
        None,
        description="The three sonars: the IOIO board's, the autopilot's rangefinders, or none "
        "(default: the motor board's own).",
    )
    gps: GpsSource = Field(description="Where fixes come from.")
    heading: HeadingSource = Field(description="Where the compass heading comes from.")
    camera: CameraSource | None = Field(None, description="Where camera frames come from (road following).")

    @field_validator("motors", "gps", "heading", "camera", mode="before")
    @classmethod
    def _named_kind(cls, value: object, info: ValidationInfo) -> object:
        assert info.field_name is not None
        field = info.field_name
        problem = _kind_problem(value, SOURCE_KINDS[field], field in AUTOPILOT_SENSORS)
        if problem is not None:
            raise ValueError(problem)
        return value

    @property
    def sonar_source(self) -> str:
        """Where the sonar readings come from: `ioio`, `mavlink` or `none` (default: the motor board)."""
        return self.sonar if self.sonar is not None else self.motors.KIND

    @field_validator("sonar", "gps", "heading")
    @classmethod
    def _on_the_motor_board(cls, value: object, info: ValidationInfo) -> object:
        motors = info.data.get("motors")  # absent when the motors entry itself has a problem
        if value in ("ioio", AUTOPILOT) and motors is not None and value != motors.KIND:
            raise ValueError(
                f"`{info.field_name}: {value}` needs `motors: {{{value}: ...}}`, actually: {motors.KIND}"
            )
        return value

    @model_validator(mode="after")
    def _one_bridge(self) -> HardwareFile:
        bridges = {
            entry.bridge for entry in (self.gps, self.heading, self.camera) if isinstance(entry, BridgeStream)
        }
        if len(bridges) > 1:
            raise ValueError(
                f"Expected one phone bridge address for every sensor, actually: {sorted(bridges)}"
            )
        return self


def load_hardware(path: Path) -> HardwareFile:
    """Read and validate a hardware file.

    Raises:
        ConfigError: The file does not exist.
        HardwareLoadError: One located problem per fault (malformed YAML, an unknown key or kind, a
            value out of range).
    """
    if not path.is_file():
        raise ConfigError(f"Expected a hardware file, actually: '{path}' does not exist")
    doc = read_source(path, str(path), HardwareLoadError)
    if not isinstance(doc.data, dict):
        raise HardwareLoadError(
            [LocatedProblem(doc.location(()), "expected a mapping: motors, gps, heading, ...")]
        )
    problems: list[LocatedProblem] = []
    hardware = validate_located(HardwareFile, doc, problems)
    if hardware is None:
        raise HardwareLoadError(problems)
    return hardware


HARDWARE_KEYS = frozenset({"motors", "sonar", "gps", "heading", "camera"})
"""Top-level keys only hardware files have: `validate` tells them from missions by these."""


def is_hardware_file(path: Path) -> bool:
    """True for a readable YAML mapping with a hardware key and no mission or tree (`validate` uses it)."""
    try:
        data = read_source(path, str(path), HardwareLoadError).data
    except FileLoadError:
        return False  # the mission loader reports what is wrong with the file
    return (
        isinstance(data, dict) and bool(HARDWARE_KEYS & data.keys()) and not {"mission", "tree"} & data.keys()
    )


def shorthand_hardware(
    port: str, phone: str | None, token: str | None, gps: str | None, board: str = "ioio"
) -> HardwareFile:
    """The hardware file that `--driver ioio|mavlink --port P [--phone H:P --phone-token T] [--gps URL]` mean.

    An autopilot (`board` mavlink) gives its own fixes, heading and rangefinders unless the flags name
    other sources. The phone bridge gives the heading and camera; an NMEA receiver (`--gps`) gives the
    fixes when it is named, and the heading too (HDT/THS) when there is no phone.

    Raises:
        ConfigError: A flag is missing or malformed, named as the flag.
    """
    data: dict[str, object] = {"motors": {board: port}}
    if board == AUTOPILOT:
        data |= {"gps": AUTOPILOT, "heading": AUTOPILOT}
    elif phone is None and gps is None:
        raise ConfigError("driver 'ioio' needs a GPS/compass source: --phone HOST:PORT and/or --gps URL")
    if phone is not None:
        host, _, number = phone.rpartition(":")
        if not number.isdigit() or token is None:
            raise ConfigError(f"--phone must be HOST:PORT with --phone-token set, actually: {phone!r}")
        bridge = _flag_checked(BridgeStream, {"bridge": f"{host or '127.0.0.1'}:{number}", "token": token})
        data |= {"gps": bridge, "heading": bridge, "camera": bridge}
    if gps is not None:
        data["gps"] = {"nmea": gps}
        data.setdefault("heading", {"nmea": gps})
    return _validated(data, "command line")


_FLAGS = {"bridge": "--phone", "token": "--phone-token"}
"""The command-line flag each shorthand entry's field comes from, for error messages."""


def _flag_checked(model: type[BaseModel], data: dict[str, object]) -> dict[str, object]:
    """An entry made from flags, checked first so that its problems name the flag (`--phone-token: ...`)."""
    from pydantic import ValidationError

    try:
        model.model_validate(data)
    except ValidationError as error:
        problems = []
        for item in error.errors():
            flag = _FLAGS.get(str(item["loc"][0]), str(item["loc"][0]))
            problems.append(f"{flag}: {str(item['msg']).removeprefix('Value error, ')}")
        raise ConfigError("; ".join(problems)) from None
    return data


def _validated(data: Mapping[str, object], section: str) -> HardwareFile:
    from pydantic import ValidationError

    try:
        return HardwareFile.model_validate(data)
    except ValidationError as error:
        raise ConfigError.from_validation(error, section) from None


def hardware_json_schema() -> dict[str, Any]:
    """JSON Schema of hardware files, for editors (yaml-language-server)."""
    schema = HardwareFile.model_json_schema()
    schema["$schema"] = "https://json-schema.org/draft/2020-12/schema"
    schema["title"] = "bt_nav hardware file"
    return schema
