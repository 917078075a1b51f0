"""The WebSocket the clients reach: a guard in front of foxglove-sdk's server.

foxglove-sdk 0.30.3 answers a client's invalid message with an error status and keeps the
client (it has no call to disconnect one), and accepts only the subprotocol name
``foxglove.sdk.v1``. The guard relays each client to the SDK's server (which listens on
loopback only) over a connection of its own, and

- closes a client that sends anything but a well-formed ``subscribe`` or ``unsubscribe``
  (the server offers no other capability) with code 1008 and the reason; its upstream
  connection goes with it, the other clients never notice;
- accepts both subprotocol names, ``foxglove.sdk.v1`` and the spec's
  ``foxglove.websocket.v1`` (older Foxglove and Lichtblick offer only that one);
- keeps each client's backlog its own: a slow client stalls only its own relay, and the
  SDK drops that connection's oldest frames.

Runs an asyncio loop on a thread of its own (the node's executor never waits on it).
"""

from __future__ import annotations

import asyncio
import json
import threading
from typing import Any

from websockets.asyncio.client import connect
from websockets.asyncio.server import Server, ServerConnection, serve
from websockets.exceptions import ConnectionClosed
from websockets.typing import Subprotocol

#: The subprotocols clients may ask for, and the one the SDK's server speaks.
CLIENT_SUBPROTOCOLS = (Subprotocol("foxglove.sdk.v1"), Subprotocol("foxglove.websocket.v1"))
UPSTREAM_SUBPROTOCOL = Subprotocol("foxglove.sdk.v1")
#: The largest message a client may send (bytes): a subscribe of many channels fits.
MAX_CLIENT_MESSAGE_BYTES = 64 * 1024
MAX_SUBSCRIPTIONS = 256
#: WebSocket close code for a message the server does not accept (RFC 6455 7.4.1).
POLICY_VIOLATION = 1008
#: A close reason must fit a control frame (125 bytes, the code included).
MAX_REASON_CHARS = 120
START_TIMEOUT_S = 10.0
STOP_TIMEOUT_S = 5.0


def refusal(message: str | bytes) -> str | None:
    """Why a client's ``message`` is refused, or None: only ``subscribe`` with a list of
    ``{"id": int, "channelId": int}`` and ``unsubscribe`` with a list of ids are accepted."""
    if isinstance(message, bytes):
        return "binary messages are not accepted (the server offers no clientPublish)"
    try:
        doc = json.loads(message)
    except ValueError:
        return f"not JSON: {message[:40]!r}"
    if not isinstance(doc, dict):
        return "not a JSON object"
    op = doc.get("op")
    if op == "subscribe":
        subs = doc.get("subscriptions")
        if not isinstance(subs, list) or not 0 < len(subs) <= MAX_SUBSCRIPTIONS:
            return f"subscribe: 'subscriptions' must be a list of 1..{MAX_SUBSCRIPTIONS}"
        for sub in subs:
            if not (isinstance(sub, dict) and _ints(sub.get("id"), sub.get("channelId"))):
                return f"subscribe: {str(sub)[:40]} is not {{id: int, channelId: int}}"
        return None
    if op == "unsubscribe":
        ids = doc.get("subscriptionIds")
        if not isinstance(ids, list) or not _ints(*ids) or len(ids) > MAX_SUBSCRIPTIONS:
            return "unsubscribe: 'subscriptionIds' must be a list of ints"
        return None
    return f"op {str(op)[:40]!r} is not one of subscribe, unsubscribe"


def _ints(*values: Any) -> bool:
    return all(isinstance(v, int) and not isinstance(v, bool) and v >= 0 for v in values)


class Guard:
    """Serves ``host:port`` (0: any free port; :attr:`port` says which) and relays each
    client to the SDK's server on ``127.0.0.1:upstream_port``."""

    def __init__(self, host: str, port: int, upstream_port: int) -> None:
        self._upstream = f"ws://127.0.0.1:{upstream_port}/"
        self._loop = asyncio.new_event_loop()
        self._server: Server | None = None
        self._ready = threading.Event()
        self._error: BaseException | None = None
        self._stopping: asyncio.Event | None = None
        self._port = 0
        self.closed_for_garbage = 0
        self._thread = threading.Thread(
            target=self._run, args=(host, port), name="live_guard", daemon=True
        )
        self._thread.start()
        if not self._ready.wait(START_TIMEOUT_S):
            raise OSError(f"the WebSocket guard did not start within {START_TIMEOUT_S} s")
        if self._error is not None:
            raise OSError(str(self._error)) from self._error

    def _run(self, host: str, port: int) -> None:
        try:
            self._loop.run_until_complete(self._serve(host, port))
        except OSError as exc:  # the port is in use, the host unknown
            self._error = exc
        finally:
            self._ready.set()
            self._loop.close()

    async def _serve(self, host: str, port: int) -> None:
        self._stopping = asyncio.Event()
        async with serve(
            self._client,
            host,
            port,
            subprotocols=list(CLIENT_SUBPROTOCOLS),
            max_size=MAX_CLIENT_MESSAGE_BYTES,
        ) as server:
            self._server = server
            self._port = int(next(iter(server.sockets)).getsockname()[1])
            self._ready.set()
            await self._stopping.wait()

    @property
    def port(self) -> int:
        return self._port

    async def _client(self, ws: ServerConnection) -> None:
        try:
            async with connect(
                self._upstream, subprotocols=[UPSTREAM_SUBPROTOCOL], max_size=None
            ) as up:
                down = asyncio.create_task(self._down(up, ws))
                try:
                    await self._up(ws, up)
                finally:
                    down.cancel()
        except (ConnectionClosed, OSError):
            pass  # either side went away: the other goes with it

    async def _up(self, ws: ServerConnection, up: Any) -> None:
        async for message in ws:
            reason = refusal(message)
            if reason is not None:
                self.closed_for_garbage += 1
                await ws.close(POLICY_VIOLATION, reason[:MAX_REASON_CHARS])
                return
            await up.send(message)

    @staticmethod
    async def _down(up: Any, ws: ServerConnection) -> None:
        async for message in up:
            await ws.send(message)
        await ws.close()

    def stop(self) -> None:
        if self._thread.is_alive() and self._stopping is not None:
            self._loop.call_soon_threadsafe(self._stopping.set)
        self._thread.join(STOP_TIMEOUT_S)
