"""Speed of the patience model: vectorised S(t) evaluations and the cost of one decision call.

Run: python benchmarks/patience.py
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _timing import median_seconds

from bt_nav.patience import PatienceModel


def main() -> None:
    """Print evaluations per second of S(t) and microseconds per decision call (medians of 7)."""
    model = PatienceModel.for_serotonin("low")
    t = np.random.default_rng(0).uniform(0.0, 200.0, 1_000_000)
    vectorised = median_seconds(lambda: model.survival(t))
    exp_baseline = median_seconds(lambda: np.exp(t))
    print(f"S(t) vectorised: {t.size / vectorised:,.0f} evaluations/s "
          f"({vectorised / exp_baseline:.1f}x the cost of numpy.exp on the same array)")  # fmt: skip

    decision = model.decision(np.random.default_rng(0))
    polls = np.arange(0.0, 60.0, 0.1)  # below every quit: each call is a plain poll or one draw

    def poll_one_minute() -> None:
        decision.reset()
        for elapsed in polls:
            decision.should_quit(float(elapsed))

    per_call = median_seconds(poll_one_minute) / polls.size
    print(f"decision call at 10 Hz polling: {per_call * 1e6:.2f} µs/call (median of 7 runs)")


if __name__ == "__main__":
    main()
