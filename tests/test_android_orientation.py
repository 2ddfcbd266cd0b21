"""The phone's heading equals what Android's SensorManager computes, for both mounts.

The oracle below transcribes AOSP's `getRotationMatrixFromVector`, `remapCoordinateSystem` and
`getOrientation` element by element, in float32 as the Java code computes, with no help from the
module under test.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from bt_nav.drivers.android_orientation import (
    MOUNTS,
    Mount,
    magnetic_azimuth_deg,
    orientation,
    remap_for_mount,
    rotation_matrix_from_vector,
    rotation_vector_for,
)

f32 = np.float32
AXIS_X, AXIS_Y, AXIS_Z = 1, 2, 3


def java_rotation_matrix_from_vector(rotation_vector: list[float]) -> list[np.float32]:
    """SensorManager.getRotationMatrixFromVector(R, rotationVector) with R of length 9."""
    q1, q2, q3 = f32(rotation_vector[0]), f32(rotation_vector[1]), f32(rotation_vector[2])
    if len(rotation_vector) >= 4:
        q0 = f32(rotation_vector[3])
    else:
        q0 = f32(1) - q1 * q1 - q2 * q2 - q3 * q3
        q0 = f32(math.sqrt(q0)) if q0 > 0 else f32(0)
    sq_q1, sq_q2, sq_q3 = f32(2) * q1 * q1, f32(2) * q2 * q2, f32(2) * q3 * q3
    q1_q2, q3_q0, q1_q3 = f32(2) * q1 * q2, f32(2) * q3 * q0, f32(2) * q1 * q3
    q2_q0, q2_q3, q1_q0 = f32(2) * q2 * q0, f32(2) * q2 * q3, f32(2) * q1 * q0
    r = [f32(0)] * 9
    r[0] = f32(1) - sq_q2 - sq_q3
    r[1] = q1_q2 - q3_q0
    r[2] = q1_q3 + q2_q0
    r[3] = q1_q2 + q3_q0
    r[4] = f32(1) - sq_q1 - sq_q3
    r[5] = q2_q3 - q1_q0
    r[6] = q1_q3 - q2_q0
    r[7] = q2_q3 + q1_q0
    r[8] = f32(1) - sq_q1 - sq_q2
    return r


def java_remap_coordinate_system(in_r: list[np.float32], x_axis: int, y_axis: int) -> list[np.float32]:
    """SensorManager.remapCoordinateSystemImpl for a 9-element matrix, bit operations included."""
    out_r = [f32(0)] * 9
    z_axis = x_axis ^ y_axis
    x = (x_axis & 0x3) - 1
    y = (y_axis & 0x3) - 1
    z = (z_axis & 0x3) - 1
    axis_y = (z + 1) % 3
    axis_z = (z + 2) % 3
    if ((x ^ axis_y) | (y ^ axis_z)) != 0:
        z_axis ^= 0x80
    sx, sy, sz = x_axis >= 0x80, y_axis >= 0x80, z_axis >= 0x80
    for j in range(3):
        offset = j * 3
        for i in range(3):
            if x == i:
                out_r[offset + i] = -in_r[offset + 0] if sx else in_r[offset + 0]
            if y == i:
                out_r[offset + i] = -in_r[offset + 1] if sy else in_r[offset + 1]
            if z == i:
                out_r[offset + i] = -in_r[offset + 2] if sz else in_r[offset + 2]
    return out_r


def java_asin(x: float) -> float:
    """Java's Math.asin: NaN outside [-1, 1] (Python raises)."""
    return math.asin(x) if -1.0 <= x <= 1.0 else math.nan


def java_get_orientation(r: list[np.float32]) -> tuple[float, float, float]:
    """SensorManager.getOrientation(R, values) with R of length 9."""
    return (
        float(f32(math.atan2(r[1], r[4]))),
        float(f32(java_asin(-r[7]))),
        float(f32(math.atan2(-r[6], r[8]))),
    )


def android_azimuth_deg(rotation_vector: list[float], mount: Mount) -> float:
    """What an app computes: upright remaps (AXIS_X, AXIS_Z), as for a camera; flat does not."""
    r = java_rotation_matrix_from_vector(rotation_vector)
    if mount == "upright":
        r = java_remap_coordinate_system(r, AXIS_X, AXIS_Z)
    return math.degrees(java_get_orientation(r)[0])


def angle_gap_deg(a: float, b: float) -> float:
    return abs((a - b + 180.0) % 360.0 - 180.0)


def random_quaternions(rng: np.random.Generator, count: int) -> np.ndarray:
    q = rng.normal(size=(count, 4))
    q /= np.linalg.norm(q, axis=1, keepdims=True)
    q[q[:, 3] < 0] *= -1  # w >= 0, as a 3-value vector implies
    return q


