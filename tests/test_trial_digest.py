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
PINNED_SHA256 = "7815bde631a4543d6fcf7911a95ce18380a37002ac67318d7b17edba7877c0f1"
"""Re-pinned with the calibration closed on both Aldrich course times (issue 14 item 2: robot.yaml's
speed_scale and the new surface_loss_scale, fitted by `bt-nav experiment calibrate`), which change
every trial's speeds by design (the code change alone, loss scale 1, kept the previous digest), and
with the road-following trial driving the re-trained `dqn.pt` (issue 19.2: it learned with route
progress on the recalibrated robot and breaks ties with that robot's turn table at the `fast`
pulse). Before those: the simulator's difficulty model (per-surface speed, GPS zones derived from
the park geometry) and the new camera and segmenter (issue 19) changed trials by design; the speed
work (lockstep batches, one kinematics, lazy camera frames) was checked against this test and kept
trials bit for bit."""


def test_short_protocol_writes_the_pinned_trials_csv(tmp_path: Path) -> None:
    specs = expand(PAPER_CONDITIONS, 1, TREES, SHORT_PROTOCOL)
    csv = write_trials_csv(tmp_path / "trials.csv", run_trials(specs, workers=1, progress=False))
    outcomes = [line.split(",")[8] for line in csv.read_text().splitlines()[1:]]
    assert {"reached", "skipped", "not_targeted", "pending"} <= set(outcomes)
    assert hashlib.sha256(csv.read_bytes()).hexdigest() == PINNED_SHA256
