"""Simulated camera speed: median milliseconds to render one 160x120 frame, against the segmenter's pass.

The baseline, measured in the same run, is the shipped segmenter on the same frames: the camera feeds
it once per control step, so the ratio says whether rendering could ever be the road pipeline's
bottleneck. Run: ``python benchmarks/camera.py [--repeats 7] [--frames 50]``.
"""

from __future__ import annotations

import argparse

import torch
from _timing import median_seconds

from bt_nav.behaviours.follow_sidewalk import shipped_model
from bt_nav.policies.segmentation import RoadSegmenter, load_segmenter
from bt_nav.sim.camera import Camera
from bt_nav.sim.world import Pose, load_world

POSE = Pose(-9.2, -38.9, 147.0)
"""On an Aldrich sidewalk, looking along it."""


def main() -> None:
    """Print the median render and segmenter times per frame and their ratio."""
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--repeats", type=int, default=7, help="Timed runs; the median is reported.")
    parser.add_argument("--frames", type=int, default=50, help="Frames per run.")
    args = parser.parse_args()
    torch.set_num_threads(1)
    camera = Camera(load_world("aldrich"), seed=0)
    seg_path = shipped_model("segmenter.pt")
    segmenter = load_segmenter(seg_path) if seg_path.exists() else RoadSegmenter()
    image, _ = camera.render(POSE)

    def render() -> None:
        for _ in range(args.frames):
            camera.render(POSE)

    def segment() -> None:
        for _ in range(args.frames):
            segmenter(image)

    render_ms = 1e3 * median_seconds(render, args.repeats) / args.frames
    segment_ms = 1e3 * median_seconds(segment, args.repeats) / args.frames
    print(f"camera render: median {render_ms:.2f} ms per 160x120 frame (1 thread)")
    print(f"segmenter (baseline, same run): median {segment_ms:.2f} ms per frame")
    print(f"render / segmenter: {render_ms / segment_ms:.2f}")


if __name__ == "__main__":
    main()
