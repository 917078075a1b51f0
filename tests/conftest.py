"""Session-wide test setup: isolate ROS traffic before anything imports rclpy."""

import os

import pytest
from harness import FakeClock

from vel_gripper_common.domains import isolate_ros_domain

# A domain ID reserved for this session (unless ROS_DOMAIN_ID is inherited: then the
# caller isolates), localhost only, so parallel runs never see each other's nodes. A
# pytest-xdist worker is a session of its own: one inherited ID cannot keep two workers
# apart, so each reserves its own.
if "PYTEST_XDIST_WORKER" in os.environ:
    os.environ.pop("ROS_DOMAIN_ID", None)
isolate_ros_domain()


@pytest.fixture
def context():
    """A private rclpy context for one test (imported lazily: unit tests need no ROS)."""
    import rclpy  # noqa: PLC0415

    ctx = rclpy.Context()
    rclpy.init(context=ctx)
    yield ctx
    rclpy.try_shutdown(context=ctx)


@pytest.fixture
def fake_clock():
    """A monotonic clock the test advances by hand (``clock.t += dt``)."""
    return FakeClock()
