"""A run as Foxglove-style JSON messages on topics, for `run.mcap` and the live Foxglove websocket.

`RunMessages` is a `LoopObserver` that turns each control step and event into messages and hands them
to its sinks (`bt_nav.logs.mcap.McapSink`, `bt_nav.logs.foxglove_live.FoxgloveSink`):

| topic | schema | when |
|---|---|---|
| `/gps` | `foxglove.LocationFix` | each fresh fix (covariance: accuracy² east and north, altitude unknown) |
| `/truth/fix`, `/truth/pose` | `foxglove.LocationFix`, `foxglove.PoseInFrame` | each step, simulator only |
| `/tree` | `bt_nav.TreeStatus` | each tick: every node's status and feedback after the tick |
| `/events` | `bt_nav.Event` | each event, as its events.jsonl line |
| `/camera` | `foxglove.CompressedImage` (JPEG) | each new camera frame, at most one per `camera_period_s` |
"""

from __future__ import annotations

import base64
import math
from collections.abc import Sequence
from typing import Any, Protocol

import cv2
import py_trees

from bt_nav.blackboard.events import Event
from bt_nav.blackboard.mission import Waypoint
from bt_nav.logs.jsonl import json_safe
from bt_nav.logs.records import TimeBase, file_record
from bt_nav.runner import StepRecord

_TIME = {"type": "object", "properties": {"sec": {"type": "integer"}, "nsec": {"type": "integer"}}}
_VECTOR = {"type": "object", "properties": {axis: {"type": "number"} for axis in "xyz"}}
_QUATERNION = {"type": "object", "properties": {axis: {"type": "number"} for axis in "xyzw"}}


def _schema(title: str, **properties: Any) -> dict[str, Any]:
    return {"title": title, "type": "object", "properties": {"timestamp": _TIME, **properties}}


LOCATION_FIX = _schema(
    "foxglove.LocationFix",
    frame_id={"type": "string"},
    latitude={"type": "number"},
    longitude={"type": "number"},
    altitude={"type": "number", "description": "unknown: see position_covariance[8]"},
    position_covariance={"type": "array", "items": {"type": "number"}, "minItems": 9, "maxItems": 9},
    position_covariance_type={
        "type": "integer",
        "description": "0 unknown, 1 approximated, 2 diagonal known",
    },
)
POSE_IN_FRAME = _schema(
    "foxglove.PoseInFrame",
    frame_id={"type": "string"},
    pose={"type": "object", "properties": {"position": _VECTOR, "orientation": _QUATERNION}},
)
COMPRESSED_IMAGE = _schema(
    "foxglove.CompressedImage",
    frame_id={"type": "string"},
    data={"type": "string", "contentEncoding": "base64"},
    format={"type": "string"},
)
TREE_STATUS = _schema(
    "bt_nav.TreeStatus",
    nodes={"type": "array", "items": {"type": "object", "properties": {
        "depth": {"type": "integer"}, "name": {"type": "string"}, "kind": {"type": "string"},
        "status": {"type": "string"}, "feedback": {"type": "string"}}}},
)  # fmt: skip
EVENT = {"title": "bt_nav.Event", "type": "object", "properties": {"t_s": {"type": "number"},
         "event": {"type": "string"}}, "additionalProperties": True}  # fmt: skip

TOPICS: dict[str, dict[str, Any]] = {
    "/gps": LOCATION_FIX,
    "/truth/fix": LOCATION_FIX,
    "/truth/pose": POSE_IN_FRAME,
    "/tree": TREE_STATUS,
    "/events": EVENT,
    "/camera": COMPRESSED_IMAGE,
}
"""Every topic a run publishes, with its JSON schema (the schema's `title` is its name)."""


class MessageSink(Protocol):
    """Where run messages go: an MCAP file, a Foxglove websocket."""

    def write(self, topic: str, log_time_ns: int, message: dict[str, Any]) -> None:
        """Write one JSON message on a topic of `TOPICS`."""
        ...

    def close(self) -> None:
        """Finish (write the file's index, stop the server)."""
        ...


DIAGONAL_KNOWN = 2
"""foxglove.LocationFix's `position_covariance_type` for per-axis variances on the diagonal."""
UNKNOWN_VARIANCE_M2 = 1.0e10
"""The variance (m², a 100 km 1-sigma) that marks a LocationFix axis as unknown: the altitude."""


