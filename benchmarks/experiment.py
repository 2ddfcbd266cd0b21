"""Throughput of the paper's protocol through the `bt-nav` entry point, against the bare-tree floor.

1. ``bt-nav experiment paper --seeds S --workers W`` in a subprocess, as a user runs it (its spawned
   workers re-run the entry script, so whatever the CLI imports is paid for): wall time, trials/s,
   CPU seconds per trial (the subprocess and its workers), and the time the ``--target-seeds``
   protocol would take at that rate.
2. The floor, measured in the same run: a bare py_trees tree of the default mission's shape ticked as
   many times as the protocol's trials ticked (their clock seconds at the control rate), spread over
   the W workers; the protocol's wall time over the floor's is how far the simulator and the
   behaviours are from the cost of the tree alone (goal: <= 1.25x).
3. The lockstep against one trial at a time on the same specs (``--compare-seeds`` of the protocol
   without road following), alternated ``--runs`` times in this process on one worker: median CPU
   seconds per trial of each and their ratio.

The machine may be shared: quote the ratios, which are measured in the same run.
Run: ``python benchmarks/experiment.py [--seeds 5] [--workers 2] [--target-seeds 100]``.
Goal: the 100-seed protocol (1,700 trials) in <= 150 s on a 2-core machine.
"""

from __future__ import annotations

import argparse
import os
import resource
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from tick import _bare_tree

from bt_nav.experiments.protocol import PAPER_CONDITIONS, available_conditions, expand
from bt_nav.experiments.runner import run_chunk
from bt_nav.experiments.store import OUTCOMES_FILE, read_outcomes

TREES = Path(__file__).resolve().parents[1] / "trees"
GOAL_S = 150.0
FLOOR_GOAL = 1.25
RATE_HZ = 10.0


def _children_cpu_s() -> float:
    usage = resource.getrusage(resource.RUSAGE_CHILDREN)
    return usage.ru_utime + usage.ru_stime


def _protocol(seeds: int, workers: int, out: Path) -> tuple[int, float, float, int]:
    """Trials, wall seconds, CPU seconds and control ticks of the protocol run by `bt-nav`."""
    entry = Path(sys.executable).with_name("bt-nav")
    command = [str(entry), "experiment", "paper", "--seeds", str(seeds), "--workers", str(workers),
               "--trees", str(TREES), "--out", str(out)]  # fmt: skip
    cpu0, start = _children_cpu_s(), time.perf_counter()
    subprocess.run(command, check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    wall_s, cpu_s = time.perf_counter() - start, _children_cpu_s() - cpu0
    outcomes = read_outcomes(out / OUTCOMES_FILE).values()
    ticks = sum(round(o.elapsed_s * RATE_HZ) + 1 for o in outcomes)
    return len(outcomes), wall_s, cpu_s, ticks


def _bare_tick_s(ticks: int = 20_000, runs: int = 5) -> float:
    """Median seconds per tick of the bare tree of the default mission's shape."""
    tree = _bare_tree()
    samples = []
    for _ in range(runs):
        start = time.perf_counter()
        for _ in range(ticks):
            tree.tick()
        samples.append((time.perf_counter() - start) / ticks)
    return statistics.median(samples)


def _cpu_per_trial(seeds: int, runs: int) -> tuple[float, float, float]:
    """Median CPU seconds per trial one at a time and in lockstep, alternated, and their ratio."""
    specs = [s for s in expand(PAPER_CONDITIONS, seeds, TREES) if "road" not in s.condition]
    run_chunk(specs[:1])  # warm-up: missions and worlds load once per process
    pairs = []
    for _ in range(runs):
        start = time.process_time()
        for spec in specs:
            run_chunk([spec])
        middle = time.process_time()
        run_chunk(specs)
        pairs.append(((middle - start) / len(specs), (time.process_time() - middle) / len(specs)))
    ratio = statistics.median(a / b for a, b in pairs)
    return statistics.median(a for a, _ in pairs), statistics.median(b for _, b in pairs), ratio


def main() -> None:
    """Time the protocol through `bt-nav`, the bare-tree floor and the lockstep, and print them."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=5, help="repetitions of the protocol timed")
    parser.add_argument("--workers", type=int, default=os.cpu_count() or 1, help="worker processes")
    parser.add_argument("--target-seeds", type=int, default=100, help="protocol size the goal is about")
    parser.add_argument("--compare-seeds", type=int, default=1, help="repetitions for lockstep vs alone")
    parser.add_argument("--runs", type=int, default=3, help="alternating runs of lockstep vs alone")
    args = parser.parse_args()

    out = Path(tempfile.mkdtemp(prefix="bt_nav_bench_"))
    try:
        trials, wall_s, cpu_s, ticks = _protocol(args.seeds, args.workers, out)
    finally:
        shutil.rmtree(out, ignore_errors=True)
    rate = trials / wall_s
    print(
        f"protocol x {args.seeds} seeds via bt-nav: {trials} trials in {wall_s:.1f} s on {args.workers} "
        f"workers ({rate:.2f} trials/s, {cpu_s / trials:.3f} CPU-s/trial, {ticks / trials:.0f} ticks/trial)"
    )
    target = len(expand(available_conditions(PAPER_CONDITIONS, TREES)[0], args.target_seeds, TREES))
    projected = target / rate
    print(
        f"protocol x {args.target_seeds} seeds ({target} trials): {projected:.0f} s projected at that rate "
        f"(likely high: a short run pays start-up and smaller batches; --seeds {args.target_seeds} "
        f"measures it); goal <= {GOAL_S:.0f} s: {'met' if projected <= GOAL_S else 'not met'}"
    )
    tick_s = _bare_tick_s()
    floor_s = ticks * tick_s / args.workers
    print(
        f"floor: bare py_trees tree {tick_s * 1e6:.1f} µs/tick x {ticks} ticks / {args.workers} workers = "
        f"{floor_s:.1f} s ({trials / floor_s:.2f} trials/s); protocol / floor = {wall_s / floor_s:.2f}x "
        f"(goal <= {FLOOR_GOAL}x)"
    )
    alone, together, ratio = _cpu_per_trial(args.compare_seeds, args.runs)
    print(
        f"one worker, protocol without road following x {args.compare_seeds} seeds: "
        f"{alone:.3f} CPU-s/trial one at a time, {together:.3f} in lockstep ({ratio:.2f}x), "
        f"medians of {args.runs} alternating runs"
    )


if __name__ == "__main__":
    main()
