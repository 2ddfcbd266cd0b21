"""`bt-nav run` as a user runs it: in a pseudo-terminal with the live view, piped, and killed mid-run."""

from __future__ import annotations

import json
import os
import pty
import re
import select
import signal
import subprocess
import sys
from pathlib import Path

import gpxpy
import pytest

from bt_nav.logs.jsonl import read_events

ROOT = Path(__file__).parents[1]
MISSION = ROOT / "trees" / "encinitas_high.yaml"
BT_NAV = [sys.executable, "-m", "bt_nav"]


def _run_in_pty(args: list[str], timeout_s: float) -> tuple[int, str]:
    """Run a command on a pseudo-terminal of 140x45 and return its exit code and everything it drew."""
    master, slave = pty.openpty()
    os.set_blocking(master, False)
    env = {**os.environ, "COLUMNS": "140", "LINES": "45", "TERM": "xterm-256color"}
    process = subprocess.Popen(args, stdin=slave, stdout=slave, stderr=slave, env=env, cwd=ROOT)
    os.close(slave)
    chunks: list[bytes] = []
    try:
        while True:
            ready, _, _ = select.select([master], [], [], timeout_s)
            if not ready:
                process.kill()
                raise AssertionError("bt-nav run drew nothing for too long")
            try:
                data = os.read(master, 65536)
            except OSError:  # the child closed the terminal
                break
            if not data:
                break
            chunks.append(data)
    finally:
        os.close(master)
    return process.wait(timeout=timeout_s), b"".join(chunks).decode("utf-8", "replace")


def test_live_view_in_a_terminal_shows_tree_and_telemetry_and_writes_logs(tmp_path: Path) -> None:
    out = tmp_path / "run"
    code, screen = _run_in_pty([*BT_NAV, "run", str(MISSION), "--seed", "2", "--speed", "max",
                                "--out", str(out)], timeout_s=120.0)  # fmt: skip
    assert code == 0, screen[-2000:]
    for node in ("Mission", "ObstacleReflex", "PatienceTimeout", "GoToWaypoint", "ChooseShortcut"):
        assert node in screen
    assert "RUNNING" in screen or "SUCCESS" in screen
    assert "p(wait" in screen and "on target" in screen and "last draw" in screen
    for name in ("events.jsonl", "summary.json", "summary.csv", "track.gpx", "trial.geojson"):
        assert (out / name).stat().st_size > 0
    assert json.loads((out / "summary.json").read_text())["complete"] is True
    plain = re.sub(r"\x1b\[[0-9;?]*[A-Za-z]", "", screen)
    assert len(re.findall(r"complete after \d+(\.\d)? s", plain)) == 1  # one closing line, not two


def test_off_a_terminal_it_prints_one_line_per_event(tmp_path: Path) -> None:
    done = subprocess.run([*BT_NAV, "run", str(MISSION), "--seed", "2", "--out", str(tmp_path / "run")],
                          capture_output=True, text=True, cwd=ROOT, timeout=120)  # fmt: skip
    assert done.returncode == 0, done.stderr
    lines = done.stdout.splitlines()
    assert any("arrival" in line for line in lines)
    assert "\x1b[" not in done.stdout
    assert re.fullmatch(r"encinitas_high: complete after \d+ s; reached 10 of 10, skipped 0; "
                        r"driven \d+ m, \d+ J; logs in .*run", lines[-1])  # fmt: skip


