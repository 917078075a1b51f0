"""The live view against the running sim: the Foxglove protocol, the page in a real
browser, hostile and many clients, the CLI and its recording.

One launch (driver, sim with the 202 g block, the live node) for the whole file; the
browser is Debian's Chromium (tools/browser.sh, run by ``make install``), never skipped.
"""

from __future__ import annotations

import asyncio
import json
import os
import signal
import socket
import struct
import subprocess
import sys
import time
import urllib.error
import urllib.request
from dataclasses import replace
from pathlib import Path
from typing import Any

import pytest
from browser import Browser
from harness import LOADED_WATCHDOG, Proc
from websockets.asyncio.client import connect
from websockets.exceptions import ConnectionClosed

from vel_gripper_bringup.client import GripperClient
from vel_gripper_bringup.launcher import DEFAULT_CONFIG, Launch, LaunchConfig
from vel_gripper_live.protocol import FoxgloveClient, parse_message

pytestmark = [pytest.mark.integration, pytest.mark.timeout(180)]

NAMESPACE = "/live_it"
SCENE_TOPIC = f"{NAMESPACE}/live/scene"
#: The page must keep up with the sim's 100 Hz joint states at 30 frames a second or more.
MIN_FPS = 30.0
#: The browser's floor on this shared 2-core machine (see the browser test).
MIN_PAGE_FPS = 10.0
#: Ten clients at once may cost the sim's joint-state stream at most this fraction.
MAX_STREAM_SLOWDOWN = 0.15
WINDOW_S = 3.0
CLIENTS = 10
#: Measurements of the ten clients, at most, until the load holds still around one.
LOAD_ATTEMPTS = 3
#: The block is held at this pressure (contacts on both fingers), and the scene is compared
#: between 0 kPa and this.
GRASP_KPA = 90.0
#: A pressure change must move the drawn fingertips at least this much (m).
MIN_TIP_MOVE_M = 5e-3
#: The page's stale mark: the node's 1 s without joint states, plus a loaded machine.
STALE_WAIT_S = 8.0
HTTP_TIMEOUT_S = 5.0
#: The sim's markers reach the live node after its joint states (their own topic).
MARKERS_WAIT_S = 10.0


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


@pytest.fixture(scope="module")
def ports():
    return {"port": free_port(), "ws_port": free_port()}


@pytest.fixture(scope="module")
def launch(ports):
    overrides = [
        "sim.object=block_202g",
        "driver.mock.tau_s=0.05",  # the regulator's lag: pressure steps in tens of ms
        f"live.port={ports['port']}",
        f"live.ws_port={ports['ws_port']}",
        LOADED_WATCHDOG,
    ]
    config = LaunchConfig.load(DEFAULT_CONFIG, overrides)
    nodes = tuple(replace(n, enabled=n.name != "controller") for n in config.nodes)
    with Launch(replace(config, nodes=nodes, namespace=NAMESPACE)) as running:
        yield running


@pytest.fixture(scope="module")
def client(launch):
    with GripperClient(NAMESPACE) as c:
        c.wait_for(lambda s: s.joint_state_count > 0, 20.0, "joint_states")
        yield c


def ws_url(ports) -> str:
    return f"ws://127.0.0.1:{ports['ws_port']}/"


def http_get(ports, path: str) -> tuple[int, bytes]:
    url = f"http://127.0.0.1:{ports['port']}{path}"
    try:
        with urllib.request.urlopen(url, timeout=HTTP_TIMEOUT_S) as reply:
            return reply.status, reply.read()
    except urllib.error.HTTPError as exc:
        return exc.code, exc.read()


def test_the_page_is_served_from_the_package_and_garbage_gets_a_400(launch, ports):
    status, body = http_get(ports, "/")
    assert status == 200 and b'<script src="live.js">' in body
    status, js = http_get(ports, "/live.js")
    assert status == 200 and b"foxglove.sdk.v1" in js
    for text in (body, js):  # nothing fetched from elsewhere
        assert b"http://" not in text and b"https://" not in text
    status, config = http_get(ports, "/config.json")
    assert json.loads(config) == {"ws_port": ports["ws_port"], "scene_topic": SCENE_TOPIC}
    assert http_get(ports, "/../../etc/passwd")[0] == 404
    with socket.create_connection(("127.0.0.1", ports["port"]), HTTP_TIMEOUT_S) as s:
        s.sendall(b"\x00\xff garbage \r\n\r\n")
        assert b"Error code: 400" in s.recv(1024)  # an HTTP/0.9-style reply: no status line
    assert http_get(ports, "/")[0] == 200  # the next client is served as before


