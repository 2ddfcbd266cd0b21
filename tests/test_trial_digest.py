"""Same seed, same trial, bit for bit: a short paper protocol's trials.csv is pinned by its digest.

Speed work on the tree, the blackboard, the camera or the runner must not change one byte of any
trial. A change that is meant to change trials (a new simulator model, a new behaviour rule) updates
the digest in the same commit and says why.
"""

from __future__ import annotations

import hashlib
from pathlib import Path

from bt_nav.experiments.protocol import PAPER_CONDITIONS, Overrides, expand
from bt_nav.experiments.results import write_trials_csv
from bt_nav.experiments.runner import run_trials

TREES = Path(__file__).resolve().parents[1] / "trees"
SHORT_PROTOCOL = Overrides(time_limit_s=300.0)
"""One repetition of every condition (17 trials, road following included), 300 clock seconds each:
long enough for arrivals, a skip and a shortcut over passed waypoints."""
PINNED_SHA256 = "ad1b2de6c7c2172282b22a4bfe04e7b9adc65275ed0bfaa92d4d8a98dea1303b"
"""Re-pinned with the simulator's difficulty model (issue 14: per-surface speed, GPS zones derived from
the park geometry, the calibrated speed scale) and the new camera and segmenter (issue 19: the road-
following trial sees other frames), which change trials by design. Before them, the speed work was
checked against this test: it kept trials bit for bit. Re-pinned again for issue 19.2: the road-
following trial drives the re-trained `dqn.pt` (it sees the bearing to the waypoint, learned with route
progress) and breaks ties with the turn table of the `fast` pulse it drives at."""


def test_short_protocol_writes_the_pinned_trials_csv(tmp_path: Path) -> None:
    specs = expand(PAPER_CONDITIONS, 1, TREES, SHORT_PROTOCOL)
    csv = write_trials_csv(tmp_path / "trials.csv", run_trials(specs, workers=1, progress=False))
    outcomes = [line.split(",")[8] for line in csv.read_text().splitlines()[1:]]
    assert {"reached", "skipped", "not_targeted", "pending"} <= set(outcomes)
    assert hashlib.sha256(csv.read_bytes()).hexdigest() == PINNED_SHA256
