"""Lockstep: trials stepped together in one batch give the outcomes they give alone, bit for bit."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import pytest

from bt_nav.experiments import lockstep
from bt_nav.experiments.protocol import (
    ALDRICH_HIGH,
    ALDRICH_ROAD,
    ENCINITAS_HIGH,
    ENCINITAS_LOW,
    Overrides,
    expand,
)
from bt_nav.experiments.results import TrialOutcome
from bt_nav.experiments.runner import CHUNK_TRIALS, chunks, run_chunk, run_one
from bt_nav.sim import batch as batch_module

TREES = Path(__file__).resolve().parents[1] / "trees"


def _count_batch_sizes(monkeypatch: pytest.MonkeyPatch) -> list[int]:
    """The robots of every `BatchSimulation` made from now on, in order."""
    sizes: list[int] = []
    real = batch_module.BatchSimulation

    class CountingBatch(real):  # type: ignore[misc, valid-type]
        def __init__(self, *args: object, seeds: tuple[int, ...], **kwargs: object) -> None:
            sizes.append(len(seeds))
            super().__init__(*args, seeds=seeds, **kwargs)  # type: ignore[arg-type]

    monkeypatch.setattr(batch_module, "BatchSimulation", CountingBatch)
    return sizes


def test_trials_in_one_batch_equal_the_same_trials_run_alone(monkeypatch: pytest.MonkeyPatch) -> None:
    """Low and high serotonin share a batch; two 30 s trials end, are dropped from it, the others go on."""
    specs = expand([ENCINITAS_LOW, ENCINITAS_HIGH], 1, TREES, Overrides(time_limit_s=90.0))[::3]
    specs[1] = dataclasses.replace(specs[1], overrides=Overrides(time_limit_s=30.0), record_track=True)
    specs[3] = dataclasses.replace(specs[3], overrides=Overrides(time_limit_s=30.0))
    alone = [run_one(spec) for spec in specs]
    sizes = _count_batch_sizes(monkeypatch)
    together = run_chunk(specs)
    assert sizes == [len(specs)]  # one batch for all of them
    by_spec: dict[object, TrialOutcome] = {outcome.spec: outcome for outcome in together}
    assert [by_spec[spec] for spec in specs] == alone
    assert {o.spec for o in together[:2]} == {specs[1], specs[3]}  # the 30 s trials were handed over first
    assert alone[1].elapsed_s < 40.0 < alone[0].elapsed_s and alone[1].track_east_m
    assert len({o.rows for o in alone}) > 1  # different seeds and serotonin: different trials


def test_road_following_shares_a_batch_with_shortcut_runs_and_sees_the_same_frames(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    """Two road-following trials (camera attached) and a shortcut run in one batch equal each alone."""
    specs = expand([ALDRICH_HIGH, ALDRICH_ROAD], 2, TREES, Overrides(time_limit_s=30.0))
    specs = [specs[0], *(s for s in specs if s.condition == ALDRICH_ROAD.key)]
    alone = [run_one(spec) for spec in specs]
    sizes = _count_batch_sizes(monkeypatch)
    together = {outcome.spec: outcome for outcome in run_chunk(specs)}
    assert sizes == [3]
    assert [together[spec] for spec in specs] == alone
    assert alone[1].rows != alone[2].rows  # two seeds, two road-following trials


def test_chunks_keep_a_park_together_feed_every_worker_and_spread_road_following() -> None:
    specs = expand([ENCINITAS_LOW, ENCINITAS_HIGH, ALDRICH_HIGH, ALDRICH_ROAD], 9, TREES)
    jobs = chunks(specs, workers=2)
    assert sorted(s.seed for job in jobs for s in job) == sorted(s.seed for s in specs)
    assert all(len({s.world for s in job}) == 1 for job in jobs)  # 108 Encinitas, 45 Aldrich trials
    assert len(jobs) == 5 and max(len(job) for job in jobs) <= CHUNK_TRIALS
    road = [sum(s.condition == ALDRICH_ROAD.key for s in job) for job in jobs if job[0].world == "aldrich"]
    assert road == [5, 4]  # the costly road-following trials are dealt out, not left to one job


def test_a_failing_trial_of_a_batch_is_named(tmp_path: Path) -> None:
    from bt_nav.errors import BtNavError

    good = expand([ENCINITAS_LOW], 1, TREES, Overrides(time_limit_s=5.0))[0]
    broken = dataclasses.replace(good, mission_path=tmp_path / "missing.yaml")
    with pytest.raises(BtNavError, match=r"missing\.yaml"):
        lockstep.run_lockstep([good, broken], lambda outcome: None)
