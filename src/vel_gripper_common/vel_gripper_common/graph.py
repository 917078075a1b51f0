"""Which process a node on the ROS graph belongs to, and whether it still runs.

A SIGKILLed node stays on the graph until its DDS lease runs out (20 s with Fast DDS,
measured here), and a node name says nothing about who made it. Both the launcher's
readiness (the node must be the child it started) and the driver's duplicate check (a
live second ``/vel_gripper/driver`` refuses to start; a dead one's ghost does not count)
need the process behind a node.

Every rclpy node publishes ``/rosout``; the endpoint's GID is Fast DDS's GUID, whose
prefix holds the vendor (``01 0f``, eProsima), a host id (bytes 2-3) and the low 16 bits
of the process id (bytes 4-5, little endian). Other RMWs give ``None`` (unknown).
"""

from __future__ import annotations

import os
from typing import Any

from vel_gripper_common.names import service_path

ROSOUT_TOPIC = "/rosout"
#: A request whose resending is harmless is sent again after this long without a reply
#: (s). On Fast DDS a new client's request can be answered before the server has matched
#: the client's reply reader, and that reply is dropped ("failed to send response"), even
#: after ``wait_for_service`` / ``service_is_ready``.
REPLY_RESEND_S = 1.0
_EPROSIMA = b"\x01\x0f"


def _pid16(gid: bytes) -> int | None:
    return int.from_bytes(gid[4:6], "little") if gid[:2] == _EPROSIMA else None


def publisher_processes(
    node: Any, topic: str, fully_qualified_name: str | None = None
) -> list[int | None]:
    """The low 16 bits of the pid behind each publisher on ``topic`` (of the nodes named
    ``fully_qualified_name``, if given; None: not on this host, or not Fast DDS), this
    process's own left out."""
    me = os.getpid() & 0xFFFF
    own_name = node.get_fully_qualified_name()
    # This host's id: the one in this node's own /rosout endpoint.
    hosts = {
        bytes(e.endpoint_gid)[2:4]
        for e in node.get_publishers_info_by_topic(ROSOUT_TOPIC)
        if service_path(e.node_namespace, e.node_name) == own_name
        and _pid16(bytes(e.endpoint_gid)) == me
    }
    found = []
    for e in node.get_publishers_info_by_topic(topic):
        gid = bytes(e.endpoint_gid)
        here = gid[2:4] in hosts
        if here and _pid16(gid) == me:
            continue
        if fully_qualified_name in (None, service_path(e.node_namespace, e.node_name)):
            found.append(_pid16(gid) if here else None)
    return found


def node_processes(node: Any, fully_qualified_name: str) -> list[int | None]:
    """:func:`publisher_processes` of the nodes named ``fully_qualified_name`` (every
    rclpy node publishes /rosout)."""
    return publisher_processes(node, ROSOUT_TOPIC, fully_qualified_name)


def pid_matches(pid16: int | None, pid: int) -> bool:
    """``pid16`` (from :func:`node_processes`) is process ``pid``."""
    return pid16 is not None and pid16 == pid & 0xFFFF


def alive(pid16: int | None) -> bool:
    """A process with these pid bits runs here (unknown counts as alive: the safe side).

    With ``pid_max`` above 65536 the bits may name another process: again alive."""
    if pid16 is None:
        return True
    try:
        os.kill(pid16, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True
