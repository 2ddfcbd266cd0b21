"""Wall time of the paper's protocol over many seeds, with worker processes, against one worker.

The protocol without road following is 16 trials per seed (Encinitas 6 low + 6 high, Aldrich 4
high), so 100 seeds are 1,600 trials; the issue's 1,700 counts the road-following trial as well, which
joins (and is timed) once its mission file exists. The run:

1. The protocol at ``--seeds`` repetitions on ``--workers`` processes (default: one per core):
   wall time, trials/s, and the time the full ``--target-seeds`` protocol would take at that rate.
2. The baseline in the same run: the first ``--baseline-seeds`` repetitions on one worker in this
   process (a smaller sample, since one worker is the slow case), as trials/s; the ratio of the two
   rates is the parallel speed-up.

Run: ``python benchmarks/experiment.py [--seeds 100] [--workers N] [--baseline-seeds 2]``.
Goal: the 100-seed protocol in <= 60 s on a 2-core machine.
"""

from __future__ import annotations

import argparse
import os
import time
from pathlib import Path

from bt_nav.experiments.protocol import PAPER_CONDITIONS, available_conditions, expand
from bt_nav.experiments.runner import run_trials

TREES = Path(__file__).resolve().parents[1] / "trees"
GOAL_S = 60.0


def _timed(seeds: int, workers: int) -> tuple[int, float]:
    present, _ = available_conditions(PAPER_CONDITIONS, TREES)
    specs = expand(present, seeds, TREES)
    start = time.perf_counter()
    run_trials(specs, workers=workers, progress=False)
    return len(specs), time.perf_counter() - start


def main() -> None:
    """Time the protocol and the single-worker baseline and print both."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=100, help="repetitions of the protocol timed")
    parser.add_argument("--workers", type=int, default=os.cpu_count() or 1, help="worker processes")
    parser.add_argument("--baseline-seeds", type=int, default=2, help="repetitions timed on one worker")
    parser.add_argument("--target-seeds", type=int, default=100, help="protocol size the goal is about")
    args = parser.parse_args()

    trials, wall_s = _timed(args.seeds, args.workers)
    rate = trials / wall_s
    target_trials = len(expand(available_conditions(PAPER_CONDITIONS, TREES)[0], args.target_seeds, TREES))
    print(
        f"protocol x {args.seeds} seeds: {trials} trials in {wall_s:.1f} s on {args.workers} workers "
        f"({rate:.2f} trials/s)"
    )
    projected = target_trials / rate
    kind = "measured" if args.seeds == args.target_seeds else "projected at that rate"
    print(
        f"protocol x {args.target_seeds} seeds ({target_trials} trials): {projected:.1f} s ({kind}); "
        f"goal <= {GOAL_S:.0f} s: {'met' if projected <= GOAL_S else 'not met'}"
    )

    base_trials, base_s = _timed(args.baseline_seeds, 1)
    base_rate = base_trials / base_s
    print(
        f"baseline, 1 worker, {args.baseline_seeds} seeds: {base_trials} trials in {base_s:.1f} s "
        f"({base_rate:.2f} trials/s); {args.workers} workers are {rate / base_rate:.2f}x faster"
    )


if __name__ == "__main__":
    main()
