"""Median milliseconds per road-following step: segment a 160x120 frame, choose an action, one DQN update.

Usage: ``python benchmarks/road_step.py [--steps 200] [--threads 1]``. The frames are simulator renders
of the held-out park; the networks are the shipped checkpoints (or fresh ones of the same size when
none are shipped). The goal is 20 ms on the project's 2-core machine (the paper's laptop: ~400 ms).
"""

from __future__ import annotations

import argparse
import os
import statistics
import time

import numpy as np
import torch

from bt_nav.behaviours.follow_sidewalk import shipped_model
from bt_nav.policies.dqn import DQNAgent, MaskStack, Observation, bearing_features, choose_toward
from bt_nav.policies.segmentation import RoadSegmenter, load_segmenter
from bt_nav.sim.world import load_world
from bt_nav.training.render_data import render_dataset


def main() -> None:
    """Time the steps and print the median and quartiles."""
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--steps", type=int, default=200, help="Timed steps.")
    parser.add_argument("--threads", type=int, default=1, help="torch CPU threads.")
    args = parser.parse_args()
    torch.set_num_threads(args.threads)
    seg_path, dqn_path = shipped_model("segmenter.pt"), shipped_model("dqn.pt")
    segmenter = load_segmenter(seg_path) if seg_path.exists() else RoadSegmenter()
    agent = DQNAgent.load(dqn_path) if dqn_path.exists() else DQNAgent()
    images, _ = render_dataset(load_world("aldrich"), 32, seed=0)
    cfg = agent.config
    stack = MaskStack(cfg.stack, cfg.mask_width, cfg.mask_height)

    def observe(image: np.ndarray) -> Observation:
        masks = stack.push(segmenter(image))
        return {"image": masks, "bearing": bearing_features(10.0)} if cfg.bearing else masks

    previous = observe(images[0])
    for _ in range(cfg.batch_size):
        agent.buffer.add(previous, 2, 1.0, previous, False)
    times_ms = []
    for i in range(args.steps + 10):
        start = time.perf_counter()
        obs = observe(images[i % len(images)])
        action = choose_toward(agent.q_values(obs), 10.0, 1.0, cfg)
        agent.buffer.add(previous, action, 1.0, obs, False)
        agent.update()
        times_ms.append(1e3 * (time.perf_counter() - start))
        previous = obs
    q1, median, q3 = statistics.quantiles(times_ms[10:], n=4)
    load = os.getloadavg()[0]
    print(
        f"road step: median {median:.1f} ms (quartiles {q1:.1f}-{q3:.1f} ms), {args.threads} thread(s), "
        f"{os.cpu_count()} CPUs, load average {load:.1f}"
    )


if __name__ == "__main__":
    main()
