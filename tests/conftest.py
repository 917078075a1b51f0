"""Session-wide test setup: isolate ROS traffic before anything imports rclpy."""

import os

import pytest

# A private DDS domain per test session, localhost only, so parallel runs
# (CI, a developer's shell, helpers) never see each other's nodes.
os.environ.setdefault("ROS_DOMAIN_ID", str(1 + os.getpid() % 100))
os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
os.environ.setdefault("RMW_IMPLEMENTATION", "rmw_fastrtps_cpp")


@pytest.fixture
def context():
    """A private rclpy context for one test (imported lazily: unit tests need no ROS)."""
    import rclpy  # noqa: PLC0415

    ctx = rclpy.Context()
    rclpy.init(context=ctx)
    yield ctx
    rclpy.try_shutdown(context=ctx)
