"""The patience model of docs/design.md#the-patience-model: reference values, means, invariance, seeds."""

from __future__ import annotations

import functools

import numpy as np
import pytest

from bt_nav.errors import ConfigError
from bt_nav.patience import PatienceModel

REFERENCE = {
    "low": {61: 0.99553, 68: 0.92534, 75: 0.53869, 76: 0.45786, 81: 0.12918, 91: 0.0011974},
    "high": {86: 0.99966, 93: 0.93753, 98: 0.56939, 99: 0.46253, 106: 0.032913},
}


@pytest.mark.parametrize("level", ["low", "high"])
def test_survival_matches_reference_to_five_significant_digits(level: str) -> None:
    model = PatienceModel.for_serotonin(level)
    times = np.array(list(REFERENCE[level]))
    expected = np.array(list(REFERENCE[level].values()))
    np.testing.assert_allclose(model.survival(times), expected, rtol=5e-5)


def test_presets_and_continuous_serotonin_map_to_reward_prior() -> None:
    assert PatienceModel.for_serotonin("low").reward_prior == 0.50
    assert PatienceModel.for_serotonin("high").reward_prior == pytest.approx(0.95)
    assert PatienceModel.for_serotonin(0.5).reward_prior == pytest.approx(0.725)
    assert PatienceModel.create(reward_prior=0.8).reward_prior == 0.8


def test_survival_is_one_at_zero_and_does_not_underflow_at_200_s() -> None:
    model = PatienceModel.for_serotonin("high")
    assert model.survival(0.0) == 1.0
    log_s_200 = float(model.log_survival(200.0))
    assert np.isfinite(log_s_200)
    # From 150 s on every w(k) is 1/2 to double precision: log S grows by -log 2 per second.
    assert log_s_200 - float(model.log_survival(199.0)) == pytest.approx(-np.log(2.0), rel=1e-9)
    assert 0.0 < float(model.survival(200.0)) < 1e-20


def test_survival_is_vectorised_and_non_increasing() -> None:
    model = PatienceModel.for_serotonin("low")
    t = np.linspace(0.0, 150.0, 3001)
    s = model.survival(t)
    assert s.shape == t.shape
    assert np.all(np.diff(s) <= 0.0)


@pytest.mark.parametrize(
    ("params", "field"),
    [
        ({"reward_prior": 1.0}, "reward_prior"),
        ({"reward_prior": 0.0}, "reward_prior"),
        ({"sigma_s": 0.0}, "sigma_s"),
        ({"decision_interval_s": -1.0}, "decision_interval_s"),
        ({"mu_s": float("nan")}, "mu_s"),
        ({"serotonin": 1.5}, "serotonin"),
        ({"serotonin": "medium"}, "serotonin"),
        ({"mode": "eager"}, "mode"),
        ({"patience": 3}, "patience"),
    ],
)
def test_invalid_parameters_name_the_field_and_value(params: dict[str, object], field: str) -> None:
    with pytest.raises(ConfigError, match=rf"patience\.{field}.*got"):
        PatienceModel.create(**params)


@functools.cache
def _quit_times(model: PatienceModel, runs: int, rate_hz: float, seed: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    decision = model.decision(rng)
    times = np.empty(runs)
    for run in range(runs):
        decision.reset()
        tick = 0
        while not decision.should_quit(tick / rate_hz):
            tick += 1
        assert decision.quit_time_s is not None
        times[run] = decision.quit_time_s
    return times


MEANS = {("low", "paper"): 71.1, ("high", "paper"): 96.3, ("low", "survival"): 75.9,
         ("high", "survival"): 99.2}  # fmt: skip


@pytest.mark.parametrize(("level", "mode"), list(MEANS))
def test_mean_quit_time_over_20000_runs(level: str, mode: str) -> None:
    model = PatienceModel.for_serotonin(level, mode=mode)
    times = _quit_times(model, 20_000, rate_hz=1.0, seed=11)
    assert abs(times.mean() - MEANS[level, mode]) < 0.3


@pytest.mark.parametrize("rate_hz", [0.5, 2.0, 10.0, 50.0])
@pytest.mark.parametrize(("level", "mode"), list(MEANS))
def test_quit_times_do_not_depend_on_the_tick_rate(level: str, mode: str, rate_hz: float) -> None:
    """Draws happen at decision instants only, so any polling rate gives the same quit times."""
    model = PatienceModel.for_serotonin(level, mode=mode)
    runs = 20_000 if rate_hz <= 2.0 else 2_000
    at_rate = _quit_times(model, runs, rate_hz=rate_hz, seed=11)
    at_1_hz = _quit_times(model, 20_000, rate_hz=1.0, seed=11)[:runs]
    np.testing.assert_array_equal(at_rate, at_1_hz)
    if runs == 20_000:
        assert abs(at_rate.mean() - MEANS[level, mode]) < 0.3


def test_one_call_spanning_many_instants_catches_up_one_draw_per_instant() -> None:
    model = PatienceModel.for_serotonin("high")
    decision = model.decision(np.random.default_rng(0))
    assert not decision.should_quit(0.99)
    assert decision.draws == []
    decision.should_quit(30.0)
    assert [d.t_s for d in decision.draws] == [float(k) for k in range(1, 31)]


def test_same_seed_gives_the_same_draws_bit_for_bit() -> None:
    model = PatienceModel.for_serotonin(0.3, mode="paper")

    def draws(seed: int) -> list[tuple[float, float, float, bool]]:
        decision = model.decision(np.random.default_rng(seed))
        tick = 0
        while not decision.should_quit(tick * 0.1):
            tick += 1
        return [(d.t_s, d.survival, d.u, d.quit) for d in decision.draws]

    assert draws(5) == draws(5)
    assert draws(5) != draws(6)


def test_draw_records_compare_u_with_survival() -> None:
    decision = PatienceModel.for_serotonin("low").decision(np.random.default_rng(3))
    while not decision.should_quit(len(decision.draws) + 1.0):
        pass
    *kept, last = decision.draws
    assert all(d.u <= d.survival and not d.quit for d in kept)
    assert last.quit and last.u > last.survival
    assert decision.quit_time_s == last.t_s
    assert decision.should_quit(last.t_s + 50.0)
    assert decision.draws[-1] is last


def test_survival_mode_draws_one_threshold_per_target() -> None:
    decision = PatienceModel.for_serotonin("low", mode="survival").decision(np.random.default_rng(2))
    decision.should_quit(200.0)
    assert len({d.u for d in decision.draws}) == 1
    assert decision.draws[-1].survival < decision.draws[-1].u
