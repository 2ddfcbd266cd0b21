"""Online learning in the mission: it learns, saves its weights, and the next run resumes them."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import torch
from typer.testing import CliRunner

from bt_nav.behaviours.follow_sidewalk import FollowSidewalkConfig
from bt_nav.cli.main import app
from bt_nav.errors import ConfigError
from bt_nav.missions.loader import load_mission
from bt_nav.policies.dqn import DQNAgent, DQNConfig
from bt_nav.settings import resolve_settings
from bt_nav.training.online import run_online_learning
from bt_nav.tree import create_follow_sidewalk
from bt_nav.trial import plan_trial, run_trial
from tests.test_follow_sidewalk import _road

LEARNING = Path(__file__).parents[1] / "trees" / "aldrich_learning.yaml"
QUICK = DQNConfig(learning_starts=4, batch_size=4, buffer_size=500)
"""Learning from the fifth transition on, so that a few seconds of mission train the network."""

torch.set_num_threads(1)


def _weights(agent: DQNAgent) -> list[torch.Tensor]:
    return [p.detach().clone() for p in agent.q.parameters()]


def test_trials_of_the_learning_mission_train_the_network_and_save_it(tmp_path: Path) -> None:
    history = run_online_learning(LEARNING, trials=2, out=tmp_path, trial_s=20.0, config=QUICK)
    assert [r.trial for r in history] == [1, 2] and [r.seed for r in history] == [0, 1]
    assert 0 < history[0].actions < history[1].actions and history[1].updates > 0
    assert all(0.0 <= r.on_road_share <= 1.0 and r.distance_m > 5.0 for r in history)
    saved = DQNAgent.load(tmp_path / "dqn.pt")
    assert saved.steps == history[1].actions
    fresh = DQNAgent(QUICK, seed=0)  # the network the trials started from
    assert any(not torch.equal(a, b) for a, b in zip(_weights(saved), _weights(fresh), strict=True))


def _run_learning_mission(seed: int) -> None:
    plan = plan_trial(load_mission(LEARNING), resolve_settings(seed=seed, time_limit_s=20.0))
    assert run_trial(plan).reason == "time_limit"


def test_the_learning_mission_keeps_its_weights_between_runs(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.chdir(tmp_path)  # the mission keeps runs/aldrich_learning/dqn.pt under the working folder
    saved = tmp_path / "runs" / "aldrich_learning" / "dqn.pt"
    _run_learning_mission(0)
    first = DQNAgent.load(saved)
    assert first.steps > 0 and first.epsilon > first.config.epsilon_end  # from scratch: still exploring
    _run_learning_mission(1)
    second = DQNAgent.load(saved)
    assert second.steps > first.steps  # resumed: the action count (and exploration) went on


def test_a_learned_model_that_does_not_load_stops_the_run_with_its_path(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.chdir(tmp_path)
    saved = tmp_path / "runs" / "aldrich_learning" / "dqn.pt"
    saved.parent.mkdir(parents=True)
    saved.write_bytes(b"half a checkpoint")
    with pytest.raises(ConfigError, match=r"FollowSidewalk: learned_model: checkpoint '.*dqn\.pt'"):
        _run_learning_mission(0)
    assert saved.read_bytes() == b"half a checkpoint"  # never replaced by a fresh network


def test_learning_options_need_learn_and_the_turn_table_must_match_the_pulse() -> None:
    with pytest.raises(ValueError, match=r"learned_model.*needs `learn: true`"):
        FollowSidewalkConfig(learned_model="x.pt")
    slow = DQNAgent(DQNConfig(mask_width=16, mask_height=12, hidden=16))  # its table is for 1700 µs
    follow = create_follow_sidewalk(agent=slow, segmenter=_road, throttle="slow")
    with pytest.raises(ConfigError, match=r"turn table is for throttle 1700 µs.*1600 µs"):
        follow.setup()


def test_train_online_writes_the_curve_and_its_csv(tmp_path: Path) -> None:
    args = ["train", "online", "--out", str(tmp_path), "--trials", "2", "--trial-s", "10",
            "--mission", str(LEARNING), "--window", "2"]  # fmt: skip
    result = CliRunner().invoke(app, args)
    assert result.exit_code == 0, result.output
    rows = (tmp_path / "online.csv").read_text().splitlines()
    assert rows[0].startswith("trial,seed,actions") and len(rows) == 3
    assert (tmp_path / "online.png").stat().st_size > 1000 and (tmp_path / "dqn.pt").is_file()
    assert np.isfinite(float(rows[2].split(",")[7]))  # route progress
