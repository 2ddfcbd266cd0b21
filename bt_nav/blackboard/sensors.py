"""Sensor readings as frozen, unit-named records, and the snapshot a driver returns each step."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

if TYPE_CHECKING:  # only the camera frame's annotations name numpy; commands that never see one skip it
    import numpy as np
    import numpy.typing as npt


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


@dataclass(frozen=True, slots=True)
class CameraFrame:
    """One forward camera image.

    Args:
        image_rgb: Height x width x 3 uint8 array.
        time_s: Clock time of the capture, in seconds.
        road_mask: Ground-truth road mask (height x width bool) where a simulator knows it.
    """

    image_rgb: npt.NDArray[np.uint8]
    time_s: float
    road_mask: npt.NDArray[np.bool_] | None = None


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