async def _protocol_round(url: str) -> tuple[dict, dict, bytes, int]:
    async with connect(url, subprotocols=["foxglove.sdk.v1"]) as ws:  # type: ignore[list-item]
        info = json.loads(await asyncio.wait_for(ws.recv(), 10.0))
        advertise = None
        while advertise is None:
            msg = json.loads(await asyncio.wait_for(ws.recv(), 10.0))
            if msg["op"] == "advertise":
                advertise = msg
        channel = next(c for c in advertise["channels"] if c["topic"] == SCENE_TOPIC)
        request = {"op": "subscribe", "subscriptions": [{"id": 7, "channelId": channel["id"]}]}
        await ws.send(json.dumps(request))
        # The first frame that has heard the markers (10 Hz, their own discovery): a frame
        # built from the joint states alone has no boxes yet (a CI run subscribed before).
        deadline = time.monotonic() + MARKERS_WAIT_S
        while time.monotonic() < deadline:
            data = await asyncio.wait_for(ws.recv(), 10.0)
            if isinstance(data, bytes) and "markers" in json.loads(data[13:])["age_s"]:
                return info, channel, data, time.time_ns()
        raise AssertionError(f"no scene frame had heard the markers within {MARKERS_WAIT_S} s")


def test_the_foxglove_protocol_advertise_subscribe_and_binary_message_frames(launch, ports):
    info, channel, data, received_ns = asyncio.run(_protocol_round(ws_url(ports)))
    assert info["op"] == "serverInfo" and NAMESPACE in info["name"]
    assert channel["encoding"] == "json"
    opcode, sub_id, log_time_ns = struct.unpack_from("<BIQ", data)
    assert (opcode, sub_id) == (1, 7)  # Message Data, our subscription id
    assert abs(received_ns - log_time_ns) < 5e9  # the log time is the wall clock's, ns
    frame = json.loads(data[13:])
    assert parse_message(data, received_ns).json() == frame
    assert len(frame["fingers"]) == 2 and frame["fingers"][0], frame
    assert frame["object"]["kind"] == "box"
    assert not frame["stale"]


def test_the_foxglove_apps_3d_panel_gets_a_scene_update(launch, ports):
    async def scene_3d() -> tuple[dict, Any]:
        async with FoxgloveClient(ws_url(ports)) as c:
            await c.subscribe(SCENE_TOPIC + "_3d")
            return c.channels[SCENE_TOPIC + "_3d"], await c.next_message(10.0)

    channel, message = asyncio.run(scene_3d())
    assert (channel["encoding"], channel["schemaName"]) == ("protobuf", "foxglove.SceneUpdate")
    assert len(message.payload) > 500  # twenty segments, the palm, the block


def test_the_specs_older_subprotocol_name_is_accepted_too(launch, ports):
    """foxglove-sdk 0.30.3 itself takes only ``foxglove.sdk.v1``; the guard in front of it
    takes the spec's ``foxglove.websocket.v1`` as well (older Foxglove and Lichtblick)."""

    async def old() -> dict:
        async with FoxgloveClient(ws_url(ports), "foxglove.websocket.v1") as c:
            await c.subscribe(SCENE_TOPIC)
            assert c.ws.subprotocol == "foxglove.websocket.v1"
            return (await c.next_message(10.0)).json()

    assert len(asyncio.run(old())["fingers"]) == 2


async def _garbage(url: str, junk: str | bytes) -> tuple[int, int | None, str]:
    async with FoxgloveClient(url) as good:
        await good.subscribe(SCENE_TOPIC)
        await good.next_message(10.0)
        async with connect(url, subprotocols=["foxglove.sdk.v1"]) as bad:  # type: ignore[list-item]
            await bad.send(junk)
            try:
                while True:  # serverInfo, advertise, maybe frames: then the close
                    await asyncio.wait_for(bad.recv(), 10.0)
            except ConnectionClosed:
                pass
            code = bad.close_code
            reason = bad.close_reason or ""
        frames = 0
        t0 = time.monotonic()
        while time.monotonic() - t0 < 1.0:
            await good.next_message(5.0)
            frames += 1
        return frames, code, reason