def test_bad_options_exit_2_with_one_plain_line(tmp_path: Path) -> None:
    done = subprocess.run([*BT_NAV, "run", str(MISSION), "--speed", "warp"], capture_output=True, text=True,
                          cwd=ROOT, timeout=60)  # fmt: skip
    assert done.returncode == 2
    assert "Traceback" not in done.stderr
    assert "`speed`" in done.stderr


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM, signal.SIGKILL])
def test_a_run_killed_mid_mission_leaves_valid_logs(tmp_path: Path, sig: signal.Signals) -> None:
    out = tmp_path / "run"
    args = [*BT_NAV, "run", str(MISSION), "--speed", "20x", "--no-live", "--out", str(out)]
    process = subprocess.Popen(args, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, cwd=ROOT,
                               preexec_fn=_default_sigint)  # fmt: skip
    events = out / "events.jsonl"
    try:
        _wait_for(lambda: events.exists() and events.read_text().count('"arrival"') >= 2, process)
        _wait_for(lambda: (out / "track.gpx").exists(), process)
    finally:
        process.send_signal(sig)
        process.wait(timeout=30)
    records = [record for _, record in read_events(events)]
    assert records[0]["event"] == "trial" and any(r["event"] == "arrival" for r in records)
    assert len(gpxpy.parse((out / "track.gpx").read_text()).tracks[0].segments[0].points) > 5
    json.loads((out / "trial.geojson").read_text())
    if sig != signal.SIGKILL:  # a signal it can catch: motors stopped, the end logged
        assert process.returncode == {signal.SIGINT: 130, signal.SIGTERM: 143}[sig]
        assert records[-1]["event"] == "mission_end" and records[-1]["reason"] == "interrupted"
        last_command = [r for r in records if r["event"] == "command"][-1]
        assert (last_command["throttle_us"], last_command["steering_us"]) == (1500, 1500)
        summary = json.loads((out / "summary.json").read_text())
        assert summary["reason"] == "interrupted" and summary["reached"] >= 2
        assert len((out / "summary.csv").read_text().splitlines()) == 1 + len(summary["waypoints"])


def _default_sigint() -> None:
    """Ctrl-C's default in the child even when this test runs in a background job (which ignores SIGINT)."""
    signal.signal(signal.SIGINT, signal.default_int_handler)


def _wait_for(condition, process: subprocess.Popen[bytes], timeout_s: float = 60.0) -> None:
    import threading

    finished = threading.Event()
    deadline_ticks = int(timeout_s / 0.05)
    for _ in range(deadline_ticks):
        if condition():
            return
        if process.poll() is not None:
            raise AssertionError(f"run ended early: {process.stderr.read() if process.stderr else ''}")
        finished.wait(0.05)
    raise AssertionError("condition not met in time")


def test_a_fault_mid_mission_exits_4_with_one_line_and_a_summary(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    from bt_nav.cli import main as cli
    from bt_nav.runner import ControlLoop

    publish = ControlLoop._publish

    def faulty_publish(self: ControlLoop, snapshot, mission) -> None:  # type: ignore[no-untyped-def]
        if snapshot.time_s > 5.0:
            raise ZeroDivisionError("sonar maths")
        publish(self, snapshot, mission)

    monkeypatch.setattr(ControlLoop, "_publish", faulty_publish)
    out = tmp_path / "run"
    monkeypatch.setattr(sys, "argv", ["bt-nav", "run", str(MISSION), "--no-live", "--out", str(out)])
    handler = signal.getsignal(signal.SIGTERM)
    try:
        with pytest.raises(SystemExit) as exited:
            cli.main()
    finally:
        signal.signal(signal.SIGTERM, handler)
    assert exited.value.code == 4
    stderr = capsys.readouterr().err
    assert "sonar maths" in stderr and "Traceback" not in stderr and len(stderr.splitlines()) == 1
    summary = json.loads((out / "summary.json").read_text())
    assert summary["reason"] == "fault" and "ZeroDivisionError: sonar maths" in summary["error"]


def test_foxglove_option_serves_the_run_and_still_writes_the_run_folder(tmp_path: Path) -> None:
    out = tmp_path / "run"
    args = [
        *BT_NAV,
        "run",
        str(MISSION),
        "--seed",
        "2",
        "--out",
        str(out),
        "--foxglove",
        "--foxglove-port",
        "0",
    ]
    done = subprocess.run(args, capture_output=True, text=True, cwd=ROOT, timeout=120)
    assert done.returncode == 0, done.stderr
    assert re.search(r"Foxglove: open ws://127\.0\.0\.1:\d+", done.stdout)
    for name in ("run.json", "tree.yaml", "run.mcap"):
        assert (out / name).stat().st_size > 0