def _stamp(log_time_ns: int) -> dict[str, int]:
    return {"sec": log_time_ns // 1_000_000_000, "nsec": log_time_ns % 1_000_000_000}


def location_fix(stamp: dict[str, int], frame: str, lat: float, lon: float, sigma_m: float) -> dict[str, Any]:
    """A foxglove.LocationFix with `sigma_m` (1-sigma horizontal error, 0 for truth) east and north.

    bt_nav knows no altitude, so it is written as 0 m with an unknown (huge) variance, not as exact.
    """
    variance = sigma_m**2
    return {"timestamp": stamp, "frame_id": frame, "latitude": lat, "longitude": lon, "altitude": 0.0,
            "position_covariance": [variance, 0.0, 0.0, 0.0, variance, 0.0, 0.0, 0.0, UNKNOWN_VARIANCE_M2],
            "position_covariance_type": DIAGONAL_KNOWN}  # fmt: skip


def pose_in_frame(stamp: dict[str, int], east_m: float, north_m: float, heading_deg: float) -> dict[str, Any]:
    """A foxglove.PoseInFrame in the world's east-north-up frame (heading: degrees clockwise from north)."""
    yaw = math.radians(90.0 - heading_deg)
    orientation = {"x": 0.0, "y": 0.0, "z": math.sin(yaw / 2.0), "w": math.cos(yaw / 2.0)}
    position = {"x": east_m, "y": north_m, "z": 0.0}
    return {"timestamp": stamp, "frame_id": "enu", "pose": {"position": position, "orientation": orientation}}


def tree_status(stamp: dict[str, int], root: py_trees.behaviour.Behaviour) -> dict[str, Any]:
    """A bt_nav.TreeStatus: each node's depth, name, class, status and feedback, parents first."""
    nodes: list[dict[str, Any]] = []
    pending: list[tuple[int, py_trees.behaviour.Behaviour]] = [(0, root)]
    while pending:
        depth, node = pending.pop()
        nodes.append({"depth": depth, "name": node.name, "kind": type(node).__name__,
                      "status": node.status.name, "feedback": node.feedback_message})  # fmt: skip
        pending.extend((depth + 1, child) for child in reversed(node.children))
    return {"timestamp": stamp, "nodes": nodes}


class RunMessages:
    """A `LoopObserver` that publishes a run's steps and events to message sinks (see the module table).

    Args:
        sinks: Where the messages go.
        route: The mission's waypoints (names in event messages).
        times: Absolute times of clock seconds (shared with the track files).
        camera_period_s: Clock seconds between published camera frames.
    """

    def __init__(
        self,
        sinks: Sequence[MessageSink],
        route: Sequence[Waypoint],
        times: TimeBase | None = None,
        camera_period_s: float = 1.0,
    ) -> None:
        self.sinks = tuple(sinks)
        self.route = tuple(route)
        self.times = times or TimeBase()
        self.camera_period_s = camera_period_s
        self._next_camera_s = -math.inf

    def _publish(self, topic: str, log_time_ns: int, message: dict[str, Any]) -> None:
        for sink in self.sinks:
            sink.write(topic, log_time_ns, message)

    def on_event(self, event: Event) -> None:
        """Publish the event as its events.jsonl record."""
        record = json_safe(file_record(event.as_dict(), self.route))
        self._publish("/events", self.times.ns(event.t_s), record)

    def on_step(self, step: StepRecord) -> None:
        """Publish the fix, true pose, tree status and camera frame of one step."""
        log_time = self.times.ns(step.t_s)
        stamp = _stamp(log_time)
        fix = step.snapshot.gps
        if fix is not None and fix.fresh:
            gps_stamp = _stamp(self.times.ns(fix.time_s))
            self._publish(
                "/gps", log_time, location_fix(gps_stamp, "gps", fix.lat_deg, fix.lon_deg, fix.accuracy_m)
            )
        truth = step.snapshot.truth
        if {"lat_deg", "lon_deg", "east_m", "north_m", "heading_deg"} <= truth.keys():
            self._publish(
                "/truth/fix", log_time, location_fix(stamp, "truth", truth["lat_deg"], truth["lon_deg"], 0.0)
            )
            pose = pose_in_frame(stamp, truth["east_m"], truth["north_m"], truth["heading_deg"])
            self._publish("/truth/pose", log_time, pose)
        self._publish("/tree", log_time, tree_status(stamp, step.tree.root))
        camera = step.snapshot.camera
        if camera is not None and camera.time_s >= self._next_camera_s:
            self._next_camera_s = camera.time_s + self.camera_period_s
            ok, jpeg = cv2.imencode(".jpg", cv2.cvtColor(camera.image_rgb, cv2.COLOR_RGB2BGR))
            if ok:
                data = base64.b64encode(jpeg.tobytes()).decode("ascii")
                stamp = _stamp(self.times.ns(camera.time_s))
                image = {"timestamp": stamp, "frame_id": "camera", "data": data, "format": "jpeg"}
                self._publish("/camera", log_time, image)

    def close(self) -> None:
        """Close every sink (each is closed even when another fails)."""
        errors: list[Exception] = []
        for sink in self.sinks:
            try:
                sink.close()
            except Exception as error:
                errors.append(error)
        if errors:
            raise errors[0]