@pytest.mark.parametrize(
    ("junk", "why"),
    [
        ("{not json", "not JSON"),
        (b"\x07\x00garbage", "binary messages are not accepted"),
        (json.dumps({"op": "subscribe", "subscriptions": "all"}), "must be a list"),
        (json.dumps({"op": "getParameters", "parameterNames": []}), "is not one of"),
    ],
    ids=["text", "binary", "bad-subscribe", "unknown-op"],
)
def test_garbage_from_a_client_closes_that_client_only(launch, ports, junk, why):
    frames, code, reason = asyncio.run(_garbage(ws_url(ports), junk))
    assert code == 1008 and why in reason, (code, reason)
    assert frames >= MIN_FPS * 0.5, f"the other client got {frames} frames in 1 s after it"


def joint_rate_hz(client: GripperClient, window_s: float) -> float:
    start, t0 = client.state.joint_state_count, time.monotonic()
    time.sleep(window_s)  # counting what arrives in a window, not waiting for a state
    return (client.state.joint_state_count - start) / (time.monotonic() - t0)


def _ten_clients_once(client: GripperClient, ports: dict[str, int]) -> dict[str, Any]:
    """The sim's joint-state rate alone, with the ten clients, and after; their frame rates."""
    alone = joint_rate_hz(client, WINDOW_S)
    clients = subprocess.Popen(
        ["nice", "-n", "19", sys.executable, "-m", "vel_gripper_live.protocol", ws_url(ports),
         SCENE_TOPIC, "--clients", str(CLIENTS), "--seconds", str(WINDOW_S + 2.0)],
        stdout=subprocess.PIPE,
        text=True,
    )  # fmt: skip
    try:
        time.sleep(1.0)  # connected and subscribed (their count starts at the first frame)
        during = joint_rate_hz(client, WINDOW_S)
        out, _ = clients.communicate(timeout=WINDOW_S + 30.0)
    finally:
        if clients.poll() is None:
            clients.kill()
    assert clients.returncode == 0, out
    after = joint_rate_hz(client, WINDOW_S)
    rates = json.loads(out.splitlines()[-1])["frames_per_s"]
    assert len(rates) == CLIENTS
    return {"joint_hz": (alone, during, after), "frames_per_s": rates}


def test_ten_clients_do_not_slow_the_sims_stream_and_each_gets_30_frames_a_second(
    launch, ports, client
):
    """The clients run in a process of their own (in this one they would hold the GIL from
    the subscriber that counts the joint states), niced: on 2 shared cores their own
    decoding is CPU the sim would lose, which is the test's cost, not the live node's.

    The sim's rate alone and after bracket the one with the clients. When they differ by
    more than the slowdown allowed, the machine's load moved during the measurement (seen:
    59.5 alone, 100.2 after), which says nothing of the clients: it is measured again, at
    most ``LOAD_ATTEMPTS`` times, and the last measurement is judged whatever it is."""
    for _ in range(LOAD_ATTEMPTS):
        run = _ten_clients_once(client, ports)
        alone, during, after = run["joint_hz"]
        if abs(alone - after) <= MAX_STREAM_SLOWDOWN * max(alone, after):
            break
    joint_hz = [round(r, 1) for r in run["joint_hz"]]
    assert during >= (1.0 - MAX_STREAM_SLOWDOWN) * max(alone, after), joint_hz
    rates = run["frames_per_s"]
    assert min(rates) >= MIN_FPS, (
        f"frames/s per client: {[round(r, 1) for r in rates]}; joint states/s {joint_hz}"
    )


#: The drawn fingertips (palm frame, m), and how far they moved since ``TIPS`` was kept.
TIPS = "live.last.fingers.map((f) => f[f.length - 1].slice(0, 2))"
MOVED = (
    "Math.max(...live.last.fingers.map((f, i) => Math.hypot("
    "f[f.length - 1][0] - window.tips[i][0], f[f.length - 1][1] - window.tips[i][1])))"
)
PIXELS = "document.getElementById('scene').toDataURL()"
OBJECT_CONTACTS = "live.last.contacts.filter((c) => !c[4]).length"
STALE = "document.body.classList.contains('stale')"
BANNER = "getComputedStyle(document.getElementById('stale')).display"


