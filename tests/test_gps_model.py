"""GPS model statistics: bias RMS and correlation time, white noise, dropouts, holds, accuracy."""

from __future__ import annotations

import numpy as np
import pytest
from sim_world import FlatWorld, GpsQuality

from bt_nav.sim import gps
from bt_nav.sim.gps import GpsConfig, GpsState
from bt_nav.sim.simulation import BatchSimulation

ROBOTS, FIXES = 400, 2500
CONFIG = GpsConfig()


def _quality(sigma: float, tau: float, white: float, dropout: float = 0.0, hold: float = 0.0) -> GpsQuality:
    ones = np.ones(ROBOTS)
    return GpsQuality(sigma * ones, tau * ones, white * ones, dropout * ones, hold * ones)


def _errors(quality: GpsQuality, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """Position errors (FIXES, ROBOTS, 2) of a stationary robot at the origin, and delivery flags."""
    rng = np.random.default_rng(seed)
    state = GpsState.stationary(quality, rng.standard_normal((ROBOTS, 2)))
    origin = np.zeros(ROBOTS)
    errors = np.empty((FIXES, ROBOTS, 2))
    delivered = np.empty((FIXES, ROBOTS), dtype=bool)
    for k in range(FIXES):
        normals = rng.standard_normal((ROBOTS, gps.NORMALS_PER_FIX))
        uniforms = rng.random((ROBOTS, gps.UNIFORMS_PER_FIX))
        delivered[k] = gps.sample_fix(state, origin, origin, quality, normals, uniforms, float(k), CONFIG)
        errors[k, :, 0], errors[k, :, 1] = state.east_m, state.north_m
    return errors, delivered


def _correlation_time_s(series: np.ndarray, lag: int) -> float:
    """Correlation time from the autocorrelation at one lag, assuming exp(-lag / tau).

    The process is known to be zero-mean, so it is not centred per robot (which would bias the
    estimate low by about 2 tau / length).
    """
    acf = np.mean(series[lag:] * series[:-lag]) / np.mean(series * series)
    return float(-lag / np.log(acf))


@pytest.mark.parametrize(("sigma", "tau"), [(3.0, 60.0), (15.0, 120.0)])
def test_bias_rms_and_correlation_time_match_the_field(sigma: float, tau: float) -> None:
    errors, _ = _errors(_quality(sigma, tau, white=0.0))
    assert np.sqrt(np.mean(errors**2)) == pytest.approx(sigma, rel=0.10)
    assert _correlation_time_s(errors, lag=round(tau)) == pytest.approx(tau, rel=0.10)


def test_white_noise_adds_in_quadrature() -> None:
    errors, _ = _errors(_quality(3.0, 60.0, white=2.0))
    assert np.sqrt(np.mean(errors**2)) == pytest.approx(np.hypot(3.0, 2.0), rel=0.10)


def test_bias_update_is_exact_for_any_interval() -> None:
    rng = np.random.default_rng(3)
    bias = 5.0 * rng.standard_normal((100_000, 2))
    sigma, tau = np.full(100_000, 5.0), np.full(100_000, 30.0)
    later = gps.advance_bias(bias, sigma, tau, 45.0, rng.standard_normal((100_000, 2)))
    assert np.std(later) == pytest.approx(5.0, rel=0.02)
    assert np.corrcoef(bias[:, 0], later[:, 0])[0, 1] == pytest.approx(np.exp(-1.5), abs=0.01)


def test_dropouts_miss_fixes_at_the_configured_rate() -> None:
    _, delivered = _errors(_quality(3.0, 60.0, 1.0, dropout=0.2))
    assert delivered.mean() == pytest.approx(np.exp(-0.2), rel=0.02)


def test_held_fixes_repeat_the_previous_fix() -> None:
    errors, delivered = _errors(_quality(3.0, 60.0, 1.0, hold=0.3))
    assert delivered.all()
    repeated = np.all(errors[1:] == errors[:-1], axis=2)
    assert repeated.mean() == pytest.approx(0.3, rel=0.05)


def test_reported_accuracy_is_near_the_68_percent_error_radius() -> None:
    quality = _quality(5.0, 60.0, 2.0)
    accuracy = gps.reported_accuracy_m(quality, np.random.default_rng(1).standard_normal(ROBOTS), CONFIG)
    errors, _ = _errors(quality)
    radius_68 = np.quantile(np.hypot(errors[..., 0], errors[..., 1]), 0.68)
    assert np.median(accuracy) == pytest.approx(radius_68, rel=0.15)


def test_simulation_delivers_one_fix_per_second_from_the_first_fix() -> None:
    sim = BatchSimulation(FlatWorld(), seeds=(0, 1))
    assert not sim.gps.has_fix.any()
    sim.run(19, 1500, 1500)
    assert not sim.gps.has_fix.any()
    sim.run(1, 1500, 1500)
    assert sim.gps.fix_count.tolist() == [1, 1]
    sim.run(20 * 9, 1500, 1500)
    assert sim.gps.fix_count.tolist() == [10, 10]
    assert sim.gps.last_fix_s.tolist() == pytest.approx([10.0, 10.0])
