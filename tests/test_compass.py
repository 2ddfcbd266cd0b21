"""Compass model: magnetic heading = true - declination + bias + interference + noise, at 5 Hz."""

from __future__ import annotations

import numpy as np
import pytest
from sim_world import FlatWorld, Pose

from bt_nav.geo import declination_deg, wrap_180
from bt_nav.sim import compass
from bt_nav.sim.compass import CompassConfig
from bt_nav.sim.simulation import BatchSimulation, SensorsConfig


def test_reading_subtracts_declination_and_adds_bias_and_interference() -> None:
    config = CompassConfig(noise_sigma_deg=0.0)
    reading = compass.magnetic_heading_deg(
        np.array([90.0, 5.0]), 11.0, np.array([2.0, 0.0]), np.array([-1.0, 0.0]), np.zeros(2), config
    )
    assert reading == pytest.approx([80.0, 354.0])


def _readings(world: FlatWorld, sensors: SensorsConfig, seeds: tuple[int, ...], n: int) -> np.ndarray:
    sim = BatchSimulation(world, sensors=sensors, seeds=seeds)
    out = []
    for _ in range(n):
        sim.run(sensors.steps(sensors.compass.period_s), 1500, 1500)
        out.append(sim.compass_deg.copy())
    return np.array(out)


def test_simulated_compass_is_unbiased_without_bias_and_has_the_configured_noise() -> None:
    world = FlatWorld(start=Pose(0.0, 0.0, 90.0), interference_deg=4.0)
    sensors = SensorsConfig(compass=CompassConfig(noise_sigma_deg=2.0, bias_sigma_deg=0.0))
    readings = _readings(world, sensors, (0,), 2000)[:, 0]
    declination = declination_deg(world.frame.lat0_deg, world.frame.lon0_deg, world.date)
    errors = np.array([wrap_180(r - (90.0 - declination + 4.0)) for r in readings])
    assert errors.mean() == pytest.approx(0.0, abs=0.2)
    assert errors.std() == pytest.approx(2.0, rel=0.1)
    assert 10.0 < declination < 12.5  # Encinitas, WMM2025


def test_bias_is_constant_within_a_trial_and_varies_between_trials() -> None:
    sensors = SensorsConfig(compass=CompassConfig(noise_sigma_deg=0.0, bias_sigma_deg=3.0))
    readings = _readings(FlatWorld(), sensors, (0, 1, 2, 3), 20)
    assert np.ptp(readings, axis=0) == pytest.approx(np.zeros(4), abs=1e-9)
    assert len(set(np.round(readings[0], 6))) == 4


def test_compass_samples_at_five_hertz() -> None:
    sim = BatchSimulation(FlatWorld(), seeds=(0,))
    sim.run(4, 1500, 1500)
    assert sim.compass_time_s == pytest.approx(0.2)
    sim.run(3, 1500, 1500)
    assert sim.compass_time_s == pytest.approx(0.2)
    sim.run(1, 1500, 1500)
    assert sim.compass_time_s == pytest.approx(0.4)
