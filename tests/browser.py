"""Headless Chromium driven over its DevTools protocol (CDP), with the pinned ``websockets``.

A one-shot ``chromium --headless --screenshot`` exits about 1.5 s after the load, with
0 or 1 frames of a live page; a browser kept running and asked through
``--remote-debugging-port`` sees the page as a user does. Started as the env notes say
(root: ``--no-sandbox``; the closed network: no background connections; a fresh profile).
``tools/browser.sh`` (run by ``make install``) installs it; a missing browser is an
error here, never a skip.
"""

from __future__ import annotations

import base64
import contextlib
import itertools
import json
import shutil
import subprocess
import tempfile
import time
import urllib.request
from pathlib import Path
from typing import Any

from websockets.sync.client import ClientConnection, connect

BROWSER = "/usr/bin/chromium"
FLAGS = (
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-quic",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--remote-debugging-port=0",  # any free port: Chromium writes it to DevToolsActivePort
)
#: Chromium's start-up on a loaded 2-core machine, and one CDP reply.
START_TIMEOUT_S = 30.0
REPLY_TIMEOUT_S = 15.0
POLL_S = 0.05
POLL_MS = 50
STOP_TIMEOUT_S = 10.0


class Browser:
    """``with Browser() as b: b.open(url); b.evaluate("1 + 1")``."""

    def __init__(self) -> None:
        if shutil.which(BROWSER) is None:
            raise RuntimeError(
                f"{BROWSER} is missing: run `make install` (tools/browser.sh installs it with "
                "apt as root) or `apt-get install chromium`"
            )
        self._profile = Path(tempfile.mkdtemp(prefix="vel_gripper_chromium_"))
        self._proc: subprocess.Popen[bytes] | None = None
        self._cdp: ClientConnection | None = None
        self._ids = itertools.count(1)
        self._stack = contextlib.ExitStack()

    def __enter__(self) -> Browser:
        self._proc = subprocess.Popen(
            [BROWSER, *FLAGS, f"--user-data-dir={self._profile}", "about:blank"],
            stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL,
        )
        port = self._devtools_port()
        targets = self._json(f"http://127.0.0.1:{port}/json/list")
        page = next(t for t in targets if t.get("type") == "page")
        url = page["webSocketDebuggerUrl"]
        self._cdp = self._stack.enter_context(
            connect(url, max_size=None, open_timeout=REPLY_TIMEOUT_S)
        )
        return self

    def __exit__(self, *exc: object) -> None:
        self._stack.close()
        if self._proc is not None:
            self._proc.terminate()
            try:
                self._proc.wait(STOP_TIMEOUT_S)
            except subprocess.TimeoutExpired:
                self._proc.kill()
                self._proc.wait(STOP_TIMEOUT_S)
        shutil.rmtree(self._profile, ignore_errors=True)

    def _devtools_port(self) -> int:
        active = self._profile / "DevToolsActivePort"
        deadline = time.monotonic() + START_TIMEOUT_S
        while time.monotonic() < deadline:
            assert self._proc is not None
            if self._proc.poll() is not None:
                raise RuntimeError(f"{BROWSER} exited with {self._proc.returncode} at start-up")
            if active.is_file() and active.read_text().strip():
                return int(active.read_text().split()[0])
            time.sleep(POLL_S)
        raise RuntimeError(f"{BROWSER} wrote no DevToolsActivePort within {START_TIMEOUT_S} s")

    @staticmethod
    def _json(url: str) -> Any:
        with urllib.request.urlopen(url, timeout=REPLY_TIMEOUT_S) as reply:
            return json.loads(reply.read())

    def command(
        self, method: str, reply_timeout_s: float = REPLY_TIMEOUT_S, **params: Any
    ) -> dict[str, Any]:
        """One CDP command and its result (events meanwhile are dropped)."""
        assert self._cdp is not None
        call_id = next(self._ids)
        self._cdp.send(json.dumps({"id": call_id, "method": method, "params": params}))
        deadline = time.monotonic() + reply_timeout_s
        while (remaining := deadline - time.monotonic()) > 0:
            msg = json.loads(self._cdp.recv(timeout=remaining))
            if msg.get("id") == call_id:
                if "error" in msg:
                    raise RuntimeError(f"{method}: {msg['error']}")
                result: dict[str, Any] = msg.get("result", {})
                return result
        raise RuntimeError(f"no reply to {method} within {reply_timeout_s} s")

    def open(self, url: str) -> None:
        self.command("Page.navigate", url=url)

    def evaluate(self, expression: str) -> Any:
        """The value of a JavaScript expression in the page (JSON-able values)."""
        result = self.command("Runtime.evaluate", expression=expression, returnByValue=True)
        if "exceptionDetails" in result:
            raise RuntimeError(f"{expression}: {result['exceptionDetails']}")
        return result["result"].get("value")

    def wait(self, expression: str, timeout_s: float, what: str) -> Any:
        """Poll ``expression`` inside the page (every POLL_MS) until it is truthy, and
        return its value; AssertionError naming ``what`` after ``timeout_s``. One CDP
        round trip, not one per poll: each costs the loaded browser a task."""
        script = f"""new Promise((done) => {{
            const t0 = performance.now();
            (function poll() {{
                let v = null;
                try {{ v = ({expression}); }} catch (err) {{ v = null; }}
                if (v) done(v);
                else if (performance.now() - t0 > {timeout_s * 1000.0}) done(null);
                else setTimeout(poll, {POLL_MS});
            }})();
        }})"""
        result = self.command(
            "Runtime.evaluate",
            reply_timeout_s=timeout_s + REPLY_TIMEOUT_S,
            expression=script,
            awaitPromise=True,
            returnByValue=True,
        )
        value = result["result"].get("value")
        if not value:
            raise AssertionError(f"timed out after {timeout_s} s waiting for {what}")
        return value

    def screenshot(self, path: Path) -> None:
        data = self.command("Page.captureScreenshot", format="png")["data"]
        path.write_bytes(base64.b64decode(data))