def test_in_a_real_browser_the_page_draws_the_gripper_live(launch, ports, client, tmp_path):
    with Browser() as b:
        b.open(f"http://127.0.0.1:{ports['port']}/")
        # Past the start-up (a fresh profile, the first layout): 2 s of frames first.
        b.wait("window.live && live.framesDrawn > 100", 30.0, "frames")
        (in0, n0), t0 = b.evaluate("[live.framesIn, live.framesDrawn]"), time.monotonic()
        time.sleep(WINDOW_S)  # counting frames drawn in a window
        in1, n1 = b.evaluate("[live.framesIn, live.framesDrawn]")
        fps, fps_in = ((n1 - n0) / (time.monotonic() - t0), (in1 - in0) / (time.monotonic() - t0))
        # The page keeps up: it draws every frame that comes. How many come is the
        # browser's share of the CPU: 52-62 a second here at a load average of 15, 16 at
        # 23 (2 cores; measured). The node's 30 a second and more to each of ten clients is
        # the protocol test's (above), which holds at such loads.
        assert n1 - n0 >= in1 - in0 - 1, f"{fps:.1f} frames drawn a second, {fps_in:.1f} came"
        assert fps >= MIN_PAGE_FPS, f"{fps:.1f} frames drawn a second ({fps_in:.1f} came)"
        assert b.evaluate("live.error") is None
        # The pressure changes: the fingers move on the page, and so do the canvas's pixels.
        assert client.set_pressure_kpa(0.0).success
        b.wait("live.last.pressure_kpa < 2.0", 15.0, "vented")
        time.sleep(1.0)  # the fingers come to rest
        b.evaluate(f"window.tips = {TIPS}; window.pixels = {PIXELS}; 1")
        assert b.evaluate(OBJECT_CONTACTS) == 0
        assert client.set_pressure_kpa(GRASP_KPA).success
        moved = b.wait(f"{MOVED} > {MIN_TIP_MOVE_M} && {MOVED}", 15.0, "the tips to move")
        assert moved > MIN_TIP_MOVE_M
        assert b.evaluate(f"{PIXELS} !== window.pixels")
        # The block is grasped: contacts appear, with their arrows, and the page says so.
        b.wait(f"{OBJECT_CONTACTS} >= 2", 15.0, "contacts with the block")
        assert "on the object" in b.evaluate("document.getElementById('contacts').textContent")
        assert b.evaluate("live.last.pressure_kpa") > 0.5 * GRASP_KPA
        b.screenshot(tmp_path / "live.png")
        assert (tmp_path / "live.png").stat().st_size > 1000
        # The sim stops (SIGSTOP: frozen, no joint states): the page marks the data stale.
        sim = launch.processes["sim"].pid
        assert not b.evaluate(STALE)
        # The style sheet applies (the page's CSP refuses inline styles): the mark is hidden.
        assert b.evaluate(BANNER) == "none"
        os.kill(sim, signal.SIGSTOP)
        try:
            b.wait(STALE, STALE_WAIT_S, "the stale mark")
            assert b.evaluate(BANNER) == "block"
        finally:
            os.kill(sim, signal.SIGCONT)
        b.wait(f"!{STALE}", STALE_WAIT_S, "the stale mark to go")


def test_vel_gripper_live_serves_records_and_stops(launch, client, tmp_path: Path):
    from mcap.reader import make_reader  # noqa: PLC0415 - the test's own reader

    record = tmp_path / "live.mcap"
    proc = Proc(
        "-m", "vel_gripper_bringup.cli", "--namespace", NAMESPACE,
        "live", "--port", "0", "--ws-port", "0", "--record", str(record),
    )  # fmt: skip
    try:
        line = proc.wait_line("live view: http://127.0.0.1:")
        url = line.split("live view: ")[1].split()[0]
        with urllib.request.urlopen(url, timeout=HTTP_TIMEOUT_S) as reply:
            assert reply.status == 200
        time.sleep(3.0)  # frames to record
    finally:
        assert proc.finish(signal.SIGINT) == 0, proc.output
    with record.open("rb") as f:
        messages, topics = [], set()
        for _schema, channel, message in make_reader(f).iter_messages():
            topics.add(channel.topic)
            if channel.topic == SCENE_TOPIC:
                messages.append((channel.topic, json.loads(message.data)))
    assert len(messages) > 15, f"{len(messages)} frames recorded in 3 s"
    topic, frame = messages[-1]
    assert topic == SCENE_TOPIC and len(frame["fingers"]) == 2
    assert SCENE_TOPIC + "_3d" in topics  # the 3D scene too: Foxglove shows the file


def test_a_port_in_use_is_a_clear_error(launch, ports):
    proc = Proc(
        "-m", "vel_gripper_bringup.cli", "--namespace", NAMESPACE,
        "live", "--port", str(ports["port"]), "--ws-port", "0",
    )  # fmt: skip
    assert proc.finish() == 1
    assert f"cannot serve the page on 127.0.0.1:{ports['port']}" in proc.output
