"""The live terminal view of a mission: state snapshots, pure render functions, refresh loop, replay."""

from bt_nav.view import live, render, replay, state
from bt_nav.view.live import LiveView, ViewRecorder
from bt_nav.view.state import ViewSampler, ViewState

__all__ = ["LiveView", "ViewRecorder", "ViewSampler", "ViewState", "live", "render", "replay", "state"]
