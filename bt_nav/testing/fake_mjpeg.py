"""A phone camera app for tests: MJPEG over HTTP, as IP Webcam, DroidCam and mjpg-streamer serve it.

`GET /video` answers `multipart/x-mixed-replace; boundary=...`; each part is one JPEG with its own
`Content-Type: image/jpeg` and `Content-Length` headers. A client gets the latest frame on connecting
(a live camera always has one) and then each frame pushed; a slow client skips frames rather than
queueing them, so memory stays bounded. The server listens on loopback only, in daemon threads.
"""

from __future__ import annotations

import contextlib
import http.server
import select
import socket
import socketserver
import threading

import cv2
import numpy as np
import numpy.typing as npt

from bt_nav.errors import ConfigError

BOUNDARY = "boundarydonotcross"
"""The part separator (mjpg-streamer's)."""
VIDEO_PATH = "/video"
"""Where the stream is served (IP Webcam's path)."""
_POLL_S = 0.05
"""How often the listening thread checks for `stop()`, and an idle stream for a hung-up client (wall s)."""
_SEND_TIMEOUT_S = 2.0
"""A client that takes no data for this long is hung up on."""


class FakeMjpegServer:
    """An MJPEG-over-HTTP camera on 127.0.0.1, fed frames by `push`; serving from construction.

    FFMPEG opens a stream only once it has read a couple of kilobytes, so push frames the size of a
    camera's (textured, or a few hundred pixels a side), not tiny flat ones.

    Args:
        port: TCP port (0 picks a free one).
        max_clients: Streams served at once; more are answered 503.
        quality: JPEG quality of pushed frames (0-100).

    Attributes:
        connections: Streams served so far.
    """

    def __init__(self, port: int = 0, max_clients: int = 4, quality: int = 95) -> None:
        if not 0 <= quality <= 100:
            raise ConfigError(f"Expected `quality` in 0..100, actually: {quality}")
        self._quality = quality
        self._max_clients = max_clients
        self._changed = threading.Condition()
        self._jpeg = b""
        self._sequence = 0
        self._generation = 0
        self._streams: set[socket.socket] = set()
        self._stopped = False
        self.connections = 0
        self._http = _Server(("127.0.0.1", port), _handler_for(self))
        self._thread = threading.Thread(
            target=self._http.serve_forever, args=(_POLL_S,), name="fake-mjpeg", daemon=True
        )
        self._thread.start()

    @property
    def port(self) -> int:
        """The TCP port it listens on."""
        return int(self._http.server_address[1])

    @property
    def url(self) -> str:
        """The stream's URL, as a phone app shows it."""
        return f"http://127.0.0.1:{self.port}{VIDEO_PATH}"

    @property
    def clients(self) -> int:
        """Streams open now."""
        with self._changed:
            return len(self._streams)

    def push(self, image_rgb: npt.NDArray[np.uint8]) -> None:
        """Encode an RGB frame (H x W x 3 uint8) as JPEG and send it to every client next."""
        bgr = cv2.cvtColor(np.ascontiguousarray(image_rgb), cv2.COLOR_RGB2BGR)
        ok, encoded = cv2.imencode(".jpg", bgr, [cv2.IMWRITE_JPEG_QUALITY, self._quality])
        if not ok:
            raise ConfigError(f"Cannot encode a frame of shape {image_rgb.shape} as JPEG")
        with self._changed:
            self._jpeg = encoded.tobytes()
            self._sequence += 1
            self._changed.notify_all()

    def drop_connections(self) -> None:
        """Hang up every open stream at once (an app closed, or Wi-Fi lost); later ones are served."""
        with self._changed:
            self._generation += 1
            self._changed.notify_all()
            streams = list(self._streams)
        for sock in streams:
            with contextlib.suppress(OSError):
                sock.shutdown(socket.SHUT_RDWR)

    def stop(self) -> None:
        """Hang up every stream and stop listening (idempotent)."""
        with self._changed:
            if self._stopped:
                return
            self._stopped = True
        self._http.shutdown()
        self.drop_connections()
        self._http.server_close()
        self._thread.join(timeout=1.0)

    def _stream(self, handler: http.server.BaseHTTPRequestHandler) -> None:
        """Serve one client: the latest frame, then each new one, until a drop, a stop or a hang-up."""
        with self._changed:
            full = self._stopped or len(self._streams) >= self._max_clients
            if not full:
                self._streams.add(handler.connection)
                self.connections += 1
            generation, sent = self._generation, 0 if self._jpeg else self._sequence
        if full:
            handler.send_error(503, "too many streams")
            return
        try:
            handler.send_response(200)
            handler.send_header("Content-Type", f"multipart/x-mixed-replace; boundary={BOUNDARY}")
            handler.send_header("Cache-Control", "no-cache, private")
            handler.send_header("Connection", "close")
            handler.end_headers()
            while (part := self._next_part(generation, sent)) is not None:
                jpeg, sent = part
                if not jpeg:
                    if _hung_up(handler.connection):
                        return
                    continue
                head = f"--{BOUNDARY}\r\nContent-Type: image/jpeg\r\nContent-Length: {len(jpeg)}\r\n\r\n"
                handler.wfile.write(head.encode("ascii") + jpeg + b"\r\n")
                handler.wfile.flush()
        except OSError:
            return  # the client hung up or stopped reading
        finally:
            with self._changed:
                self._streams.discard(handler.connection)

    def _next_part(self, generation: int, sent: int) -> tuple[bytes, int] | None:
        """A frame newer than `sent` and its number (no bytes after `_POLL_S` idle); None once dropped."""
        with self._changed:
            self._changed.wait_for(
                lambda: self._stopped or self._generation != generation or self._sequence != sent, _POLL_S
            )
            if self._stopped or self._generation != generation:
                return None
            return (self._jpeg, self._sequence) if self._sequence != sent else (b"", sent)


def _hung_up(sock: socket.socket) -> bool:
    """Whether the client closed its end (its socket reads as ended), without blocking."""
    if not select.select([sock], [], [], 0)[0]:
        return False
    try:
        return sock.recv(1, socket.MSG_PEEK) == b""
    except OSError:
        return True


class _Server(socketserver.ThreadingMixIn, http.server.HTTPServer):
    """A threading HTTP server whose connection threads never keep the process alive."""

    daemon_threads = True
    allow_reuse_address = True


def _handler_for(server: FakeMjpegServer) -> type[http.server.BaseHTTPRequestHandler]:
    """A request handler class that streams `server`'s frames at `VIDEO_PATH`."""

    class Handler(http.server.BaseHTTPRequestHandler):
        timeout = _SEND_TIMEOUT_S

        def do_GET(self) -> None:
            if self.path.split("?", 1)[0] != VIDEO_PATH:
                self.send_error(404, f"the stream is at {VIDEO_PATH}")
                return
            server._stream(self)

        def log_message(self, format: str, *args: object) -> None:
            return  # tests read the camera's log, not the server's

    return Handler
