"""Our DQN vs Stable-Baselines3's DQN on ``bt_nav/SidewalkFollow-v0``, with the same step budget.

Trains our `DQNAgent` for `--episodes` episodes in the training park (as ``bt-nav train dqn`` does),
counts the actions it took, then trains SB3's ``DQN("MultiInputPolicy", env)`` (the observation is
the 2 x 30 x 40 mask stack, too small for SB3's NatureCNN, and the bearing to the waypoint: SB3
flattens both into its MLP) for exactly that many timesteps on the same environment, with the
learning settings matched to ours (gamma, learning rate, batch, buffer, learning starts, target sync,
one gradient step per action, the same epsilon schedule). Both drive the 300 m held-out course
(the longest sidewalk of the held-out park, true masks) greedily, and with our waypoint tie-break
applied to their Q-values, from 20 seeds; the report gives each one's route progress along the course
and share on the sidewalk with 95 % intervals, and the ours/SB3 ratios of both.

Needs the sb3 extra (``make install`` has it).
Usage: ``python benchmarks/sb3_compare.py [--episodes 200] [--steps 100] [--seed 0]``.
"""

from __future__ import annotations

import argparse
import time

import numpy as np
import torch
from stable_baselines3 import DQN

from bt_nav.policies.dqn import DQNAgent, DQNConfig, Observation
from bt_nav.randomness import seed_everything
from bt_nav.training.dqn_training import train_in_env
from bt_nav.training.runs import FAST_THROTTLE_US, dqn_config_for, evaluate_course
from bt_nav.training.sidewalk_env import SidewalkFollowEnv


class _SB3Agent(DQNAgent):
    """Our agent's interface around SB3's Q-network, so both drive the course through the same code."""

    def __init__(self, model: DQN, config: DQNConfig) -> None:
        super().__init__(config.model_copy(update={"buffer_size": 1}))  # the buffer is SB3's
        self.model = model

    def q_values(self, obs: Observation) -> np.ndarray:
        """SB3's Q-values of one observation."""
        tensors, _ = self.model.policy.obs_to_tensor(obs)
        with torch.no_grad():
            values = self.model.q_net(tensors)
        return np.asarray(values[0].numpy(), dtype=np.float32)


def main() -> None:
    """Train both agents on the same budget and print their held-out on-sidewalk fractions."""
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--episodes", type=int, default=200, help="Our training episodes (sets the budget).")
    parser.add_argument("--steps", type=int, default=100, help="Most actions per episode.")
    parser.add_argument("--world", default="encinitas", help="Training park.")
    parser.add_argument("--test-world", default="aldrich", help="Held-out park.")
    parser.add_argument("--course-m", type=float, default=300.0, help="Held-out course length, m.")
    parser.add_argument("--seed", type=int, default=0, help="Seed of envs, agents and torch.")
    parser.add_argument("--course-seeds", type=int, default=20, help="Held-out course drives.")
    args = parser.parse_args()
    torch.set_num_threads(1)
    seed_everything(args.seed)

    def env() -> SidewalkFollowEnv:
        return SidewalkFollowEnv(
            args.world, max_steps=args.steps, terminate_off_sidewalk=False, throttle_us=FAST_THROTTLE_US
        )

    start = time.perf_counter()
    config = dqn_config_for(env())
    ours = DQNAgent(config, args.seed)
    train_in_env(ours, env(), args.episodes, args.seed)
    ours_s, budget = time.perf_counter() - start, ours.steps

    start = time.perf_counter()
    model = DQN(
        "MultiInputPolicy",
        env(),
        learning_rate=config.learning_rate,
        buffer_size=config.buffer_size,
        learning_starts=config.learning_starts,
        batch_size=config.batch_size,
        gamma=config.gamma,
        train_freq=1,
        gradient_steps=1,
        target_update_interval=config.target_update_every,
        exploration_fraction=min(1.0, config.epsilon_decay_steps / budget),
        exploration_initial_eps=config.epsilon_start,
        exploration_final_eps=config.epsilon_end,
        max_grad_norm=config.max_grad_norm,
        seed=args.seed,
        device="cpu",
    )
    model.learn(total_timesteps=budget)
    sb3_s = time.perf_counter() - start
    theirs = _SB3Agent(model, config)

    print(
        f"budget: {budget} actions ({args.episodes} episodes of ours in {args.world}); "
        f"training wall time: ours {ours_s:.0f} s, SB3 {sb3_s:.0f} s"
    )
    seeds = range(args.seed, args.seed + args.course_seeds)
    print(f"held-out course: {args.test_world}, {args.course_m:.0f} m, true masks, {len(seeds)} seeds")
    for label, margin in (("greedy (margin 0)", 0.0), ("with waypoint tie-break (margin 1)", 1.0)):
        a = evaluate_course(ours, args.test_world, args.course_m, margin, seeds)
        b = evaluate_course(theirs, args.test_world, args.course_m, margin, seeds)
        ratio = a.progress_m.mean / b.progress_m.mean if b.progress_m.mean > 0 else float("inf")
        share = a.on_sidewalk.mean / b.on_sidewalk.mean
        print(
            f"  {label}\n    ours {a.text()}\n    SB3  {b.text()}\n"
            f"    ours / SB3: progress {ratio:.2f}, share on the sidewalk {share:.2f}"
        )


if __name__ == "__main__":
    main()
