"""A phone's compass heading from its rotation vector, computed as Android's `SensorManager` does.

Android's rotation vector sensor reports the device's attitude as a unit quaternion (x, y, z[, w[,
heading accuracy]]) taking device axes (x right, y to the top edge, z out of the screen) to the world
(east, north, up, magnetic north). An app turns it into a heading with
`getRotationMatrixFromVector`, optionally `remapCoordinateSystem`, then `getOrientation`; this
module computes the same numbers (in double rather than float precision) for the two ways a robot
carries its phone:

- `flat`: lying screen up, its top edge pointing forward; no remap, the azimuth is the bearing of
  the device's y axis.
- `upright`: portrait, screen facing the rear, back camera looking forward; remapped with
  `remapCoordinateSystem(R, AXIS_X, AXIS_Z)`, the azimuth is the bearing of the camera's axis (-z).

`rotation_vector_for` is the inverse: the rotation vector such a phone reports for a heading, pitch
and roll, for fakes and simulators. Azimuths are magnetic; no declination is applied here.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Literal, get_args

import numpy as np
import numpy.typing as npt

from bt_nav import geo

Mount = Literal["upright", "flat"]
"""How the phone sits on the robot: `upright` (portrait, back camera forward) or `flat` (screen up)."""
MOUNTS: tuple[Mount, ...] = get_args(Mount)
"""Every mount, in declaration order."""

Matrix = npt.NDArray[np.float64]
"""A 3x3 row-major rotation matrix taking device coordinates to world (east, north, up)."""

_UPRIGHT_REMAP = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, -1.0, 0.0]])
"""`remapCoordinateSystem(R, AXIS_X, AXIS_Z)` as a right product: columns x, -z, y of R."""


def rotation_matrix_from_vector(values: Sequence[float] | npt.ArrayLike) -> Matrix:
    """`SensorManager.getRotationMatrixFromVector`: the matrix of a 3-, 4- or 5-value rotation vector.

    With 3 values the scalar part is sqrt(1 - x² - y² - z²), clamped at 0 as Android does; the vector
    is not normalised (neither does Android).
    """
    rv = np.asarray(values, dtype=np.float64).ravel()
    x, y, z = rv[0], rv[1], rv[2]
    w = rv[3] if rv.size >= 4 else math.sqrt(max(1.0 - x * x - y * y - z * z, 0.0))
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
        ]
    )


def remap_for_mount(matrix: Matrix, mount: Mount) -> Matrix:
    """The matrix an app hands `getOrientation` for this mount (`upright`: remapped X, Z; `flat`: as is)."""
    return matrix @ _UPRIGHT_REMAP if mount == "upright" else matrix


def orientation(matrix: Matrix) -> tuple[float, float, float]:
    """`SensorManager.getOrientation`: (azimuth, pitch, roll) in radians.

    Azimuth in (-π, π], clockwise from magnetic north seen from above; pitch in [-π/2, π/2]; roll in
    (-π, π]. The pitch's sine is clipped to [-1, 1], so a slightly non-unit vector gives ±π/2 where
    Java's `asin` would give NaN.
    """
    azimuth = math.atan2(matrix[0, 1], matrix[1, 1])
    pitch = math.asin(min(max(-matrix[2, 1], -1.0), 1.0))
    roll = math.atan2(-matrix[2, 0], matrix[2, 2])
    return azimuth, pitch, roll


def magnetic_azimuth_deg(values: Sequence[float] | npt.ArrayLike, mount: Mount) -> float:
    """The magnetic heading in [0, 360) degrees that Android computes from a rotation vector and mount."""
    azimuth, _, _ = orientation(remap_for_mount(rotation_matrix_from_vector(values), mount))
    return geo.wrap_360(math.degrees(azimuth))


def rotation_vector_for(
    azimuth_deg: float, mount: Mount, pitch_deg: float = 0.0, roll_deg: float = 0.0
) -> npt.NDArray[np.float64]:
    """The rotation vector (x, y, z, w), w >= 0, of a phone in `mount` at this attitude.

    The attitude is what `orientation` of the mount's remapped matrix gives back: the intrinsic
    rotations azimuth (about -z), pitch (about -x), roll (about y) of getOrientation's definition.

    Args:
        azimuth_deg: Magnetic heading, clockwise from magnetic north.
        mount: How the phone sits on the robot.
        pitch_deg: Pitch in (-90, 90) (at ±90 the azimuth is undefined).
        roll_deg: Roll in degrees.
    """
    a, p, r = (math.radians(angle) for angle in (azimuth_deg, pitch_deg, roll_deg))
    about_minus_z = np.array([[math.cos(a), math.sin(a), 0.0], [-math.sin(a), math.cos(a), 0.0], [0, 0, 1]])
    about_minus_x = np.array([[1, 0, 0], [0.0, math.cos(p), math.sin(p)], [0.0, -math.sin(p), math.cos(p)]])
    about_y = np.array([[math.cos(r), 0.0, math.sin(r)], [0, 1, 0], [-math.sin(r), 0.0, math.cos(r)]])
    remapped = about_minus_z @ about_minus_x @ about_y
    device = remapped @ _UPRIGHT_REMAP.T if mount == "upright" else remapped
    return _quaternion(device)


def _quaternion(matrix: Matrix) -> npt.NDArray[np.float64]:
    """(x, y, z, w) of a rotation matrix, with w >= 0 as a phone reports it."""
    from scipy.spatial.transform import Rotation

    quaternion = np.asarray(Rotation.from_matrix(matrix).as_quat(), dtype=np.float64)  # scalar last
    return -quaternion if quaternion[3] < 0 else quaternion
