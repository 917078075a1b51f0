"""Review D19: a 5 kHz ``pressure_setpoint`` flood stalled the driver's pressure timer
(header-stamp gaps up to 361 ms), because every message became a hardware-worker command.

The property tested here is structural (the timing figures are ``benchmarks/flood.py``'s):
however many setpoints arrive while the worker is busy, at most one worker command is
queued for them, and when it runs it applies the newest valid one.
"""

from __future__ import annotations

import math
import threading

import pytest
from driver_helpers import Harness
from harness import WAIT_S
from std_msgs.msg import Float64

from vel_gripper_driver.state import Result, SetpointSource

pytestmark = pytest.mark.node

FLOOD = 400
#: Every other message is invalid (NaN, negative, over the cap), as in the review's floods.
INVALID = (math.nan, -5.0, 1e9, math.inf)


@pytest.fixture
def h():
    harness = Harness(setpoint_timeout_s=0.0)  # no watchdog: the worker is held on purpose
    yield harness
    harness.close()


def test_a_setpoint_flood_while_the_worker_is_busy_queues_one_command(h):
    worker = h.node._worker  # the worker itself: its queue is what the flood filled
    stream = h.node._stream
    assert worker is not None and stream is not None
    release = threading.Event()
    worker.submit(lambda _c: Result(release.wait(WAIT_S), "held"))  # busy, e.g. a slow device
    values = [20.0 + 0.01 * i for i in range(FLOOD)]
    try:
        for i, value in enumerate(values):
            h.setpoint_pub.publish(Float64(data=INVALID[i % len(INVALID)]))
            h.setpoint_pub.publish(Float64(data=value))
        h.wait_for(lambda: stream.latest_valid == values[-1], "the last setpoint in the node")
        print(
            f"D19: {2 * FLOOD} published, {stream.offered} taken by the node, "
            f"{stream.submitted} worker command(s), worker queue {worker.queued()}"
        )
        assert stream.submitted == 1
        assert worker.queued() <= 2  # the held command's wake-up and the stream's one
    finally:
        release.set()
    h.wait_for(lambda: h.snapshot.setpoint_kpa == values[-1], "the newest valid setpoint")
    assert h.snapshot.setpoint_source is SetpointSource.STREAM
    # Once the worker is free again, each new value gets its own run (nothing is lost).
    h.setpoint_pub.publish(Float64(data=33.0))
    h.wait_for(lambda: h.snapshot.setpoint_kpa == 33.0, "the next setpoint")
    assert not stream.queued


def test_the_setpoint_subscription_keeps_only_the_newest_message(h):
    # Under a flood the DDS reader keeps one sample, not a backlog for the executor.
    (sub,) = [s for s in h.node.subscriptions if s.topic_name.endswith("/pressure_setpoint")]
    assert sub.qos_profile.depth == 1
    assert sub.qos_profile.reliability.name == "RELIABLE"  # a reliable publisher matches
