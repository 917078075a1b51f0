"""Bags: ``vel-gripper record`` against the running nodes, read back with a reader that is
independent of the writer (``mcap`` + ``mcap_ros2``; the writer is ``rosbags``)."""

from __future__ import annotations

import math
import subprocess
import sys
import time
from collections import Counter, defaultdict
from dataclasses import replace

import pytest
import yaml
from cli_helpers import run_cli
from harness import wait_until
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory

from vel_gripper_bringup.client import GripperClient
from vel_gripper_bringup.launcher import DEFAULT_CONFIG, Launch, LaunchConfig
from vel_gripper_common import names

pytestmark = [pytest.mark.integration, pytest.mark.timeout(180)]

NS = "/vel_gripper_bag"
RECORD_S = 4.0
HOLD_KPA = 40.0
#: Longest the record process may take beyond its duration (start-up, closing the bag).
RECORD_SLACK_S = 60.0
TOPICS = {
    f"{NS}/{names.JOINT_STATES_TOPIC}": "sensor_msgs/msg/JointState",
    f"{NS}/{names.PRESSURE_TOPIC}": "sensor_msgs/msg/FluidPressure",
    f"{NS}/{names.STATUS_TOPIC}": "vel_gripper_interfaces/msg/GripperStatus",
    f"{NS}/{names.OBJECT_POSE_TOPIC}": "geometry_msgs/msg/PoseStamped",
    f"{NS}/{names.GRASP_WRENCH_TOPIC}": "geometry_msgs/msg/WrenchStamped",
}


@pytest.fixture(scope="module")
def gripper():
    config = LaunchConfig.load(DEFAULT_CONFIG, ["sim.object=block_202g"])
    with Launch(replace(config, namespace=NS)) as launch:
        yield launch


def _stamp_ns(stamp) -> int:
    return stamp.sec * 1_000_000_000 + stamp.nanosec


def test_a_recorded_bag_reads_back_complete(gripper, tmp_path):  # noqa: PLR0915
    bag = tmp_path / "bag"
    t0_ns = time.time_ns()
    cmd = [sys.executable, "-m", "vel_gripper_bringup", "--namespace", NS, "record", str(bag)]
    proc = subprocess.Popen(
        [*cmd, "--duration", str(RECORD_S)], stdout=subprocess.PIPE, stderr=subprocess.PIPE
    )
    with GripperClient(NS) as client:
        assert proc.stdout is not None
        line = proc.stdout.readline().decode()  # bounded by the test's timeout
        assert line.startswith("recording "), line
        reply = client.set_pressure_kpa(HOLD_KPA)
        assert reply.success, reply.message
        out, err = proc.communicate(timeout=RECORD_S + RECORD_SLACK_S)
        hashes = {
            topic: str(wait_until(lambda t=topic: client.node.get_publishers_info_by_topic(t),
                                  what=f"a publisher on {topic}")[0].topic_type_hash)
            for topic in TOPICS
        }  # fmt: skip
        assert client.trigger(names.VENT_SERVICE).success
    t1_ns = time.time_ns()
    assert proc.returncode == 0, err.decode()[-2000:]
    summary = out.decode()
    print(line + summary)

    # rosbag2's layout: metadata.yaml and the one .mcap file it names.
    meta = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert meta["storage_identifier"] == "mcap" and meta["version"] == 9
    (relative,) = meta["relative_file_paths"]
    counted = {
        t["topic_metadata"]["name"]: t["message_count"] for t in meta["topics_with_message_count"]
    }
    types = {
        t["topic_metadata"]["name"]: t["topic_metadata"]["type"]
        for t in meta["topics_with_message_count"]
    }
    assert types == TOPICS
    for t in meta["topics_with_message_count"]:
        topic = t["topic_metadata"]["name"]
        # ros2 bag play checks this hash against the type it plays with.
        assert t["topic_metadata"]["type_description_hash"] == hashes[topic], topic

    # The independent reader: every message decodes, counts and times agree.
    seen: Counter[str] = Counter()
    log_times: dict[str, list[int]] = defaultdict(list)
    decoded: dict[str, list] = defaultdict(list)
    with (bag / relative).open("rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        for _schema, channel, message, ros_msg in reader.iter_decoded_messages():
            seen[channel.topic] += 1
            log_times[channel.topic].append(message.log_time)
            decoded[channel.topic].append(ros_msg)
    assert dict(seen) == counted
    for topic in TOPICS:
        assert seen[topic] > 0, f"nothing recorded on {topic}"
        assert f"{topic} {seen[topic]}" in summary
        times = log_times[topic]
        assert times == sorted(times), f"{topic}: log times out of order"
        assert t0_ns <= times[0] and times[-1] <= t1_ns
    first = min(min(t) for t in log_times.values())
    last = max(max(t) for t in log_times.values())
    assert meta["starting_time"]["nanoseconds_since_epoch"] == first
    assert meta["duration"]["nanoseconds"] == last - first
    assert meta["message_count"] == sum(seen.values())

    # The content is the gripper's: its joints, its setpoint, sim-time stamps in order.
    joints = decoded[f"{NS}/{names.JOINT_STATES_TOPIC}"]
    n_folds = len(joints[0].name) // 2
    assert list(joints[0].name) == names.joint_names(n_folds)
    stamps = [_stamp_ns(m.header.stamp) for m in joints]
    assert stamps == sorted(stamps)
    statuses = decoded[f"{NS}/{names.STATUS_TOPIC}"]
    assert any(math.isclose(s.setpoint_kpa, HOLD_KPA) for s in statuses)
    pressures = decoded[f"{NS}/{names.PRESSURE_TOPIC}"]
    assert all(math.isfinite(p.fluid_pressure) for p in pressures)


def test_record_never_overwrites_a_bag(tmp_path):
    out = run_cli("record", str(tmp_path), "--duration", "0.1", namespace="/nobody")
    assert out.returncode == 2, out.stdout + out.stderr
    assert f"bag {tmp_path}" in out.stderr and "exists already" in out.stderr
    assert "Traceback" not in out.stderr
