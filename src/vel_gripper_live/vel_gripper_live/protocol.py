"""A small Foxglove WebSocket client (the app's protocol), for the tests and the benchmark.

The protocol (foxglove/ws-protocol ``docs/spec.md``): JSON text messages with an ``op``
(the server's ``serverInfo`` and ``advertise``, the client's ``subscribe``), and binary
Message Data frames: opcode 1 (u8), the subscription id (u32 LE), the log time (u64 LE, ns),
then the payload from byte 13. Its subprotocol is named ``foxglove.websocket.v1`` there;
foxglove-sdk 0.30.3 accepts only the new name ``foxglove.sdk.v1`` for the same protocol
(``foxglove.websocket.v1`` gets HTTP 400, measured), which the Foxglove app offers.
"""

from __future__ import annotations

import asyncio
import json
import struct
import time
from dataclasses import dataclass
from typing import Any

from websockets.asyncio.client import ClientConnection, connect

#: foxglove-sdk's subprotocol name (the one its servers accept), and the spec's older one.
SUBPROTOCOLS = ("foxglove.sdk.v1", "foxglove.websocket.v1")
MESSAGE_DATA = 1
#: opcode, subscription id, log time: the Message Data header (13 bytes).
HEADER = struct.Struct("<BIQ")
#: Longest wait for the server's advertise of a channel (s).
ADVERTISE_TIMEOUT_S = 10.0


class ProtocolError(RuntimeError):
    """The server said something the protocol does not allow, or not in time."""


@dataclass(frozen=True)
class Message:
    """One Message Data frame: its subscription, log time (ns), payload and arrival
    (``time.time_ns()`` when it was read)."""

    subscription_id: int
    log_time_ns: int
    payload: bytes
    received_ns: int

    def json(self) -> Any:
        return json.loads(self.payload)


def parse_message(data: bytes, received_ns: int) -> Message:
    """A binary frame as a :class:`Message`; ProtocolError for any other opcode or a short one."""
    if len(data) < HEADER.size or data[0] != MESSAGE_DATA:
        raise ProtocolError(f"not a Message Data frame: {data[:16]!r} ({len(data)} bytes)")
    _op, sub, log_time = HEADER.unpack_from(data)
    return Message(sub, log_time, bytes(data[HEADER.size :]), received_ns)


class FoxgloveClient:
    """A connection that subscribes to topics by name: ``async with FoxgloveClient(url)``."""

    def __init__(self, url: str, subprotocol: str = SUBPROTOCOLS[0]) -> None:
        self.url, self.subprotocol = url, subprotocol
        self.server_info: dict[str, Any] = {}
        self.channels: dict[str, dict[str, Any]] = {}  # topic -> advertised channel
        self._ws: ClientConnection | None = None
        self._next_id = 1

    async def __aenter__(self) -> FoxgloveClient:
        self._ws = await connect(self.url, subprotocols=[self.subprotocol], max_size=None)  # type: ignore[list-item]
        return self

    async def __aexit__(self, *exc: object) -> None:
        if self._ws is not None:
            await self._ws.close()

    @property
    def ws(self) -> ClientConnection:
        assert self._ws is not None, "not connected"
        return self._ws

    def _on_text(self, text: str) -> None:
        msg = json.loads(text)
        if msg.get("op") == "serverInfo":
            self.server_info = msg
        elif msg.get("op") == "advertise":
            for channel in msg["channels"]:
                self.channels[channel["topic"]] = channel

    async def subscribe(self, topic: str, timeout_s: float = ADVERTISE_TIMEOUT_S) -> int:
        """Wait for ``topic``'s advertise and subscribe to it; the subscription id."""
        deadline = time.monotonic() + timeout_s
        while topic not in self.channels:
            remaining = deadline - time.monotonic()
            if remaining <= 0:
                raise ProtocolError(
                    f"no advertise of {topic!r} within {timeout_s} s; got {sorted(self.channels)}"
                )
            data = await asyncio.wait_for(self.ws.recv(), remaining)
            if isinstance(data, str):
                self._on_text(data)
        sub_id, self._next_id = self._next_id, self._next_id + 1
        channel_id = self.channels[topic]["id"]
        request = {"op": "subscribe", "subscriptions": [{"id": sub_id, "channelId": channel_id}]}
        await self.ws.send(json.dumps(request))
        return sub_id

    async def next_message(self, timeout_s: float) -> Message:
        """The next Message Data frame (text messages meanwhile are taken in)."""
        deadline = time.monotonic() + timeout_s
        while (remaining := deadline - time.monotonic()) > 0:
            data = await asyncio.wait_for(self.ws.recv(), remaining)
            if isinstance(data, str):
                self._on_text(data)
            else:
                return parse_message(data, time.time_ns())
        raise ProtocolError(f"no message within {timeout_s} s")


async def _count(url: str, topic: str, seconds: float, stamp_key: str | None) -> dict[str, Any]:
    """One client's frames a second on ``topic`` over ``seconds``; with ``stamp_key``, each
    frame's age on arrival (ms): the wall clock then minus that field of its JSON (ns)."""
    async with FoxgloveClient(url) as c:
        await c.subscribe(topic)
        await c.next_message(ADVERTISE_TIMEOUT_S)
        count, t0, ages_ms = 0, time.monotonic(), []
        while time.monotonic() - t0 < seconds:
            msg = await c.next_message(ADVERTISE_TIMEOUT_S)
            count += 1
            if stamp_key is not None:
                ages_ms.append((msg.received_ns - int(msg.json()[stamp_key])) / 1e6)
        return {"frames_per_s": count / (time.monotonic() - t0), "age_ms": ages_ms}


async def count_frames(
    url: str, topic: str, clients: int, seconds: float, stamp_key: str | None = None
) -> list[dict[str, Any]]:
    """:func:`_count` for each of ``clients`` connections at once."""
    runs = (_count(url, topic, seconds, stamp_key if i == 0 else None) for i in range(clients))
    return list(await asyncio.gather(*runs))


def main(argv: list[str] | None = None) -> int:
    """``python -m vel_gripper_live.protocol URL TOPIC [--clients N] [--seconds S]``: print
    the frames a second of each client as JSON (a load of its own process, for tests)."""
    import argparse  # noqa: PLC0415 - the command line only

    parser = argparse.ArgumentParser(description=main.__doc__)
    parser.add_argument("url")
    parser.add_argument("topic")
    parser.add_argument("--clients", type=int, default=1)
    parser.add_argument("--seconds", type=float, default=3.0)
    parser.add_argument(
        "--age-of", default=None, metavar="KEY", help="first client: arrival - frame[KEY] (ns)"
    )
    a = parser.parse_args(argv)
    if a.clients < 1 or not a.seconds > 0:
        parser.error(f"--clients {a.clients} must be >= 1 and --seconds {a.seconds} > 0")
    runs = asyncio.run(count_frames(a.url, a.topic, a.clients, a.seconds, a.age_of))
    out = {"frames_per_s": [r["frames_per_s"] for r in runs], "age_ms": runs[0]["age_ms"]}
    print(json.dumps(out), flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
