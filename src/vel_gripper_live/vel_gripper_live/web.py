"""The page's HTTP server: the package's own ``web/`` files and ``config.json``, nothing else.

A stdlib ``ThreadingHTTPServer`` on a thread of its own: each request on its own thread,
so a client that sends garbage (a 400) or never finishes its request (the read timeout)
holds up only itself. The page needs nothing from the network but this server and the
Foxglove WebSocket, which its Content-Security-Policy says.
"""

from __future__ import annotations

import json
import threading
from http import HTTPStatus
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer
from importlib import resources
from typing import Any, ClassVar

#: The files the page is made of (package data under vel_gripper_live/web) and their types.
PAGE_FILES = {
    "/": ("index.html", "text/html; charset=utf-8"),
    "/index.html": ("index.html", "text/html; charset=utf-8"),
    "/live.js": ("live.js", "text/javascript; charset=utf-8"),
    "/live.css": ("live.css", "text/css; charset=utf-8"),
}
#: A request not complete within this (s) is dropped: a stalled client keeps no thread.
REQUEST_TIMEOUT_S = 5.0
#: How long stop() waits for the serving thread (s).
STOP_TIMEOUT_S = 5.0


def page_file(name: str) -> bytes:
    """One of the page's files, from the installed package."""
    return resources.files("vel_gripper_live").joinpath("web", name).read_bytes()


class _Handler(BaseHTTPRequestHandler):
    # Set per server by PageServer (a class per server: the handler has no other state).
    config: ClassVar[bytes] = b"{}"
    timeout = REQUEST_TIMEOUT_S
    server_version = "vel_gripper_live"

    def do_GET(self) -> None:
        path = self.path.split("?", 1)[0]
        if path == "/config.json":
            self._send(self.config, "application/json")
        elif path in PAGE_FILES:
            name, kind = PAGE_FILES[path]
            self._send(page_file(name), kind)
        else:
            self.send_error(HTTPStatus.NOT_FOUND, f"no {path!r} here: the page is at /")

    def _send(self, body: bytes, kind: str) -> None:
        self.send_response(HTTPStatus.OK)
        self.send_header("Content-Type", kind)
        self.send_header("Content-Length", str(len(body)))
        self.send_header("Cache-Control", "no-store")
        self.send_header(
            "Content-Security-Policy",
            "default-src 'self'; connect-src 'self' ws://localhost:* ws://127.0.0.1:* ws:",
        )
        self.end_headers()
        self.wfile.write(body)

    def log_message(self, format: str, *args: Any) -> None:
        pass  # a request line per frame fetch would drown the node's log


class PageServer:
    """Serves the page on ``host:port`` (0: any free port; :attr:`port` says which) and
    tells it where the Foxglove WebSocket is (``config.json``)."""

    def __init__(self, host: str, port: int, ws_port: int, scene_topic: str) -> None:
        config = json.dumps({"ws_port": ws_port, "scene_topic": scene_topic}).encode()
        handler = type("Handler", (_Handler,), {"config": config})
        self._server = ThreadingHTTPServer((host, port), handler)
        self._server.daemon_threads = True
        self._thread = threading.Thread(
            target=self._server.serve_forever, name="live_page", daemon=True
        )
        self._thread.start()

    @property
    def port(self) -> int:
        return int(self._server.server_address[1])

    def stop(self) -> None:
        self._server.shutdown()
        self._server.server_close()
        self._thread.join(STOP_TIMEOUT_S)
