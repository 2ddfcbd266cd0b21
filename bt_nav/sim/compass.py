"""Phone compass model: magnetic heading with white noise, a constant bias and local interference.

Description:
    The phone compass reports heading relative to MAGNETIC north, so the model
    reports ``true - declination + bias + interference + noise``, wrapped to [0, 360). The robot side
    adds the declination back from the World Magnetic Model, as the lab's app did
    (docs/design.md#coordinates-and-navigation).
    Declination comes from `bt_nav.geo.declination_deg` at the world's reference point and date (it
    varies by far less than 0.01 degree across a park). The bias is drawn once per trial; the
    interference is the world's local deflection (steel, cars, buildings) at the true position.

Observation Space:
    ==============  ======  ============================================
    output          unit    bounds
    ==============  ======  ============================================
    magnetic_deg    deg     [0, 360), clockwise from magnetic north
    ==============  ======  ============================================
"""

from __future__ import annotations

import numpy as np
from pydantic import BaseModel, ConfigDict, Field

from bt_nav.sim.world_model import FloatArray


class CompassConfig(BaseModel):
    """Rate and error sizes of the simulated phone compass."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    period_s: float = Field(
        0.2,
        gt=0.0,
        description="Interval between readings (the lab's app listens at SENSOR_DELAY_NORMAL: 5 Hz), s.",
    )
    noise_sigma_deg: float = Field(
        2.0,
        ge=0.0,
        description="White noise per reading (assumed: the lab's app takes the heading from the raw "
        "accelerometer and magnetometer, unfiltered; a still phone's jitters by a degree or two), degrees.",
    )
    bias_sigma_deg: float = Field(
        3.0,
        ge=0.0,
        description="Spread of the per-trial constant bias (assumed: residual hard/soft-iron error "
        "after a phone's auto-calibration is a few degrees), degrees.",
    )


def magnetic_heading_deg(
    true_heading_deg: FloatArray,
    declination_deg: float,
    bias_deg: FloatArray,
    interference_deg: FloatArray,
    normals: FloatArray,
    config: CompassConfig,
) -> FloatArray:
    """One compass reading per robot, relative to magnetic north.

    Args:
        true_heading_deg: True heading per robot, clockwise from true north, degrees.
        declination_deg: Magnetic declination (east positive), degrees.
        bias_deg: Constant bias per robot, degrees.
        interference_deg: Local magnetic deflection at each robot, degrees.
        normals: Standard normal draws, one per robot.
        config: Compass error sizes.

    Returns:
        Magnetic heading per robot in [0, 360), degrees.
    """
    raw = true_heading_deg - declination_deg + bias_deg + interference_deg
    raw = raw + config.noise_sigma_deg * normals
    wrapped: FloatArray = np.mod(raw, 360.0)
    return np.where(wrapped >= 360.0, 0.0, wrapped)
