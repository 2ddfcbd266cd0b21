"""Cost of a road-following trial against a shortcut trial of the same route and seed (goal: <= 3x).

Both are the paper protocol's Aldrich trials of repetition 0 (the same seed, since the two conditions
share a seed group): `aldrich_road_following` (FollowSidewalk with its segmenter and DQN, the camera
attached) and `aldrich_high` (GoToWaypoint, no camera), each run to its end as the protocol runs it.
Each is warmed up once (the networks load), then timed ``--repeats`` times in this process; the
figures are medians of CPU seconds (this process) and wall seconds, and the ratio is road over
shortcut, measured in the same run. Per simulated second is printed too, since the two trials need
not last equally long. The road trial's CPU is split into rendering camera frames, segmenting them
and the rest (tree, physics, DQN), with the frames taken, rendered and segmented counted.

The experiment runner steps trials in lockstep batches (`bt_nav.experiments.lockstep`), where the
physics is shared and a shortcut trial costs far less than alone while a road trial's camera, segmenter
and DQN are not shared; so the same ratio is printed for ``--lockstep`` trials of each condition run as
one batch each (CPU per trial, one run), the cost the protocol pays.

Run: ``python benchmarks/road_cost.py [--repeats 5] [--lockstep 8]``.
"""

from __future__ import annotations

import argparse
import functools
import os
import statistics
import time
from collections import Counter, defaultdict
from collections.abc import Callable
from pathlib import Path
from typing import Any

from bt_nav.experiments.protocol import ALDRICH_HIGH, ALDRICH_ROAD, Condition, expand
from bt_nav.experiments.runner import run_chunk, run_one
from bt_nav.policies.segmentation import RoadSegmenter
from bt_nav.sim.camera import Camera

TREES = Path(__file__).resolve().parents[1] / "trees"
GOAL = 3.0


class Meter:
    """CPU seconds and calls of the camera's renders and the segmenter's passes, by wrapping them."""

    def __init__(self) -> None:
        self.cpu_s: defaultdict[str, float] = defaultdict(float)
        self.calls: Counter[str] = Counter()
        capture, predict = Camera.capture, RoadSegmenter.predict

        def metered_capture(camera: Camera, pose: Any) -> Callable[[], Any]:
            self.calls["taken"] += 1
            return functools.partial(self._timed, "render", capture(camera, pose))

        def metered_predict(segmenter: RoadSegmenter, images: Any) -> Any:
            return self._timed("segment", functools.partial(predict, segmenter, images))

        Camera.capture = metered_capture  # type: ignore[method-assign,assignment]
        RoadSegmenter.predict = metered_predict  # type: ignore[method-assign,assignment]

    def _timed(self, name: str, work: Callable[[], Any]) -> Any:
        start = time.process_time()
        try:
            return work()
        finally:
            self.cpu_s[name] += time.process_time() - start
            self.calls[name] += 1

    def reset(self) -> None:
        """Forget what was counted so far."""
        self.cpu_s.clear()
        self.calls.clear()


def measure(condition: Condition, repeats: int, meter: Meter) -> tuple[float, float, float, dict[str, float]]:
    """Median CPU s, median wall s, simulated s of the condition's first trial, and median meter figures."""
    spec = expand([condition], 1, TREES)[0]
    outcome = run_one(spec)  # warm-up: missions, worlds and networks load once per process
    cpus, walls, parts = [], [], []
    for _ in range(repeats):
        meter.reset()
        cpu, wall = time.process_time(), time.perf_counter()
        run_one(spec)
        cpus.append(time.process_time() - cpu)
        walls.append(time.perf_counter() - wall)
        parts.append({**{f"{k}_s": v for k, v in meter.cpu_s.items()}, **meter.calls})
    keys = {key for part in parts for key in part}
    medians = {key: statistics.median(part.get(key, 0.0) for part in parts) for key in keys}
    return statistics.median(cpus), statistics.median(walls), outcome.elapsed_s, medians


def lockstep_cpu_per_trial(condition: Condition, trials: int) -> float:
    """CPU seconds per trial of the condition's first `trials` repetitions run as one lockstep batch."""
    specs = expand([condition], trials, TREES)[:trials]
    start = time.process_time()
    run_chunk(specs)
    return (time.process_time() - start) / len(specs)


def main() -> None:
    """Time both trials and print their costs, the road trial's breakdown and the ratio."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=5, help="timed runs of each trial (median)")
    parser.add_argument("--lockstep", type=int, default=8, help="trials per condition in one batch")
    args = parser.parse_args()
    meter = Meter()
    shortcut = measure(ALDRICH_HIGH, args.repeats, meter)
    road = measure(ALDRICH_ROAD, args.repeats, meter)
    print(f"medians of {args.repeats} runs; load average {os.getloadavg()[0]:.1f} on {os.cpu_count()} CPUs")
    for label, (cpu, wall, sim, _) in (("shortcut (aldrich_high)", shortcut), ("road following", road)):
        print(f"  {label}: {cpu:.2f} CPU s, {wall:.2f} wall s for {sim:.0f} simulated s")
    part = road[3]
    render_s, segment_s = part.get("render_s", 0.0), part.get("segment_s", 0.0)
    rest_s = road[0] - render_s - segment_s
    taken, rendered, segmented = (part.get(key, 0) for key in ("taken", "render", "segment"))
    print(
        f"  road following, of which: rendering {rendered:.0f} of the {taken:.0f} frames taken "
        f"{render_s:.2f} CPU s, segmenting {segmented:.0f} frames {segment_s:.2f} CPU s,"
    )
    print(f"    the rest (tree, physics, DQN) {rest_s:.2f} CPU s = {rest_s / shortcut[0]:.2f}x the shortcut")
    ratio = road[0] / shortcut[0]
    per_sim = (road[0] / road[2]) / (shortcut[0] / shortcut[2])
    verdict = "met" if ratio <= GOAL else "not met"
    print(f"road / shortcut: {ratio:.2f}x CPU per trial ({per_sim:.2f}x per simulated second); "
          f"goal <= {GOAL:.0f}x: {verdict}")  # fmt: skip
    meter.reset()
    lock_shortcut = lockstep_cpu_per_trial(ALDRICH_HIGH, args.lockstep)
    lock_road = lockstep_cpu_per_trial(ALDRICH_ROAD, args.lockstep)
    print(
        f"in lockstep ({args.lockstep} trials a batch, as the protocol runs them): shortcut "
        f"{lock_shortcut:.2f}, road following {lock_road:.2f} CPU s a trial "
        f"= {lock_road / lock_shortcut:.2f}x"
    )


if __name__ == "__main__":
    main()
