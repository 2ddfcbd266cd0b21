"""The DQN parts: replay buffer, epsilon, double-DQN learning, the waypoint tie-break, checkpoints."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import torch

from bt_nav.errors import ConfigError
from bt_nav.policies.dqn import (
    DQNAgent,
    DQNConfig,
    MaskStack,
    ReplayBuffer,
    bearing_features,
    choose_toward,
    footprint_on_road,
    linear_epsilon,
)

torch.set_num_threads(1)
TINY = DQNConfig(
    mask_width=16, mask_height=12, hidden=16, batch_size=8, learning_starts=8, buffer_size=64, bearing=False
)


def test_replay_buffer_is_preallocated_and_wraps() -> None:
    config = DQNConfig(stack=1, mask_width=8, mask_height=8)
    buffer = ReplayBuffer(4, config, np.random.default_rng(0))
    assert buffer.obs.shape == (4, 1, 8, 8) and buffer.obs.dtype == np.uint8
    for i in range(6):
        obs = {"image": np.full((1, 8, 8), i / 10, np.float32), "bearing": np.array([0.0, 1.0], np.float32)}
        nxt = {"image": np.ones((1, 8, 8), np.float32), "bearing": np.array([1.0, 0.0], np.float32)}
        buffer.add(obs, i % 5, float(i), nxt, i == 5)
    assert len(buffer) == 4
    assert sorted(buffer.rewards.tolist()) == [2.0, 3.0, 4.0, 5.0]
    obs, bearing, actions, rewards, next_obs, next_bearing, terminated = buffer.sample(16)
    assert obs.shape == (16, 1, 8, 8) and next_obs.max() == pytest.approx(1.0)
    assert bearing[:, 1].min() == 1.0 and next_bearing[:, 0].min() == 1.0
    assert set(rewards.tolist()) <= {2.0, 3.0, 4.0, 5.0} and actions.dtype == torch.int64
    assert terminated.dtype == torch.float32


def test_epsilon_decays_linearly_then_holds() -> None:
    cfg = DQNConfig(epsilon_start=1.0, epsilon_end=0.1, epsilon_decay_steps=100)
    assert [round(linear_epsilon(s, cfg), 3) for s in (0, 50, 100, 1000)] == [1.0, 0.55, 0.1, 0.1]


def test_config_checks_one_turn_per_action() -> None:
    with pytest.raises(ConfigError, match="action_turn_deg"):
        DQNConfig(steering_us=(1400, 1600), action_turn_deg=(-80.0, 0.0, 80.0))
    assert DQNConfig(steering_us=(1450, 1550), action_turn_deg=(-30.0, 30.0)).n_actions == 2


def test_learns_a_one_step_bandit() -> None:
    """Action 3 pays 1, the rest 0, and every step ends the episode: Q(3) must come out on top."""
    agent = DQNAgent(TINY, seed=0)
    obs = np.zeros(TINY.observation_shape, np.float32)
    for step in range(300):
        action = step % TINY.n_actions
        agent.observe(obs, action, 1.0 if action == 3 else 0.0, obs, terminated=True)
    q = agent.q_values(obs)
    assert int(np.argmax(q)) == 3
    assert q[3] == pytest.approx(1.0, abs=0.2)


def test_target_network_syncs_every_n_updates() -> None:
    agent = DQNAgent(TINY.model_copy(update={"target_update_every": 5}), seed=0)
    obs = np.zeros(TINY.observation_shape, np.float32)
    for _ in range(TINY.learning_starts):
        agent.buffer.add(obs, 0, 1.0, obs, False)
    for _ in range(4):
        agent.update()
    pairs = lambda: zip(agent.q.parameters(), agent.target.parameters(), strict=True)  # noqa: E731
    differs = any(not torch.equal(a, b) for a, b in pairs())
    agent.update()
    same = all(torch.equal(a, b) for a, b in pairs())
    assert differs and same


@pytest.mark.parametrize(
    ("margin", "turn_deg", "expected"),
    [(0.0, 60.0, 2), (1.0, 60.0, 3), (1.0, -70.0, 1), (1.0, -170.0, 1), (14.0, -170.0, 0), (0.15, 60.0, 3)],
)
def test_tie_break_takes_the_near_best_action_closest_to_the_bearing(
    margin: float, turn_deg: float, expected: int
) -> None:
    q = np.array([-3.0, 9.2, 10.0, 9.9, 8.0], np.float32)
    assert choose_toward(q, turn_deg, margin, DQNConfig()) == expected


def test_mask_stack_starts_full_and_shifts() -> None:
    stack = MaskStack(3, 4, 3)
    first = stack.push(np.zeros((12, 16), bool))
    assert first.shape == (3, 3, 4) and first.max() == 0.0
    shifted = stack.push(np.ones((12, 16), bool))
    assert shifted[:2].max() == 0.0 and shifted[2].min() == 1.0


def test_footprint_is_the_ground_just_ahead() -> None:
    mask = np.zeros((30, 40), np.float32)
    assert not footprint_on_road(mask)
    mask[25:, 14:27] = 1.0
    assert footprint_on_road(mask)


def test_checkpoint_round_trip_resumes_the_exploration_schedule(tmp_path: Path) -> None:
    agent = DQNAgent(TINY.model_copy(update={"epsilon_decay_steps": 100}), seed=3)
    agent.steps = 40
    agent.save(tmp_path / "dqn.pt")
    loaded = DQNAgent.load(tmp_path / "dqn.pt")
    obs = np.random.default_rng(0).random(TINY.observation_shape, dtype=np.float32)
    assert loaded.config == agent.config
    assert loaded.steps == 40 and loaded.epsilon == pytest.approx(agent.epsilon)
    np.testing.assert_array_equal(loaded.q_values(obs), agent.q_values(obs))


def test_a_checkpoint_without_an_action_count_counts_as_trained(tmp_path: Path) -> None:
    path = tmp_path / "dqn.pt"
    DQNAgent(TINY).save(path)
    payload = torch.load(path, weights_only=True)
    del payload["state_dict"]["agent.actions_taken"]
    torch.save(payload, path)
    assert DQNAgent.load(path).epsilon == pytest.approx(TINY.epsilon_end)


def test_the_bearing_reaches_the_q_values() -> None:
    agent = DQNAgent(TINY.model_copy(update={"bearing": True}), seed=0)
    image = np.zeros(TINY.observation_shape, np.float32)
    left = agent.q_values({"image": image, "bearing": bearing_features(-90.0)})
    right = agent.q_values({"image": image, "bearing": bearing_features(90.0)})
    assert not np.array_equal(left, right)
    with pytest.raises(ConfigError, match="bearing"):
        agent.q_values(image)


def test_corrupted_checkpoint_names_the_file(tmp_path: Path) -> None:
    path = tmp_path / "broken.pt"
    path.write_bytes(b"not a checkpoint")
    with pytest.raises(ConfigError, match=r"broken\.pt.*not a readable"):
        DQNAgent.load(path)
    with pytest.raises(ConfigError, match="no such file"):
        DQNAgent.load(tmp_path / "missing.pt")


def test_mismatched_checkpoint_names_the_mismatch(tmp_path: Path) -> None:
    path = tmp_path / "dqn.pt"
    DQNAgent(TINY).save(path)
    payload = torch.load(path, weights_only=True)
    payload["config"]["stack"] = 3  # the weights were built for 2 masks
    torch.save(payload, path)
    with pytest.raises(ConfigError, match=r"dqn\.pt.*do not match.*size mismatch"):
        DQNAgent.load(path)
    payload["kind"] = "segmenter"
    torch.save(payload, path)
    with pytest.raises(ConfigError, match="expected kind 'dqn'"):
        DQNAgent.load(path)
    payload["kind"], payload["config"]["gamma"] = "dqn", 2.0
    torch.save(payload, path)
    with pytest.raises(ConfigError, match="invalid config"):
        DQNAgent.load(path)


def test_act_explores_at_the_rate_before_this_action_and_picks_greedily_with_choose() -> None:
    agent = DQNAgent(
        TINY.model_copy(update={"epsilon_start": 1.0, "epsilon_end": 0.0, "epsilon_decay_steps": 1})
    )
    obs = np.zeros(TINY.observation_shape, np.float32)
    chosen: list[int] = []

    def choose(q: np.ndarray) -> int:
        chosen.append(q.size)
        return 3

    agent.act(obs, choose=choose)  # the first action explores at epsilon_start = 1: no Q-values asked
    assert chosen == [] and agent.steps == 1
    assert agent.act(obs, choose=choose) == 3 and chosen == [TINY.n_actions]  # then epsilon_end = 0
    assert agent.act(obs, explore=False, choose=choose) == 3 and agent.steps == 2  # greedy: not counted
