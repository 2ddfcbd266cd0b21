"""Sensor readings as frozen, unit-named records, and the snapshot a driver returns each step."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

if TYPE_CHECKING:  # only the camera frame's annotations name numpy; commands that never see one skip it
    from collections.abc import Callable

    import numpy as np
    import numpy.typing as npt

    Pixels = tuple[npt.NDArray[np.uint8], npt.NDArray[np.bool_] | None]
    """A frame's RGB image and, where known, its road mask."""
    Develop = Callable[[], Pixels]
    """Renders a taken frame's pixels."""


@dataclass(frozen=True, slots=True)
class GpsFix:
    """A GNSS position fix on WGS84.

    Args:
        lat_deg: Latitude in degrees.
        lon_deg: Longitude in degrees.
        accuracy_m: Estimated horizontal accuracy (1-sigma radius) in metres.
        time_s: Clock time at which the fix was taken, in seconds.
        fresh: True when this fix is new since the previous control step (False for a held fix).
    """

    lat_deg: float
    lon_deg: float
    accuracy_m: float
    time_s: float
    fresh: bool = True


@dataclass(frozen=True, slots=True)
class Heading:
    """Compass heading, clockwise from north.

    Args:
        magnetic_deg: Heading from the magnetometer, relative to magnetic north, in [0, 360).
        true_deg: Heading relative to true north (magnetic + declination), in [0, 360).
        time_s: Clock time of the reading, in seconds.
    """

    magnetic_deg: float
    true_deg: float
    time_s: float


@dataclass(frozen=True, slots=True)
class SonarRanges:
    """Ranges from the three forward ultrasonic sonars, in metres (inf where nothing echoes).

    Args:
        left_m: Range of the left sonar.
        centre_m: Range of the centre sonar.
        right_m: Range of the right sonar.
        time_s: Clock time of the reading, in seconds.
    """

    left_m: float
    centre_m: float
    right_m: float
    time_s: float


class CameraFrame:
    """One forward camera image; a simulator's frame is rendered when first looked at, not when taken.

    A camera on the robot hands over its pixels (the constructor); a simulated camera hands over the
    call that renders them (`deferred`), so frames that no behaviour reads cost nothing. Either way the
    frame is read-only and its pixels are the same whenever they are read.

    Args:
        image_rgb: Height x width x 3 uint8 array.
        time_s: Clock time of the capture, in seconds.
        road_mask: Ground-truth road mask (height x width bool) where a simulator knows it.
    """

    __slots__ = ("_pixels", "_time_s")

    def __init__(
        self,
        image_rgb: npt.NDArray[np.uint8],
        time_s: float,
        road_mask: npt.NDArray[np.bool_] | None = None,
    ) -> None:
        self._time_s = time_s
        self._pixels: Pixels | Develop = (image_rgb, road_mask)

    @classmethod
    def deferred(cls, time_s: float, develop: Develop) -> CameraFrame:
        """A frame taken at `time_s` whose image and mask `develop` renders on first access (once)."""
        frame = cls.__new__(cls)
        frame._time_s, frame._pixels = time_s, develop
        return frame

    @property
    def time_s(self) -> float:
        """Clock time of the capture, in seconds."""
        return self._time_s

    @property
    def image_rgb(self) -> npt.NDArray[np.uint8]:
        """Height x width x 3 uint8 array."""
        return self._developed()[0]

    @property
    def road_mask(self) -> npt.NDArray[np.bool_] | None:
        """Ground-truth road mask (height x width bool) where a simulator knows it."""
        return self._developed()[1]

    def __repr__(self) -> str:
        state = "not rendered yet" if callable(self._pixels) else "rendered"
        return f"CameraFrame(time_s={self._time_s!r}, {state})"

    def _developed(self) -> Pixels:
        if callable(self._pixels):
            self._pixels = self._pixels()
        return self._pixels


@dataclass(frozen=True, slots=True)
class Odometry:
    """Cumulative distance driven and energy spent since the driver started.

    Args:
        distance_m: Distance driven over ground, in metres.
        energy_j: Mechanical energy spent, in joules.
    """

    distance_m: float
    energy_j: float


@dataclass(frozen=True, slots=True)
class SensorSnapshot:
    """Everything a driver read in one control step; absent sensors are None.

    Args:
        time_s: Clock time of the snapshot, in seconds.
        gps: Latest GPS fix.
        heading: Latest compass heading.
        sonar: Latest sonar ranges.
        camera: Latest camera frame.
        odometry: Cumulative odometry, where measured.
        truth: Simulator ground truth for logging only (never read by behaviours).
    """

    time_s: float
    gps: GpsFix | None = None
    heading: Heading | None = None
    sonar: SonarRanges | None = None
    camera: CameraFrame | None = None
    odometry: Odometry | None = None
    truth: Mapping[str, float] = field(default_factory=dict)
