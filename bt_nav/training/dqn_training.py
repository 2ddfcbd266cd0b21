"""The episode loop that trains a `DQNAgent` in a Gymnasium env of mask stacks (and bearings)."""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import gymnasium as gym
import numpy as np

from bt_nav.errors import ConfigError
from bt_nav.policies.dqn import DQNAgent, DQNConfig


@dataclass(frozen=True, slots=True)
class EpisodeStats:
    """What one training episode did (names as in CleanRL's charts).

    Args:
        episode: Episode index, from 0.
        episodic_return: Sum of rewards.
        episodic_length: Actions taken.
        epsilon: Exploration rate at the episode's end.
        td_loss: Mean TD loss over the episode's updates (nan before learning starts).
    """

    episode: int
    episodic_return: float
    episodic_length: int
    epsilon: float
    td_loss: float


def check_observations(config: DQNConfig, space: gym.spaces.Space[Any]) -> None:
    """Refuse an observation space the network cannot take: the mask stack's shape, and the bearing.

    Raises:
        ConfigError: The image's shape differs, or the bearing is missing or unexpected.
    """
    has_bearing = isinstance(space, gym.spaces.Dict)
    image = space["image"] if isinstance(space, gym.spaces.Dict) else space
    shape = getattr(image, "shape", None)
    if shape != config.observation_shape:
        raise ConfigError(f"Expected observations of shape {config.observation_shape}, actually: {shape}")
    if has_bearing != config.bearing:
        raise ConfigError(
            f"Expected observations {'with' if config.bearing else 'without'} the bearing to the target "
            f"(DQNConfig.bearing {config.bearing}; the env's `include_bearing` must match)"
        )


def train_in_env(
    agent: DQNAgent,
    env: gym.Env[Any, Any],
    episodes: int,
    seed: int = 0,
    on_episode: Callable[[EpisodeStats], object] | None = None,
) -> list[EpisodeStats]:
    """Train an agent for a number of episodes in an env whose observations are mask stacks.

    Args:
        agent: The agent to train (its config must match the env's observation shape).
        env: A Gymnasium env whose observations the agent's network takes (`check_observations`).
        episodes: Episodes to run.
        seed: Seed of the first reset (later resets continue the env's generator).
        on_episode: Called after each episode with its statistics.

    Returns:
        One record per episode.

    Raises:
        ConfigError: The env's observations do not match the agent's network.
    """
    check_observations(agent.config, env.observation_space)
    history: list[EpisodeStats] = []
    for episode in range(episodes):
        obs, _ = env.reset(seed=seed if episode == 0 else None)
        total, length, losses, done = 0.0, 0, [], False
        while not done:
            action = agent.act(obs)
            next_obs, reward, terminated, truncated, _ = env.step(np.int64(action))
            loss = agent.observe(obs, action, float(reward), next_obs, bool(terminated))
            if loss is not None:
                losses.append(loss)
            obs, total, length = next_obs, total + float(reward), length + 1
            done = bool(terminated or truncated)
        stats = EpisodeStats(
            episode, total, length, agent.epsilon, float(np.mean(losses)) if losses else math.nan
        )
        history.append(stats)
        if on_episode is not None:
            on_episode(stats)
    return history