@pytest.mark.parametrize("mount", MOUNTS)
def test_azimuth_matches_android_over_random_orientations(mount: Mount) -> None:
    rng = np.random.default_rng(20240601)
    quaternions = random_quaternions(rng, 1200)
    scales = rng.uniform(0.97, 1.03, size=len(quaternions))  # Android does not normalise; neither do we
    for q, scale, accuracy in zip(quaternions, scales, rng.uniform(0, 0.5, len(quaternions)), strict=True):
        for values in ([*q[:3]], [*q], [*(q * scale)], [*q, accuracy]):
            ours = magnetic_azimuth_deg(values, mount)
            assert 0.0 <= ours < 360.0
            assert angle_gap_deg(ours, android_azimuth_deg(values, mount)) < 0.1, (values, mount)


@pytest.mark.parametrize("mount", MOUNTS)
def test_rotation_vector_for_round_trips(mount: Mount) -> None:
    rng = np.random.default_rng(7)
    for azimuth, pitch, roll in zip(
        rng.uniform(0, 360, 500), rng.uniform(-85, 85, 500), rng.uniform(-175, 175, 500), strict=True
    ):
        values = rotation_vector_for(azimuth, mount, pitch, roll)
        assert values.shape == (4,) and values[3] >= 0.0
        assert np.linalg.norm(values) == pytest.approx(1.0, abs=1e-12)
        assert angle_gap_deg(magnetic_azimuth_deg(values, mount), azimuth) < 1e-6
        assert angle_gap_deg(android_azimuth_deg(list(values), mount), azimuth) < 0.01
        _, got_pitch, got_roll = orientation(remap_for_mount(rotation_matrix_from_vector(values), mount))
        assert math.degrees(got_pitch) == pytest.approx(pitch, abs=1e-6)
        assert angle_gap_deg(math.degrees(got_roll), roll) < 1e-6


@pytest.mark.parametrize("azimuth", [0.0, 37.5, 90.0, 180.0, 301.0])
def test_mounts_mean_what_they_say(azimuth: float) -> None:
    """Upright: the back camera (-z) points along the heading; flat: the phone's top edge (+y) does."""
    bearing = np.array([math.sin(math.radians(azimuth)), math.cos(math.radians(azimuth)), 0.0])
    upright = rotation_matrix_from_vector(rotation_vector_for(azimuth, "upright"))
    np.testing.assert_allclose(upright @ [0.0, 0.0, -1.0], bearing, atol=1e-12)
    np.testing.assert_allclose(upright @ [0.0, 1.0, 0.0], [0.0, 0.0, 1.0], atol=1e-12)  # top edge up
    flat = rotation_matrix_from_vector(rotation_vector_for(azimuth, "flat"))
    np.testing.assert_allclose(flat @ [0.0, 1.0, 0.0], bearing, atol=1e-12)
    np.testing.assert_allclose(flat @ [0.0, 0.0, 1.0], [0.0, 0.0, 1.0], atol=1e-12)  # screen up


@pytest.mark.parametrize("mount", MOUNTS)
@pytest.mark.parametrize(
    "values",
    [
        [0.0, 0.0, 0.0, 0.0],  # degenerate
        [0.0, 0.0, 0.0],  # identity, w computed as 1
        [1.0, 1.0, 1.0],  # 3 values with norm > 1: w clamped at 0
        [0.0, 0.0, -1e-18, 1.0],  # an azimuth a hair below 0 wraps to 0, not 360
        list(rotation_vector_for(90.0, "upright", pitch_deg=90.0)),  # camera straight up
        list(rotation_vector_for(90.0, "upright", pitch_deg=-90.0)),  # camera straight down
        list(rotation_vector_for(90.0, "flat", pitch_deg=90.0)),  # top edge straight up
        [0.0, 0.0, 0.0, 1.0, -1.0],  # 5 values, heading accuracy unavailable
    ],
)
def test_edge_cases_stay_finite(values: list[float], mount: Mount) -> None:
    azimuth = magnetic_azimuth_deg(values, mount)
    assert math.isfinite(azimuth) and 0.0 <= azimuth < 360.0
    assert all(math.isfinite(angle) for angle in orientation(rotation_matrix_from_vector(values)))


def test_gimbal_lock_keeps_the_vector_finite() -> None:
    for mount in MOUNTS:
        for pitch in (90.0, -90.0):
            values = rotation_vector_for(123.0, mount, pitch_deg=pitch, roll_deg=45.0)
            assert np.all(np.isfinite(values)) and np.linalg.norm(values) == pytest.approx(1.0)
